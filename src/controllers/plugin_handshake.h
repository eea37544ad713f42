// Compares a plugin's handshake record (ortholab/plugin.h) with this
// library's: the loader refuses the plugin when they differ.
#pragma once

#include <ortholab/plugin.h>

#include <string>

namespace ortholab {

// Every difference between `plugin` (the first `plugin.info_size` bytes of
// it are valid) and `ours`, one clause each, "; "-separated ("plugin built
// with nlohmann-json 3.10.5, this ortholab 3.11.2"); "" when they agree.
std::string PluginHandshakeDifferences(const OrtholabPluginInfo& plugin,
                                       const OrtholabPluginInfo& ours);

}  // namespace ortholab
