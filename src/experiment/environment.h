// Environment of an experiment: model and state quantities set before the run
// (`environment.initial`) and at given times (`environment.events`), e.g. the
// bone stiffness k_e 800 -> 1500 N/m at t = 6 s of paper A.
#pragma once

#include <mujoco/mujoco.h>

#include <optional>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "experiment/hand.h"

namespace ortholab {

struct ModelSetting {
  std::string element;  // joint | tendon | body | actuator | equality
  std::string name;
  std::string field;  // see kSettableFields in environment.cc
  double value = 0.0;
  double time_s = 0.0;  // events only
};

struct EnvironmentSpec {
  std::vector<ModelSetting> initial;
  std::vector<ModelSetting> events;  // sorted by time_s (stable)
  std::optional<HandSpec> hand;      // paper B's surgeon's hand
};

// `spec_dir` resolves csv paths of the hand's path signals.
EnvironmentSpec ParseEnvironment(JsonReader& r,
                                 const std::string& spec_dir = "");
Json EnvironmentToJson(const EnvironmentSpec& e);

// "element.field" pairs that can be set, for help texts and errors.
std::vector<std::string> SettableFields();

// A setting resolved against one run's model/data: where to write.
// docs/environment.md lists every field, what it writes and why it takes
// effect at run time.
class BoundSetting {
 public:
  // Throws InputError(file, path, ...) for an unknown element name or field,
  // and for a setting that would change nothing (a force range on an
  // actuator that is not force-limited, a bias on one without a bias, the
  // mass of a body fixed to the world) or break the model (a mass <= 0, a
  // negative armature or friction loss).
  BoundSetting(const ModelSetting& s, mjModel* m, mjData* d,
               const std::string& file, const std::string& path);
  // Writes the value; a mass or an armature then also recomputes the
  // model's derived constants (RefreshDerivedConstants), leaving the
  // state in mjData untouched, so it works before the run and mid-run.
  void Apply() const;
  double time_s() const { return time_s_; }
  // Whether Apply recomputes derived constants (body.mass, joint.armature).
  bool refreshes_constants() const { return refresh_; }

 private:
  mjModel* m_ = nullptr;
  mjtNum* target_ = nullptr;
  mjtByte* flag_ = nullptr;  // equality.active
  double value_ = 0.0;
  double time_s_ = 0.0;
  bool refresh_ = false;
};

// Recomputes what MuJoCo derives from masses, inertias and armatures when it
// compiles a model (mj_setConst: body_subtreemass, dof_M0, which is the mass
// matrix of simple bodies, the inverse weights that scale constraint
// softness, actuator_acc0, stat.meaninertia), on a scratch mjData so that no
// run's state is touched. tendon_lengthspring is kept as it is: mj_setConst
// would replace a negative one with the length at qpos_spring. On a model
// whose masses did not change, it changes no byte of the model.
void RefreshDerivedConstants(mjModel* m);

}  // namespace ortholab
