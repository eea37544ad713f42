// Everything a controller plugin needs: the controller contract, the
// observation, the plant it binds to, the binding helpers, the error type,
// config field lists, the registry and the plugin macro. docs/extending.md.
#pragma once

#include <ortholab/binding.h>
#include <ortholab/config.h>
#include <ortholab/controller.h>
#include <ortholab/error.h>
#include <ortholab/json_reader.h>
#include <ortholab/plant.h>
#include <ortholab/plugin.h>
#include <ortholab/registry.h>
#include <ortholab/version.h>
