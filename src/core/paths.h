// Where relative paths in a spec point: first the spec file's folder, then
// each folder above it (so "mjcf/x.xml" works from experiments/paper_a/),
// then the current folder, then the data folder (DataDir()).
#pragma once

#include <string>

namespace ortholab {

// The first existing candidate, or "" when none exists.
std::string ResolveSpecPath(const std::string& path,
                            const std::string& spec_dir);
// The same with the data folder given (DataDir() read once by a caller that
// resolves many strings; "" for none): `spec_dir` absolute saves the current
// folder's lookup per call.
std::string ResolveSpecPath(const std::string& path,
                            const std::string& spec_dir,
                            const std::string& data_dir);

// Folder part of a file path ("." when there is none).
std::string DirName(const std::string& path);

// The folder holding the shipped models, experiments, analysis and scripts
// (mjcf/, experiments/, analysis/, scripts/plot), looked up in this order:
// $ORTHOLAB_DATA_DIR when set and not empty; the source root named by the
// file ortholab-build-tree that CMake writes next to the build tree's
// binaries; <folder of the running executable>/../share/ortholab when it
// exists (an installed prefix, where ever it was moved); else "". Nothing is
// compiled in, and nothing is cached (the environment is read on each call).
std::string DataDir();

}  // namespace ortholab
