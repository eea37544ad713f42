// The surgeon's hand of paper B's drag experiments: a spring-damper between
// a point of the robot (the end-effector site) and a scripted intention point
// moving along a path from the spec. Its force acts on the robot's tool body
// at the site, so the wrist force sensor reads it as the interaction force.
#pragma once

#include <mujoco/mujoco.h>
#include <ortholab/config.h>

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "experiment/signal.h"

namespace ortholab {

struct HandSpec {
  std::string body;   // the body the force acts on (the tool)
  std::string site;   // the grip point on it (the end-effector site)
  std::string mocap;  // a mocap body shown at the intention point ("" none)
  double stiffness_Npm = 300.0;
  double damping_Nspm = 10.0;
  // Intention point: x, y, z signals in m, offsets from the site's position
  // at t = 0 when `relative`, else world coordinates.
  std::vector<SignalSpec> path;
  bool relative = true;
  // World axes the hand holds the grip on ("x", "y", "z"); along the others
  // it exerts no force (a hand that only guides in the x-y plane).
  std::vector<std::string> axis_names = {"x", "y", "z"};
  std::array<bool, 3> axes = {true, true, true};  // not a field: from names
  // The hand's reaction time: it sees where the robot is (position and
  // velocity of the grip) reaction_s late, so its force is
  // K (p_i(t) - p(t - tau)) + D (v_i(t) - v(t - tau)); rounded to whole
  // timesteps. 0: it feels the grip at once (a pure spring-damper).
  double reaction_s = 0.0;

  template <class Archive>
  void Serialize(Archive* a);
};

// The longest reaction time (s): a second holds any human's.
inline constexpr double kMaxHandReactionS = 1.0;

template <class Archive>
void HandSpec::Serialize(Archive* a) {
  a->Visit(ORTHOLAB_NVP(body),
           FieldMeta{"", "the body the force acts on (the tool)"}.Require());
  a->Visit(ORTHOLAB_NVP(site), FieldMeta{"", "the grip point on it"}.Require());
  a->Visit(ORTHOLAB_NVP(mocap),
           {"", "a mocap body shown at the intention point (\"\": none)"});
  a->Visit(ORTHOLAB_NVP(stiffness_Npm),
           {"N/m", "the hand's stiffness", Range::Positive()});
  a->Visit(ORTHOLAB_NVP(damping_Nspm),
           {"N s/m", "the hand's damping", Range::NonNegative()});
  a->Visit(ORTHOLAB_NVP(relative),
           {"", "the path is an offset from the grip at t = 0"});
  a->Visit(ORTHOLAB_NVP(reaction_s), {"s", "how late the hand sees the grip",
                                      Range::Closed(0.0, kMaxHandReactionS)});
  a->Visit("axes", &axis_names, {"", "world axes the hand holds: x, y, z"});
  a->OnRead([this](JsonReader& r) {
    if (axis_names.empty()) r.Fail("axes", "expected at least one of x, y, z");
    axes = {false, false, false};
    for (size_t i = 0; i < axis_names.size(); ++i) {
      const std::string& n = axis_names[i];
      int k = n == "x" ? 0 : n == "y" ? 1 : n == "z" ? 2 : -1;
      if (k < 0 || axes[k]) {
        r.Fail("axes." + std::to_string(i),
               "expected x, y or z, each once, got \"" + n + "\"");
      }
      axes[k] = true;
    }
  });
  a->Visit(ORTHOLAB_NVP(path),
           FieldMeta{"m", "3 signals: the intention point's x, y, z"}
               .Shape(ListShape::Exactly(3))
               .Require());
}

// Reads (the field list) and resolves a hand, for callers outside a spec.
HandSpec ParseHand(JsonReader& r, const std::string& spec_dir);
Json HandToJson(const HandSpec& h);

// The hand bound to one run's model and data.
class BoundHand {
 public:
  // Throws InputError(file, path.<field>, ...) for names the model lacks.
  BoundHand(const HandSpec& spec, const mjModel* m, const std::string& file,
            const std::string& path);
  // Records the site's starting position (after mj_forward at t = 0).
  void Start(const mjData* d);
  // Before mj_step1: moves the mocap body to the intention point at t_s.
  void MoveIntention(mjData* d, double t_s) const;
  // After mj_step1 (positions and velocities are current): writes the
  // spring-damper force into xfrc_applied of the body, as a force at the
  // site (plus the moment it makes about the body's centre of mass).
  void ApplyForce(const mjModel* m, mjData* d, double t_s);
  // The intention point and the force last applied, world frame.
  const std::array<double, 3>& intention_m() const { return target_m_; }
  const std::array<double, 3>& force_N() const { return force_N_; }

 private:
  std::array<double, 3> Target(double t_s) const;

  HandSpec spec_;
  int body_ = -1, site_ = -1, mocap_ = -1;
  // reaction_s: the grip's last delay_steps_ + 1 positions and velocities
  // (6 numbers each) in a ring, and the step count.
  int delay_steps_ = 0;
  std::vector<double> seen_;
  long steps_ = 0;
  std::array<double, 3> origin_m_ = {0, 0, 0};
  std::array<double, 3> target_m_ = {0, 0, 0};
  std::array<double, 3> force_N_ = {0, 0, 0};
};

}  // namespace ortholab
