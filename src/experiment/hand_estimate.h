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

class HandForceEstimator {
 public:
  // `site_id`: the grip (end-effector) site the wrench is referred to. All
  // nv degrees of freedom carry a torque sensor. `m` must outlive this.
  HandForceEstimator(const mjModel* m, int site_id);

  // The estimated force (world frame, N) on the site from `d` as mj_step2 or
  // mj_forward left it (the actuator, passive and constraint forces of one
  // state, its kinematics): tau_e = G - tau_actuator - tau_passive -
  // tau_dof_friction, F = the force part of pinv(J') tau_e with J the site's
  // 6 x nv Jacobian. For a hand pushing on a static arm this is the hand's
  // force; a moving arm adds pinv(J') (D qdd + V qd).
  Eigen::Vector3d Estimate(const mjData* d);

  // The joint torques tau_e of the last Estimate (nv), for tests.
  const Eigen::VectorXd& joint_torques() const { return tau_e_; }

 private:
  const mjModel* m_;
  int site_id_;
  std::vector<mjtNum> jacp_, jacr_;  // 3 x nv each, row-major
  Eigen::VectorXd tau_e_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> jac_;
};

}  // namespace ortholab
