// A plugin whose handshake record says it was built against another
// toolchain or ortholab: its targets (tests/plugins/CMakeLists.txt) compile
// it with -D flags that override fields of the record. Its registration
// adds the type MISMATCH_TYPE, which a refused plugin never gets to.
#include <ortholab/plugin.h>

#include "nothing_controller.h"

extern "C" __attribute__((visibility("default"))) const OrtholabPluginInfo*
ortholab_plugin_info() {
  static const OrtholabPluginInfo info = [] {
    OrtholabPluginInfo i = ortholab::ThisBuildPluginInfo();
#ifdef MISMATCH_JSON
    i.json_major = 3;
    i.json_minor = 10;
    i.json_patch = 5;
#endif
#ifdef MISMATCH_STDLIB
    i.cxx11_abi = 0;
    i.glibcxx = 20200808;
#endif
#ifdef MISMATCH_ORTHOLAB
    i.abi_version = ORTHOLAB_PLUGIN_ABI_VERSION + 1;
    i.ortholab_minor = ORTHOLAB_VERSION_MINOR + 1;
#endif
#ifdef MISMATCH_SHORT_RECORD
    // A record of an ortholab that knew only the fields up to the ABI
    // version: the rest is "not in its handshake".
    i.info_size = offsetof(OrtholabPluginInfo, ortholab_major);
#endif
    return i;
  }();
  return &info;
}

extern "C" __attribute__((visibility("default"))) void ortholab_plugin_register(
    ortholab::ControllerRegistrar* r) {
  r->Add(ortholab_test::NothingEntry(MISMATCH_TYPE));
}
