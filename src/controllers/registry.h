// The registry is public API: include/ortholab/registry.h. Plugins:
// controllers/plugins.h.
#pragma once

#include <ortholab/registry.h>

#include <string>

namespace ortholab {

// `path`, an InputError path a controller threw, under `base` (a spec
// path): relative paths are prefixed, "/..." paths (from the spec's root)
// stay as they are for an outer caller, "" becomes `base`.
std::string NestErrorPath(const std::string& base, const std::string& path);

// c.Reset(plant), with an InputError's path put under `base` (the
// controller's spec path, "controller") and its file set to `file`: the
// error then names the spec field as the user wrote it (see
// Controller::Reset).
void ResetController(Controller& c, const PlantView& plant,
                     const std::string& file,
                     const std::string& base = "controller");

}  // namespace ortholab
