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
//
// The handshake: before registering anything the loader reads the plugin's
// OrtholabPluginInfo, what the plugin was compiled with, and compares it
// field by field with its own. A plugin built against another ortholab,
// another libstdc++ ABI or another nlohmann-json (which change the layout of
// std::string, std::function, std::vector and Json, all passed across the
// boundary in ControllerEntry) is refused with an InputError naming each
// difference, never called.
#pragma once

#include <ortholab/registry.h>
#include <ortholab/version.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

extern "C" {

// The handshake record. Its layout is frozen: fields are only ever appended
// (info_size says how many a plugin knows), so any ortholab can read any
// plugin's record. -1 marks a value the plugin's toolchain does not define.
struct OrtholabPluginInfo {
  uint32_t magic;       // kOrtholabPluginMagic
  uint32_t info_size;   // sizeof(OrtholabPluginInfo) as the plugin saw it
  int32_t abi_version;  // ORTHOLAB_PLUGIN_ABI_VERSION
  int32_t ortholab_major;
  int32_t ortholab_minor;
  int32_t cxx11_abi;      // _GLIBCXX_USE_CXX11_ABI (std::string's layout)
  int64_t glibcxx;        // __GLIBCXX__: the libstdc++ headers' date
  int32_t glibcxx_debug;  // _GLIBCXX_DEBUG: the debug containers' layout
  int32_t json_major;     // NLOHMANN_JSON_VERSION_MAJOR/MINOR/PATCH
  int32_t json_minor;
  int32_t json_patch;
  int32_t json_diagnostics;  // JSON_DIAGNOSTICS: Json's layout
  // Sizes of what crosses the boundary, as a last check of the layouts.
  int32_t sizeof_string;
  int32_t sizeof_function;
  int32_t sizeof_vector;
  int32_t sizeof_json;
};

}  // extern "C"

namespace ortholab {

inline constexpr uint32_t kOrtholabPluginMagic = 0x4f52544cu;  // "ORTL"

// The handshake record of the code that compiles this header: the plugin's
// in ORTHOLAB_PLUGIN, the library's in its loader.
inline OrtholabPluginInfo ThisBuildPluginInfo() {
  OrtholabPluginInfo info{};
  info.magic = kOrtholabPluginMagic;
  info.info_size = sizeof(OrtholabPluginInfo);
  info.abi_version = ORTHOLAB_PLUGIN_ABI_VERSION;
  info.ortholab_major = ORTHOLAB_VERSION_MAJOR;
  info.ortholab_minor = ORTHOLAB_VERSION_MINOR;
#ifdef _GLIBCXX_USE_CXX11_ABI
  info.cxx11_abi = _GLIBCXX_USE_CXX11_ABI;
#else
  info.cxx11_abi = -1;
#endif
#ifdef __GLIBCXX__
  info.glibcxx = __GLIBCXX__;
#else
  info.glibcxx = -1;
#endif
#ifdef _GLIBCXX_DEBUG
  info.glibcxx_debug = 1;
#else
  info.glibcxx_debug = 0;
#endif
  info.json_major = NLOHMANN_JSON_VERSION_MAJOR;
  info.json_minor = NLOHMANN_JSON_VERSION_MINOR;
  info.json_patch = NLOHMANN_JSON_VERSION_PATCH;
#if defined(JSON_DIAGNOSTICS) && JSON_DIAGNOSTICS
  info.json_diagnostics = 1;
#else
  info.json_diagnostics = 0;
#endif
  info.sizeof_string = sizeof(std::string);
  info.sizeof_function = sizeof(std::function<void()>);
  info.sizeof_vector = sizeof(std::vector<int>);
  info.sizeof_json = sizeof(Json);
  return info;
}

// What a plugin's registration function receives.
class ControllerRegistrar {
 public:
  virtual ~ControllerRegistrar() = default;
  // Adds a controller type; a type that is already registered (built-in or
  // from another plugin) is an error the loader reports.
  virtual void Add(ControllerEntry entry) = 0;
};

}  // namespace ortholab

// The two symbols the loader looks up (C linkage, so dlsym finds them):
// the handshake record, then the registration it calls only if the record
// matches its own.
#define ORTHOLAB_PLUGIN(registrar)                                            \
  static void OrtholabPluginRegister(::ortholab::ControllerRegistrar&);       \
  extern "C" __attribute__((visibility("default"))) const OrtholabPluginInfo* \
  ortholab_plugin_info() {                                                    \
    static const OrtholabPluginInfo info = ::ortholab::ThisBuildPluginInfo(); \
    return &info;                                                             \
  }                                                                           \
  extern "C" __attribute__((visibility("default"))) void                      \
  ortholab_plugin_register(::ortholab::ControllerRegistrar* r) {              \
    OrtholabPluginRegister(*r);                                               \
  }                                                                           \
  static void OrtholabPluginRegister(::ortholab::ControllerRegistrar& registrar)
