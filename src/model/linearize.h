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

// How the columns of A, B and C are formed (docs/linearize.md).
enum class DifferenceScheme {
  // Paper eq. 6: central differences of every column, 6m + 1 steps.
  kCentral,
  // One-sided differences (psi(x + k_s e_i) - psi(x)) / k_s of the state
  // columns, and B as the exact derivative of the step in the torques (the
  // limit of either difference, from the nominal step's mass matrix and
  // constraint Hessian): 2m + 1 steps. B falls back to the one-sided
  // difference where the step is not linear in the torque there (a ctrl
  // limit within k_s, a non-Euler integrator, a solver other than Newton,
  // an elliptic-cone constraint).
  kForward,
};

// The scheme's spec name ("central", "forward") and back; false when `name`
// is none of them.
const char* DifferenceSchemeName(DifferenceScheme scheme);
bool ParseDifferenceScheme(const std::string& name, DifferenceScheme* scheme);
std::vector<std::string> DifferenceSchemeNames();

struct StirlingConfig {
  // Difference step k_s of paper eq. 6 (the paper: k_s in (0, 1),
  // adjustable), applied to every coordinate in its own unit (rad, rad/s, N m).
  double k_s = 1e-4;
  DifferenceScheme scheme = DifferenceScheme::kCentral;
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
  // From the operating point with `coord` (a scratch qpos/qvel/ctrl entry)
  // moved by `delta`: one step, its output and its next state.
  void PerturbedStep(double* coord, double delta, Skip skip,
                     Eigen::VectorXd* output, Eigen::VectorXd* next);
  void LinearizeCentral();
  void LinearizeForward();
  // B from the step's derivative in the torques, for the scratch data as the
  // nominal step left it (mass matrix copied into m_full_ before mj_Euler);
  // false for the columns it cannot give exactly (see kForward), which are
  // then marked in b_fd_.
  void AnalyticB();

  const mjModel* m_;
  std::vector<int> joint_ids_, actuator_ids_, axes_;
  std::vector<int> qpos_adr_, dof_adr_;
  int site_id_;
  StirlingConfig config_;
  int m_sel_;
  // Euler steps may skip the position/velocity stages the perturbation does
  // not touch; RK4 and implicit recompute every stage themselves.
  bool euler_;
  // The model the steps run on: m_ itself, or a copy with contacts disabled
  // when no geom pair of m_ can collide (collision detection would find
  // nothing, so the steps are the same to the bit, without its cost).
  const mjModel* step_model_;
  ModelPtr contact_free_;
  // Whether the step is linear in the torques for the analytic B (Euler,
  // Newton solver).
  bool b_analytic_ok_;

  DataPtr scratch_;
  const mjData* src_ = nullptr;
  LinearModel model_;
  Eigen::VectorXd xi0_, tau0_, nominal_next_, nominal_output_;
  Eigen::VectorXd next_plus_, next_minus_, out_plus_, out_minus_;
  // kForward scratch: the mass matrix at x0 (nv x nv, copied in the nominal
  // step), the constraint Hessian, and per torque whether its B column
  // needs a difference.
  Eigen::MatrixXd m_full_, hessian_, rhs_, sol_;
  std::vector<mjtNum> m_buf_;
  Eigen::LLT<Eigen::MatrixXd> h_llt_, md_llt_;
  std::vector<bool> b_fd_;
  bool capture_m_ = false;
};

}  // namespace ortholab
