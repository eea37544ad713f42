// Name lookups a controller does in Reset, with errors that name the
// controller's spec field, and the prediction model of a model-based
// controller. A `field` is a path relative to the controller's spec object
// ("joints", "force_signals.0"): the caller of Reset puts it under
// "controller." (see Controller::Reset).
#pragma once

#include <ortholab/export.h>
#include <ortholab/plant.h>

#include <string>
#include <vector>

namespace ortholab {

// Index of a measured channel; InputError at <field> if missing.
ORTHOLAB_API int BindChannel(const PlantView& plant, const std::string& name,
                             const std::string& field);

// Actuator ids; InputError at <field>.<i> for a missing one, or at <field>
// for an empty list.
ORTHOLAB_API std::vector<int> BindActuators(
    const PlantView& plant, const std::vector<std::string>& names,
    const std::string& field);

// Joint id; InputError at <field> if the model has no such joint.
ORTHOLAB_API int BindJoint(const PlantView& plant, const std::string& name,
                           const std::string& field);

// The model a model-based controller predicts with, its own and never the
// plant's. With `mjcf_path` empty: a copy of the plant's model as the run
// starts (the spec's timestep and environment.initial applied, later
// environment events not seen). Otherwise the MJCF file `mjcf_path` (already
// resolved; see ResolveControllerModelPath) with the plant's timestep and
// integrator (whatever the file says), so a model mismatch is one field
// (`controller.model`) and the prediction steps as the plant does. InputError
// at <field> when the file cannot be loaded, or when its joints, actuators or
// bodies differ from the plant's in names, types or order.
ORTHOLAB_API ModelPtr LoadControllerModel(const PlantView& plant,
                                          const std::string& mjcf_path,
                                          const std::string& field);

// `path` as written in a spec read from `spec_file`, resolved the way the
// spec's own `model` is (beside the spec, in a folder above it, the current
// folder, then the installed data folder); "" stays "". InputError at
// <field_path> when no such file exists.
ORTHOLAB_API std::string ResolveControllerModelPath(
    const std::string& path, const std::string& spec_file,
    const std::string& field_path);

}  // namespace ortholab
