// Stirling-interpolation linearisation of one MuJoCo step (paper B eq. 4-8):
// central differences of psi(xi, tau) = mj_step around an operating point,
// plus the affine terms that make the model exact there. The MPC of paper B
// relinearises with this every control step, so Linearize reuses one scratch
// mjData and preallocated matrices (docs/linearize.md).
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Dense>
#include <stdexcept>
#include <string>
#include <vector>

#include "plant/plant.h"

namespace ortholab {

struct StirlingConfig {
  // Central-difference step k_s of paper eq. 6 (the paper: k_s in (0, 1),
  // adjustable), applied to every coordinate in its own unit (rad, rad/s, N m).
  double k_s = 1e-4;
};

// xi(k+1) = A xi(k) + B tau(k) + w,  P(k) = C xi(k) + w_o,  xi = [q_s; qd_s]
// over the m selected joints (q_s, qd_s in rad, rad/s; tau in N m).
struct LinearModel {
  Eigen::MatrixXd A;    // 2m x 2m
  Eigen::MatrixXd B;    // 2m x m
  Eigen::VectorXd w;    // 2m
  Eigen::MatrixXd C;    // p x 2m
  Eigen::VectorXd w_o;  // p
};

// True when actuator `a` is a direct joint motor whose ctrl is the joint's
// torque (or force): joint transmission, no dynamics, gain 1, no bias, gear 1.
bool IsJointMotor(const mjModel* m, int a);
// The first such motor on joint `joint_id`; -1 when there is none.
int FindJointMotor(const mjModel* m, int joint_id);

// A StirlingLinearizer argument that does not fit the model. argument()
// names it: "model", "joint_ids", "actuator_ids", "k_s", "axes", "site_id"
// (constructor), "data" or "tau" (Linearize).
class LinearizerArgumentError : public std::invalid_argument {
 public:
  LinearizerArgumentError(std::string argument, const std::string& message);
  const std::string& argument() const { return argument_; }

 private:
  std::string argument_;
};

class StirlingLinearizer {
 public:
  // joint_ids: m hinge/slide joints (1 dof each) the model describes;
  // actuator_ids: m actuators whose ctrl is that joint's torque (gear 1
  // motor: tau = ctrl); site_id / axes: the output P = the site's world
  // position restricted to `axes` (subset of {0,1,2}, may be empty -> p = 0;
  // site_id may then be -1). Checks sizes/types and throws
  // LinearizerArgumentError "expected m, got k". `m` must outlive this object.
  StirlingLinearizer(const mjModel* m, std::vector<int> joint_ids,
                     std::vector<int> actuator_ids, int site_id,
                     std::vector<int> axes, StirlingConfig config = {});
  StirlingLinearizer(const StirlingLinearizer&) = delete;
  StirlingLinearizer& operator=(const StirlingLinearizer&) = delete;

  // Linearises one mj_step of the model about the state in `d` (qpos, qvel,
  // act, time, mocap, xfrc_applied, qfrc_applied, qacc_warmstart, every ctrl
  // as in d) with the selected actuators' ctrl replaced by tau (m). Joints
  // not selected keep their state and ctrl. `d` is not modified.
  const LinearModel& Linearize(const mjData* d, const Eigen::VectorXd& tau);

  // Nominal next state psi(xi0, tau0) of the last Linearize (2m) and P(xi0)
  // (p).
  const Eigen::VectorXd& nominal_next() const { return nominal_next_; }
  const Eigen::VectorXd& nominal_output() const { return nominal_output_; }
  // The operating point xi0 of the last Linearize (2m).
  const Eigen::VectorXd& operating_point() const { return xi0_; }
  const LinearModel& model() const { return model_; }

  int size() const { return m_sel_; }
  int output_size() const { return static_cast<int>(axes_.size()); }
  const StirlingConfig& config() const { return config_; }

 private:
  enum class Skip { kNone, kPosition, kVelocity };
  // Loads the operating point into the scratch data (inputs of one step).
  void Restore();
  // One step of the scratch data; with Skip::kNone also reads the output at
  // the pre-step qpos into `output` (when not null).
  void Step(Skip skip, Eigen::VectorXd* output);
  void ReadState(Eigen::VectorXd* xi) const;

  const mjModel* m_;
  std::vector<int> joint_ids_, actuator_ids_, axes_;
  std::vector<int> qpos_adr_, dof_adr_;
  int site_id_;
  StirlingConfig config_;
  int m_sel_;
  // Euler steps may skip the position/velocity stages the perturbation does
  // not touch; RK4 and implicit recompute every stage themselves.
  bool euler_;

  DataPtr scratch_;
  const mjData* src_ = nullptr;
  LinearModel model_;
  Eigen::VectorXd xi0_, tau0_, nominal_next_, nominal_output_;
  Eigen::VectorXd next_plus_, next_minus_, out_plus_, out_minus_;
};

}  // namespace ortholab
