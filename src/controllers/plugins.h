// Loads controller plugins (include/ortholab/plugin.h) into the process's
// registry: once per file and process, before any run starts.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace ortholab {

// Loads the shared library at `path` (resolved by the caller) and adds its
// controllers; a path ending in ".py" is a Python controller file, run by
// the module libortholab_python.so (controllers/python_module.h). A file
// already loaded is not loaded again. Throws InputError(path, "", one line) for
// a missing file, a library that is not an ortholab plugin, an ABI mismatch, a
// type that clashes with another registered one, or a plugin that throws while
// registering (then none of its types is added).
void LoadPlugin(const std::string& path);

// The canonical paths of the plugins loaded so far, in load order (what
// `sweep --slurm` passes on to its jobs).
std::vector<std::string> LoadedPlugins();

// What a loaded .py plugin ran on, for the run's identity.
struct PythonPluginInfo {
  std::string path;                  // canonical path of the .py file
  std::vector<std::string> sources;  // it, then what it imported beside it
  std::string runtime;               // "CPython 3.11.2"
  std::string module;                // the libortholab_python.so loaded
};

// The record of the .py plugin `canonical` if one was loaded.
std::optional<PythonPluginInfo> FindPythonPlugin(const std::string& canonical);

}  // namespace ortholab
