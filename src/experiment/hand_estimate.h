// Paper B's hand force as its arm measures it (sec. 3): every joint's torque
// sensor, minus the model's gravity and friction, mapped to the end
// effector's six-axis wrench through the pseudo-inverse of the Jacobian's
// transpose. What the compensation leaves out, the arm's own inertial and
// Coriolis torques D(q) qdd + V(q, qd) qd, reads as hand force; a
// derived channel (`type: "hand_estimate"`, docs/spec.md) logs it beside the
// wrist sensor (docs/paper_b.md, "Claims without a table row").
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Dense>
#include <vector>

namespace ortholab {

// How much of each term the arm's dynamics model compensates (docs/spec.md,
// hand_estimate): the paper's estimate is friction 1 (all of the model's
// joint friction subtracted) and inertia 0 (D qdd + V qd left in). A
// friction model that is off by a fraction reads as friction below 1;
// inertia 1 subtracts the inertial and Coriolis torques too, and the
// estimate is then the external wrench the joints carry.
struct HandEstimateCompensation {
  double friction = 1.0;
  double inertia = 0.0;
};

class HandForceEstimator {
 public:
  // `site_id`: the grip (end-effector) site the wrench is referred to. All
  // nv degrees of freedom carry a torque sensor. `m` must outlive this.
  HandForceEstimator(const mjModel* m, int site_id,
                     HandEstimateCompensation compensation = {});

  // The estimated force (world frame, N) on the site from `d` as mj_step2 or
  // mj_forward left it (the actuator, passive and constraint forces of one
  // state, its kinematics, mass matrix and acceleration): tau_e = G -
  // tau_actuator - c_f (tau_passive + tau_dof_friction) + c_i (M qdd +
  // qfrc_bias - G), F = the force part of pinv(J') tau_e with J the site's
  // 6 x nv Jacobian (c_f, c_i: the compensation's friction and inertia).
  // For a hand pushing on a static arm this is the hand's force; a moving
  // arm adds (1 - c_i) pinv(J') (D qdd + V qd).
  Eigen::Vector3d Estimate(const mjData* d);

  // The joint torques tau_e of the last Estimate (nv), for tests.
  const Eigen::VectorXd& joint_torques() const { return tau_e_; }

 private:
  const mjModel* m_;
  int site_id_;
  HandEstimateCompensation compensation_;
  std::vector<mjtNum> jacp_, jacr_;  // 3 x nv each, row-major
  std::vector<mjtNum> inertial_;     // M qdd (nv), when c_i != 0
  Eigen::VectorXd tau_e_, gravity_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> jac_;
};

}  // namespace ortholab
