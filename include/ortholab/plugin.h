// Controller plugins: a shared library built against the installed
// ortholab (find_package(ortholab CONFIG), target ortholab::core) that
// registers its controllers with one macro:
//
//   ORTHOLAB_PLUGIN(registrar) {
//     registrar.Add(ortholab::MakeControllerEntry<PiForce, PiForceConfig>(
//         "pi_force", "PI force controller", kExampleMjcf, kExampleConfig));
//   }
//
// ortholab loads it from the spec ("plugins": ["build/libmy_ctrl.so"],
// paths relative to the spec file) or from --plugin PATH, once per process.
// A plugin whose ABI version differs from this library's is refused.
#pragma once

#include <ortholab/registry.h>
#include <ortholab/version.h>

namespace ortholab {

// What a plugin's registration function receives.
class ControllerRegistrar {
 public:
  virtual ~ControllerRegistrar() = default;
  // Adds a controller type; a type that is already registered (built-in or
  // from another plugin) is an error the loader reports.
  virtual void Add(ControllerEntry entry) = 0;
};

}  // namespace ortholab

// The two symbols the loader looks up (C linkage, so dlsym finds them).
#define ORTHOLAB_PLUGIN(registrar)                                      \
  static void OrtholabPluginRegister(::ortholab::ControllerRegistrar&); \
  extern "C" __attribute__((visibility("default"))) int                 \
  ortholab_plugin_abi_version() {                                       \
    return ORTHOLAB_PLUGIN_ABI_VERSION;                                 \
  }                                                                     \
  extern "C" __attribute__((visibility("default"))) void                \
  ortholab_plugin_register(::ortholab::ControllerRegistrar* r) {        \
    OrtholabPluginRegister(*r);                                         \
  }                                                                     \
  static void OrtholabPluginRegister(::ortholab::ControllerRegistrar& registrar)
