// Loads controller plugins (include/ortholab/plugin.h) into the process's
// registry: once per file and process, before any run starts.
#pragma once

#include <string>
#include <vector>

namespace ortholab {

// Loads the shared library at `path` (resolved by the caller) and adds its
// controllers. A file already loaded is not loaded again. Throws
// InputError(path, "", one line) for a missing file, a library that is not
// an ortholab plugin, an ABI mismatch, a type that clashes with another
// registered one, or a plugin that throws while registering (then none of
// its types is added).
void LoadPlugin(const std::string& path);

// The canonical paths of the plugins loaded so far, in load order (what
// `sweep --slurm` passes on to its jobs).
std::vector<std::string> LoadedPlugins();

}  // namespace ortholab
