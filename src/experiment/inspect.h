// Bring your own robot: what an MJCF model offers a controller (joints,
// actuators by kind, sensors) and what a controller needs from it that is
// missing, each with the fix (`ortholab inspect`, docs/inspect.md).
#pragma once

#include <mujoco/mujoco.h>

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "controllers/registry.h"

namespace ortholab {

struct JointInfo {
  std::string name;
  std::string type;                          // hinge, slide, ball, free
  std::optional<std::vector<double>> range;  // [lo, hi]; unset: unlimited
};

struct ActuatorInfo {
  std::string name;
  std::string kind;          // ActuatorKind
  std::string target_type;   // joint, tendon, site, slidercrank, body
  std::string target;        // the target's name
  std::vector<double> gear;  // gear[0], or all 6 when the others are set
  std::optional<std::vector<double>> ctrlrange, forcerange;  // unset: none
};

struct SensorInfo {
  std::string name;
  std::string type;         // the MJCF element: jointpos, force, ...
  std::string object_type;  // joint, site, body, actuator, ... ("" none)
  std::string object;
  int dim = 1;
};

struct ModelInfo {
  double timestep_s = 0.0;
  std::string integrator;  // Euler, RK4, implicit
  std::vector<JointInfo> joints;
  std::vector<ActuatorInfo> actuators;
  std::vector<SensorInfo> sensors;
};

// What an actuator is, from its gain and bias (as MJCF's shortcuts make
// them, without activation dynamics): "motor" (fixed gain, no bias),
// "position" (fixed gain kp, affine bias with biasprm[1] = -kp), "velocity"
// (fixed gain kv, affine bias with biasprm[1] = 0 and biasprm[2] = -kv),
// else "general".
std::string ActuatorKind(const mjModel* m, int actuator);

ModelInfo DescribeModel(const mjModel* m);
// Keys in a fixed order (ordered_json): timestep_s, integrator, joints,
// actuators, sensors.
nlohmann::ordered_json ModelInfoToJson(const ModelInfo& info);

// One thing a controller needs that the model lacks.
struct ModelProblem {
  std::string field;    // the controller spec field, "controller.actuators.1"
  std::string problem;  // "actuator2 is a position servo; pid3 needs ..."
  std::string fix;      // "replace `<position>` by `<motor>`"
};

// What `spec` needs from `m` that is missing: the rules of the built-in
// types (one table in inspect.cc) and, for any type, binding it: the
// controller is built and Reset on a Plant of `m`, and an InputError becomes
// a problem at its field. Empty when the controller binds. `mjcf_path` is
// the model's file (a model-based controller may load it).
std::vector<ModelProblem> CheckControllerFit(const ControllerSpec& spec,
                                             const mjModel* m,
                                             const std::string& mjcf_path);

// A config to inspect `type` with when its defaults bind to no model (the
// joint trackers name no joints by default): every hinge or slide joint
// that an actuator drives moves, with a motor on it if there is one (else
// the first actuator on it), its jointpos/jointvel sensor or else the
// channels qpos.J/qvel.J, and per-joint fields whose default has another
// length given their default's first value (one number for every joint
// where the field takes one, else a list repeating it). An admittance gets such
// a pid3 as its inner controller. `notes` says what was chosen; nullopt for the
// other types or a model without such a joint.
std::optional<Json> GuessControllerConfig(const std::string& type,
                                          const mjModel* m,
                                          std::vector<std::string>* notes);

// A runnable starting spec for `spec` on model `m` (`inspect --write-spec`):
// `name`, `model` as given (the path from the spec file's folder), the
// model's timestep, 1 s, the controller as read (every field), and one
// reference channel per channel the controller takes. A joint tracker's
// first joint steps by 0.1 rad (the other way when its range ends within
// that) at 0.2 s, every other joint holds its qpos0, velocities are 0, and
// the first joint's position is scored; any other controller's first
// channel steps from 0 to 1 and the first *_signal its config names (else
// the model's first sensor) is scored.
Json StartingSpec(const ControllerSpec& spec, const mjModel* m,
                  const std::string& model, const std::string& name);

// The built-in rules of `type` in one line each ("" when it has none), for
// the text report: what the type needs from a model.
std::vector<std::string> ControllerNeeds(const std::string& type);

// The controller spec `inspect` checks: `config` (a file or JSON text,
// may be empty) with `controller` as its type; without `config`, the type's
// defaults or else a config guessed from the model (its choices go into
// `notes`). InputError naming --config (or the file) and the field.
ControllerSpec InspectControllerSpec(const std::string& controller,
                                     const std::string& config,
                                     const mjModel* model,
                                     std::vector<std::string>* notes);

// What `inspect --json` prints (and the Python package's inspect()
// returns): {"model", the ModelInfoToJson keys, and with `spec`
// "controller": {type, config, notes, fits, problems}}.
nlohmann::ordered_json InspectJson(const std::string& model_path,
                                   const ModelInfo& info,
                                   const ControllerSpec* spec,
                                   const std::vector<std::string>& notes,
                                   const std::vector<ModelProblem>& problems);

// A type's fields as `controllers TYPE` lists them: its own, then period_s
// (which the registry reads for every type).
std::vector<FieldDoc> ControllerFields(const ControllerEntry& e);

// What `controllers TYPE --json` prints (and the Python package's
// controllers() returns per type): {type, summary, source, fields: [{name,
// type, default, unit, range, doc}]}.
nlohmann::ordered_json ControllerDocJson(const ControllerEntry& e);

}  // namespace ortholab
