// Declares the plugin symbols by hand with a future ABI version.
#include <ortholab/plugin.h>

extern "C" __attribute__((visibility("default"))) int
ortholab_plugin_abi_version() {
  return ORTHOLAB_PLUGIN_ABI_VERSION + 1000;
}
extern "C" __attribute__((visibility("default"))) void ortholab_plugin_register(
    ortholab::ControllerRegistrar*) {}
