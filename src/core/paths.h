// Where relative paths in a spec point: first the spec file's folder, then
// each folder above it (so "mjcf/x.xml" works from experiments/paper_a/),
// then the current folder, then the source tree ortholab was built from.
#pragma once

#include <string>

namespace ortholab {

// The first existing candidate, or "" when none exists.
std::string ResolveSpecPath(const std::string& path,
                            const std::string& spec_dir);

// Folder part of a file path ("." when there is none).
std::string DirName(const std::string& path);

}  // namespace ortholab
