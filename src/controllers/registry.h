// The registry is public API: include/ortholab/registry.h. Plugins:
// controllers/plugins.h.
#pragma once

#include <ortholab/registry.h>

#include <functional>
#include <optional>
#include <string>

namespace ortholab {

// `path`, an InputError path a controller threw, under `base` (a spec
// path): relative paths are prefixed, "/..." paths (from the spec's root)
// stay as they are for an outer caller, "" becomes `base`.
std::string NestErrorPath(const std::string& base, const std::string& path);

// The resolve step of a controller spec (experiment/spec.h
// ResolveExperiment): resolves its files (ControllerConfig::Resolve), then
// checks its period against the timestep
// (ControllerConfig::PeriodProblem); `timestep_s()` gives the run's
// timestep, called only when the controller checks its period (empty: no
// period check, for an inner controller).
// InputError at <path>.period_s, or at "timestep" when period_s is unset.
void ResolveControllerSpec(ControllerSpec& spec, const std::string& file,
                           const std::string& path,
                           const std::function<double()>& timestep_s);

// The JSON Schema of a controller spec: "type" one of the registered types
// and, for each type (if/then), "period_s" and that type's parameters
// (ControllerEntry::schema). The spec schema holds it as $defs/controller.
Json ControllerJsonSchema();

// c.Reset(plant), with an InputError's path put under `base` (the
// controller's spec path, "controller") and its file set to `file`: the
// error then names the spec field as the user wrote it (see
// Controller::Reset).
void ResetController(Controller& c, const PlantView& plant,
                     const std::string& file,
                     const std::string& base = "controller");

}  // namespace ortholab
