// Damped least squares inverse kinematics of one site's position on a subset
// of joints and position axes, with a null-space pull to a posture and joint
// limit clamping. Works on its own mjData: the observed state is only read.
#pragma once

#include <mujoco/mujoco.h>
#include <ortholab/config.h>

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "plant/plant.h"

namespace ortholab {

// Fails at <key> when `axes` is empty and at <key>.<i> for an entry that is
// not x, y or z or appears twice.
void CheckAxes(JsonReader& r, const std::string& key,
               const std::vector<std::string>& axes);

// JSON keys: site, joints, ik_axes, damping_m, posture_gain_1ps,
// posture_rad, ik_max_iterations, ik_tolerance_m, ik_max_step_rad (prefixed
// where an enclosing config, the admittance's, has its own meaning for the
// name).
struct IkConfig {
  std::string site = "ee";
  std::vector<std::string> joints;                  // hinge or slide, m >= 1
  std::vector<std::string> axes = {"x", "y", "z"};  // world position axes
  // lambda of J' (J J' + lambda^2 I)^-1: bounds |dq| <= |e| / (2 lambda)
  // near singularities, in metres because J is in m/rad.
  double damping_m = 0.02;
  // Null-space joint velocity gain toward the posture (1/s); 0 = none.
  double posture_gain_1ps = 0.0;
  // The posture (m entries); empty: the joints' positions at the first solve.
  std::vector<double> posture_rad;
  // Newton (DLS) iterations per solve, until the position error is below
  // tolerance_m.
  int max_iterations = 20;
  double tolerance_m = 1e-9;
  // Largest joint change per iteration (rad): near a singularity a damped
  // step can still be |e| / (2 lambda) (5 rad for a 0.2 m error), far
  // outside where the linearisation holds; scaling it down keeps the
  // iteration a descent on |e| when the target is far or unreachable.
  double max_step_rad = 0.2;

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(site),
             {"", "site whose world position the IK places"});
    a->Visit(ORTHOLAB_NVP(joints),
             {"", "joints the IK moves (hinge or slide), m >= 1"});
    a->OnRead([this](JsonReader& r) {
      if (joints.empty()) r.Fail("joints", "expected at least one joint");
    });
    a->Visit("ik_axes", &axes,
             {"", "world position axes the IK places: distinct among x, y, z"});
    a->OnRead([this](JsonReader& r) { CheckAxes(r, "ik_axes", axes); });
    a->Visit(
        ORTHOLAB_NVP(damping_m),
        {"m", "damping lambda of the least squares step", Range::Positive()});
    a->Visit(ORTHOLAB_NVP(posture_gain_1ps),
             {"1/s", "null-space gain toward the posture (0 = none)",
              Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(posture_rad),
             {"rad",
              "posture the null space pulls to, one per joint ([] = the "
              "joints' positions at the first solve)"});
    a->OnRead([this](JsonReader& r) {
      if (!posture_rad.empty() && posture_rad.size() != joints.size()) {
        r.Fail("posture_rad", "expected " + std::to_string(joints.size()) +
                                  " numbers (one per joint), got " +
                                  std::to_string(posture_rad.size()));
      }
    });
    a->Visit("ik_max_iterations", &max_iterations,
             {"", "Newton (DLS) iterations per solve at most",
              Range::Closed(1, 1000)});
    a->Visit("ik_tolerance_m", &tolerance_m,
             {"m", "position error at which a solve stops", Range::Positive()});
    a->Visit("ik_max_step_rad", &max_step_rad,
             {"rad", "largest joint change per iteration", Range::Positive()});
  }
};

struct IkSolution {
  Eigen::VectorXd q_rad;     // joint positions (m)
  Eigen::VectorXd qd_radps;  // joint velocities (m)
  double error_m = 0.0;      // remaining position error over the axes
  int iterations = 0;
};

class DampedLeastSquaresIk {
 public:
  explicit DampedLeastSquaresIk(const IkConfig& config);

  // Resolves names against `m` (InputError at <prefix>.site, <prefix>.joints.
  // <i>) and makes the solver's own mjData; forgets the posture.
  void Reset(const mjModel* m, const std::string& prefix);
  int size() const { return static_cast<int>(dofs_.size()); }
  const IkConfig& config() const { return config_; }
  const std::vector<int>& joint_ids() const { return joints_; }
  const std::vector<int>& axes() const { return axes_; }

  // The site's world position with the subset at q and every other joint
  // where `state` has it.
  Eigen::Vector3d SitePosition(const mjData* state, const Eigen::VectorXd& q);

  // Joint positions reaching `target_m` (only the configured axes count)
  // starting from q_start, and the velocities qd = J+ pd_mps plus the
  // null-space posture velocity. dt_s scales the posture step (0: none).
  IkSolution Solve(const mjData* state, const Eigen::VectorXd& q_start,
                   const Eigen::Vector3d& target_m,
                   const Eigen::Vector3d& pd_mps, double dt_s);

 private:
  // Forward kinematics of own data at q; fills the axes' Jacobian rows.
  void Kinematics(const Eigen::VectorXd& q, Eigen::Vector3d* p,
                  Eigen::MatrixXd* J);
  Eigen::VectorXd Clamp(Eigen::VectorXd q) const;

  IkConfig config_;
  const mjModel* model_ = nullptr;
  DataPtr data_;
  int site_ = -1;
  std::vector<int> joints_, qpos_adr_, dofs_, axes_;
  Eigen::VectorXd posture_rad_;
  bool posture_set_ = false;
  std::vector<mjtNum> jacp_;
};

}  // namespace ortholab
