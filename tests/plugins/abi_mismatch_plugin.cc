// The symbols of a plugin of ortholab 0.2.0 and before (a bare ABI
// version, no handshake record), with a future ABI version.
#include <ortholab/plugin.h>

extern "C" __attribute__((visibility("default"))) int
ortholab_plugin_abi_version() {
  return ORTHOLAB_PLUGIN_ABI_VERSION + 1000;
}
extern "C" __attribute__((visibility("default"))) void ortholab_plugin_register(
    ortholab::ControllerRegistrar*) {}
