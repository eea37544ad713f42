// Paper B's model predictive tracker (section 2.3): every control step the
// arm's one-step dynamics of the moved joints are linearised by Stirling
// interpolation about the measured state, and one QP over an N-step horizon
// is solved for the torque. The state tracks a virtual state xi_v, which
// tracks xi_d and is bounded by the state limits, so the QP stays feasible
// when xi_d leaves them; torque, torque-increment and end-effector-position
// bounds are constraints. Formulation and choices: docs/paper_b.md.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "controllers/joint_tracker.h"
#include "controllers/linearize.h"
#include "controllers/qp/ocp_qp.h"
#include "controllers/registry.h"

namespace ortholab {

struct MpcConfig {
  JointTrackerConfig tracker;
  int horizon = 50;  // N, in control steps (= model timesteps)
  // Cost 1/2 sum_k [ (xi - v)' W_x (xi - v) + (v - xi_d)' W_v (v - xi_d)
  //                  + tau' W_tau tau ], per moved joint (m entries each).
  // Paper B: W_x = diag(1e8, 8e7, 5e5, 3e5), W_v = diag(8e7, 4e7, 8e4, 3e4)
  // over its xi = [theta2, theta5, theta2_dot, theta5_dot] (positions first,
  // as the paper defines xi); docs/paper_b.md discusses the other reading
  // its text suggests.
  std::vector<double> w_q = {1e8, 8e7};      // xi - v, positions, 1/rad^2
  std::vector<double> w_qd = {5e5, 3e5};     // xi - v, velocities, s^2/rad^2
  std::vector<double> w_vq = {8e7, 4e7};     // v - xi_d, positions
  std::vector<double> w_vqd = {8e4, 3e4};    // v - xi_d, velocities
  std::vector<double> w_tau = {0.02, 0.02};  // 1/(N m)^2
  double terminal_factor = 1.0;  // terminal weights = factor * stage weights
  // State box on xi_v; empty = the joints' ranges. qd_max_radps: |qd| bound.
  std::vector<double> q_min_rad, q_max_rad;
  std::vector<double> qd_max_radps;  // empty = 3 rad/s each
  // Torque box (empty = the actuators' ctrlrange) and increment per step.
  std::vector<double> tau_min_Nm, tau_max_Nm;
  std::vector<double> dtau_max_Nm;  // empty = 1 N m per step each
  // End-effector output P: a site's world position on some axes, bounded.
  std::string output_site = "ee";
  std::vector<std::string> output_axes;  // subset of x, y, z; empty = none
  std::vector<std::optional<double>> output_min_m, output_max_m;  // null = none
  // The output bounds are soft by default (a slack with an exact L1 penalty
  // plus a quadratic one): a measured state already past a bound cannot be
  // undone within one step, and a hard bound would make the QP infeasible.
  bool output_soft = true;
  double output_penalty_l1 = 1e9;     // per m of slack
  double output_penalty_l2 = 1e12;    // per m^2
  double k_s = 1e-6;                  // Stirling step (rad, rad/s, N m)
  std::string qp_solver = "riccati";  // riccati | alglib
  int qp_max_iterations = 50;
  double qp_tolerance = 1e-8;
  // Warm start close to the last answer, with a fallback (riccati only).
  bool qp_close_warm_start = true;
};

class MpcController : public Controller {
 public:
  explicit MpcController(const MpcConfig& config);
  ~MpcController() override;
  static ControllerEntry Entry();

  void Reset(const Plant& plant) override;
  void Compute(const Observation& obs, const std::vector<double>& reference,
               double dt_s, double* ctrl) override;
  int reference_size() const override { return 2 * m_; }
  std::vector<std::string> signal_names() const override;
  void Signals(double* out) const override;
  Json Config() const override;

  // The QP of the last Compute (for benchmarks and tests).
  const OcpQp& last_qp() const { return qp_; }
  const OcpQpSolution& last_solution() const { return solution_; }

 private:
  // The parts of the QP that depend only on the config and the bounds
  // (Reset), and those that follow the linearisation and xi_d (each step).
  void SetConstantQp();
  void UpdateQp(const LinearModel& lin, const Eigen::VectorXd& xi,
                const Eigen::VectorXd& xi_d, double dt_s);

  MpcConfig config_;
  int m_ = 0;  // moved joints
  int p_ = 0;  // output axes
  JointTracker tracker_;
  std::unique_ptr<StirlingLinearizer> linearizer_;
  // The state the model is linearised about: the plant's, with the moved
  // joints at their measured values (what the controller knows).
  DataPtr measured_;
  std::unique_ptr<QpSolver> solver_;
  std::vector<int> axes_;
  // Resolved bounds.
  Eigen::VectorXd xi_min_, xi_max_, tau_min_, tau_max_, dtau_max_;
  Eigen::VectorXd out_min_, out_max_;  // +-inf where none
  Eigen::VectorXd w_v_;                // W_v diagonal (2m)
  Eigen::VectorXd terminal_h_;         // terminal weight H diagonal (2m)
  OcpQp qp_;
  OcpQpSolution solution_;
  Eigen::VectorXd tau_prev_;
  bool started_ = false;
  // Logged.
  double iterations_ = 0.0, objective_ = 0.0;
  Eigen::VectorXd v0_, p_pred_;
};

}  // namespace ortholab
