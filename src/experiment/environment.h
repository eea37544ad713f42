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

// "element.field" pairs that can be set, for help texts and errors.
std::vector<std::string> SettableFields();
// Fails at `field` unless element.field is one of SettableFields().
void CheckSettableField(JsonReader& r, const std::string& element,
                        const std::string& field);

struct ModelSetting {
  std::string element;  // joint | tendon | body | actuator | equality
  std::string name;
  std::string field;  // see SettableFields()
  double value = 0.0;
  double time_s = 0.0;  // events only
  bool timed = false;   // not a field: an event (has time_s)

  template <class Archive>
  void Serialize(Archive* a) {
    if (timed) {
      a->Visit(
          ORTHOLAB_NVP(time_s),
          FieldMeta{"s", "when it applies", Range::NonNegative()}.Require());
    }
    a->Visit(ORTHOLAB_NVP(element),
             FieldMeta{"", "what is set"}
                 .Choices({"joint", "tendon", "body", "actuator", "equality"})
                 .Require());
    a->Visit(ORTHOLAB_NVP(name), FieldMeta{"", "its name"}.Require());
    a->Visit(ORTHOLAB_NVP(field), FieldMeta{"", "the quantity"}.Require());
    a->OnRead([this](JsonReader& r) { CheckSettableField(r, element, field); });
    a->Visit(ORTHOLAB_NVP(value), FieldMeta{"", "the value"}.Require());
  }
};

struct EnvironmentSpec {
  std::vector<ModelSetting> initial;
  // In time order after ResolveEnvironment (stable: equal times keep the
  // file's order, which is the order they apply).
  std::vector<ModelSetting> events;
  std::optional<HandSpec> hand;  // paper B's surgeon's hand

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(initial), {"", "settings before the run"});
    ModelSetting event;
    event.timed = true;
    a->Visit(ORTHOLAB_NVP(events), {"", "settings at given times"}, &event);
    a->Visit(ORTHOLAB_NVP(hand), {"", "the surgeon's hand (null: none)"});
  }
};

// The resolve step of an environment: sorts the events by time and loads
// the csv files of the hand's path (`spec_dir` resolves them). `path` is
// the environment's ("environment").
void ResolveEnvironment(EnvironmentSpec& e, const std::string& spec_dir,
                        const std::string& file, const std::string& path);

// Reads (the field list) and resolves, for callers outside a spec.
EnvironmentSpec ParseEnvironment(JsonReader& r,
                                 const std::string& spec_dir = "");
Json EnvironmentToJson(const EnvironmentSpec& e);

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
