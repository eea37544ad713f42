// What the controller sees and the trace logs: MuJoCo's sensordata with the
// spec's sensor noise added, then derived channels (sums of channels such as
// the three push-rod load cells, and tendon spring forces MuJoCo has no
// sensor for) and the joint channels qpos.J/qvel.J the run binds (Plant).
#pragma once

#include <ortholab/config.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "experiment/hand_estimate.h"
#include "plant/plant.h"

namespace ortholab {

struct NoiseSpec {
  std::string channel;
  double std = 0.0;  // standard deviation, in the channel's units

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(channel), FieldMeta{"", "the channel"}.Require());
    a->Visit(ORTHOLAB_NVP(std),
             FieldMeta{"", "standard deviation, in the channel's units",
                       Range::NonNegative()}
                 .Require());
  }
};

struct DerivedSpec {
  std::string name;
  // "sum": sum of gains * inputs; "norm": sqrt(sum (gains * inputs)^2),
  // e.g. the magnitude of a 3-D force; "tendon_force": a spring's tension;
  // "hand_estimate": the hand force paper B's arm measures from its joint
  // torques (experiment/hand_estimate.h).
  std::string type;
  std::vector<std::string> inputs;  // sum, norm: channels
  std::vector<double> gains;        // sum, norm: one per input (default 1)
  std::string tendon;               // tendon_force
  std::string site;                 // hand_estimate: the grip site
  std::string component = "norm";   // hand_estimate: norm, x, y or z
  // hand_estimate: the shares of the joint friction and of the inertial
  // torques the arm's dynamics model compensates (HandEstimateCompensation;
  // written to the resolved spec only when not the paper's 1 and 0).
  double friction_compensation = 1.0;
  double inertia_compensation = 0.0;

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(name), FieldMeta{"", "the new channel"}.Require());
    a->Visit(ORTHOLAB_NVP(type),
             FieldMeta{"", "how it is computed"}
                 .Choices({"sum", "norm", "tendon_force", "hand_estimate"})
                 .Require());
    if (type == "sum" || type == "norm") {
      a->Visit(ORTHOLAB_NVP(inputs), {"", "the channels combined"});
      a->OnRead([this](JsonReader& r) {
        if (inputs.empty()) r.Fail("inputs", "expected at least one channel");
        if (!r.Has("gains")) gains.assign(inputs.size(), 1.0);
      });
      a->Visit(ORTHOLAB_NVP(gains),
               FieldMeta{"", "one per input (default 1)"}.Shape(
                   ListShape::Exactly(inputs.size())));
    } else if (type == "hand_estimate") {
      a->Visit(
          ORTHOLAB_NVP(site),
          FieldMeta{"", "the grip site the force is referred to"}.Require());
      a->Visit(ORTHOLAB_NVP(component),
               FieldMeta{"N", "the force's magnitude or a world axis"}.Choices(
                   {"norm", "x", "y", "z"}));
      a->Visit(ORTHOLAB_NVP(friction_compensation),
               {"", "share of the model's joint friction subtracted (1)",
                Range::Closed(0.0, 2.0)});
      a->Visit(ORTHOLAB_NVP(inertia_compensation),
               {"", "share of the inertial and Coriolis torques subtracted (0)",
                Range::Closed(0.0, 1.0)});
    } else {
      a->Visit(ORTHOLAB_NVP(tendon), FieldMeta{"", "the spring"}.Require());
    }
  }
  // One of each type, for its JSON Schema (ConfigSchema).
  static std::vector<DerivedSpec> SchemaVariants() {
    std::vector<DerivedSpec> out(4);
    out[0].type = "sum";
    out[1].type = "norm";
    out[2].type = "tendon_force";
    out[3].type = "hand_estimate";
    return out;
  }
};

// The most extra timesteps of measurement delay (sensors.delay_steps).
inline constexpr int kMaxDelaySteps = 10000;

struct SensorsSpec {
  std::vector<NoiseSpec> noise;
  std::vector<DerivedSpec> derived;
  int seed = 1;
  // Extra whole timesteps of measurement delay beyond the loop's one: the
  // controller at step k sees row k - 1 - delay_steps (row 0 before that).
  int delay_steps = 0;

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(seed),
             {"", "seed of the noise", Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(delay_steps), {"steps", "extra measurement delay",
                                         Range::Closed(0, kMaxDelaySteps)});
    a->Visit(ORTHOLAB_NVP(noise), {"", "Gaussian noise per channel"});
    a->Visit(ORTHOLAB_NVP(derived), {"", "channels computed from others"});
  }
};

// Reads a sensors section (the field list), for callers outside a spec.
SensorsSpec ParseSensors(JsonReader& r);
Json SensorsToJson(const SensorsSpec& s);
// Drops from `sensors` (SensorsToJson's form of `s`) the hand_estimate
// compensation fields at their defaults, so specs that do not set them keep
// their resolved form and identity.
void EraseDefaultSensorFields(const SensorsSpec& s, Json* sensors);

// A deterministic normal generator (splitmix64 + Box-Muller), so results are
// byte-identical across machines and standard libraries.
class NormalRng {
 public:
  explicit NormalRng(uint64_t seed) : state_(seed) {}
  double Next();

 private:
  uint64_t NextU64();
  uint64_t state_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

class Observer {
 public:
  // Binds names (InputError naming sensors.* paths) and registers the
  // derived channels with `plant`, which must outlive the observer: the
  // first part of the run's binding step. Noise may name a sensor channel
  // or a joint channel (qpos.J, qvel.J), which it binds.
  Observer(const SensorsSpec& spec, Plant& plant, const std::string& file);
  // The plant's channel count; it grows while the run binds joint channels
  // (BindControllerChannels, metrics), so size the observation after.
  int size() const { return plant_->channel_count(); }
  // Records the joint channels' values and the tendon_force channels'
  // lengths and velocities from `d`. Call it when d holds the state its
  // sensors were computed from (after mj_forward or mj_step1), so qpos.J
  // equals a jointpos sensor of J in the same row, and a tendon's force is
  // that state's although an RK4 step leaves other tendon lengths behind.
  void SampleJoints(const mjData* d);
  // Fills `obs` (size() values): sensordata, the joint values of the last
  // SampleJoints, noise, then derived channels (tendon forces from the last
  // SampleJoints' lengths).
  void Observe(const mjModel* m, const mjData* d, double* obs);

 private:
  struct Noise {
    int adr;
    double std;
  };
  struct Derived {
    int adr;
    std::vector<int> inputs;
    std::vector<double> gains;
    int tendon = -1;
    bool norm = false;
    // hand_estimate: the estimator and the component (-1: the norm).
    std::shared_ptr<HandForceEstimator> hand;
    int component = -1;
    double length_m = 0.0, velocity_mps = 0.0;  // the tendon's, sampled
  };
  const Plant* plant_ = nullptr;
  int nsensordata_ = 0;
  std::vector<double> joint_values_;  // one per plant joint channel
  std::vector<Noise> noise_;
  std::vector<Derived> derived_;
  NormalRng rng_;
};

// Binds the joint channels (qpos.J, qvel.J) a controller's spec names, in
// the order its JSON lists them: the string values anywhere in `controller`
// that name a hinge or slide joint's channel. A controller reads only
// channels bound before its Reset (PlantView::FindChannel is a pure
// lookup), so its joint channels must be named in its config.
void BindControllerChannels(const Json& controller, Plant* plant);

}  // namespace ortholab
