// The interface between the plugin loader (controllers/registry.cc) and the
// Python controller module libortholab_python.so (pyplugin/), which alone
// links libpython and is loaded with dlopen when a plugin path ends in
// ".py": the executable and libortholab do not link Python. The module
// carries the plugin handshake record (ortholab/plugin.h), checked before
// its entry is called, so the C++ types below cross the boundary safely.
#pragma once

#include <ortholab/plugin.h>

#include <string>
#include <vector>

// Bumped whenever OrtholabPythonLoad or the entry's signature changes; the
// entry carries it in its name, so a stale module is not found.
#define ORTHOLAB_PYTHON_ENTRY "ortholab_python_register_v1"
#define ORTHOLAB_PYTHON_MODULE "libortholab_python.so"

// What the module reports of a .py plugin beside its controllers: the .py
// files it ran (the plugin first, then those it imported from its own
// folder) and the interpreter ("CPython 3.11.2"), both part of a run's
// identity (report/identity.cc).
struct OrtholabPythonLoad {
  std::vector<std::string> sources;
  std::string runtime;
};

// Runs the .py file `path` and adds a controller type for each
// ortholab.controller.Controller subclass it defines; throws
// std::runtime_error (one line) when the file cannot run or declares a
// field wrongly.
typedef void (*OrtholabPythonRegister)(const char* path,
                                       ortholab::ControllerRegistrar* registrar,
                                       OrtholabPythonLoad* load);
