// Versions of the installed library. ORTHOLAB_VERSION follows the project
// (CMakeLists.txt); the plugin ABI version changes whenever a plugin built
// against an older set of these headers could misbehave with this library
// (a changed Controller, Observation, Plant, ControllerEntry or config
// archive), and ortholab refuses plugins built for another one.
#pragma once

#define ORTHOLAB_VERSION_MAJOR 0
#define ORTHOLAB_VERSION_MINOR 2
#define ORTHOLAB_VERSION_PATCH 0
#define ORTHOLAB_VERSION "0.2.0"

#define ORTHOLAB_PLUGIN_ABI_VERSION 2
