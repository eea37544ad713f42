// Versions of the installed library. ORTHOLAB_VERSION follows the project
// (CMakeLists.txt). ORTHOLAB_PLUGIN_ABI_VERSION goes up by one with every
// change to a public type a plugin compiles against (Controller,
// Observation, PlantView, ControllerEntry, ControllerRegistrar, the config
// archives, an exported function's signature): ortholab refuses plugins
// built for another one (the handshake, ortholab/plugin.h;
// docs/extending.md).
#pragma once

#define ORTHOLAB_VERSION_MAJOR 0
#define ORTHOLAB_VERSION_MINOR 2
#define ORTHOLAB_VERSION_PATCH 0
#define ORTHOLAB_VERSION "0.2.0"

#define ORTHOLAB_PLUGIN_ABI_VERSION 4
