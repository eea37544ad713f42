// Paper B's model predictive tracker (section 2.3): every control step the
// arm's one-step dynamics of the moved joints are linearised by Stirling
// interpolation about the measured state, on the controller's own model
// (`model`: a copy of the plant's, or another MJCF file of the same arm),
// and one QP over an N-step horizon is solved for the torque. The joints it
// does not move, the controls and the applied forces are read as they truly
// are (obs.GroundTruth(); docs/spec.md lists every such use). The state tracks
// a virtual state xi_v, which tracks xi_d and is bounded by the state limits,
// so the QP stays feasible when xi_d leaves them; torque, torque-increment and
// end-effector-position bounds are constraints. Formulation and choices:
// docs/paper_b.md.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "controllers/joint_tracker.h"
#include "controllers/registry.h"
#include "model/binding.h"
#include "model/linearize.h"
#include "qp/ocp_qp.h"
#include "qp/qp_solver.h"

namespace ortholab {

// The output axes a site's position may be bounded on.
std::vector<std::string> MpcAxisNames();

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
  // 1/2 sum_k dtau' W_dtau dtau, on the torque increment (empty = 0 each).
  // The cost is nearly flat along fast torque changes (a 1 ms torque pulse
  // moves the arm by ~1e-6 rad), so a solve that passes its tolerance can
  // apply a torque tenths of a N m from the QP's exact optimum; a small
  // weight (0.5, docs/PERFORMANCE.md "QP II") pins it to within 0.01 N m,
  // at the price of a slower torque (tracking_mpc's rms error +79 %).
  std::vector<double> w_dtau;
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
  double output_penalty_l1 = 1e9;   // per m of slack
  double output_penalty_l2 = 1e12;  // per m^2
  double k_s = 1e-6;                // Stirling step (rad, rad/s, N m)
  // central (paper eq. 6) | forward (one-sided, analytic B): see
  // DifferenceScheme.
  std::string linearization = "central";
  std::string qp_solver = "riccati";  // riccati | alglib
  int qp_max_iterations = 50;
  double qp_tolerance = 1e-8;
  // Warm start close to the last answer, with a fallback (riccati only).
  bool qp_close_warm_start = true;
  // After convergence the exact solution for the suggested active set,
  // kept when it is feasible with non-negative multipliers (riccati only):
  // it pins the applied torque to the QP's optimum along the cost's flat
  // directions (docs/PERFORMANCE.md, "Performance III"). On by default: the
  // interior point's answer at qp_tolerance is free along those directions
  // by tenths of a N m and makes the torque chatter.
  bool qp_polish = true;
  // The prediction model as written in the spec ("" = a copy of the
  // plant's), and resolved against the spec file while reading.
  std::string model;
  std::string model_path;  // not a field: filled from `model`

  // The weights' ranges keep the QP within what double precision solves:
  // paper B's state weights are at most 1e8; from about 1e14 the solve
  // loses the torque (1e16 tracks 20 times worse, 1e20 lets the arm drift
  // while the run still ends ok); `ortholab controllers mpc` prints them.
  static constexpr Range kStateWeightRange = {0.0, 1e12, false};

  template <class Archive>
  void Serialize(Archive* a) {
    a->Inline(&tracker);
    const size_t m = tracker.joints.size();
    a->Visit(ORTHOLAB_NVP(horizon),
             {"steps", "prediction horizon N in control steps (= timesteps)",
              Range::Closed(1, 1000)});
    // The default weights are paper B's, for its 2 joints: other joint
    // counts give theirs (one number applies to every joint). Written back
    // as lists, as they always were.
    auto weights = [&](const char* name, std::vector<double>* w,
                       const char* unit, const char* doc, Range range) {
      a->OnRead([=](JsonReader& r) {
        if (w->size() != m && !r.Has(name)) {
          r.Fail(name, "expected " + std::to_string(m) +
                           " weights, one per joint, or one for all (the "
                           "default has " +
                           std::to_string(w->size()) +
                           ", for paper B's joints 2 and 5)");
        }
      });
      a->Visit(
          name, w,
          {unit, doc, range, ListShape::PerJoint(tracker.joints).KeepList()});
    };
    weights("w_q", &w_q, "1/rad^2",
            "W_x on the positions of xi - v (default: paper B's)",
            kStateWeightRange);
    weights("w_qd", &w_qd, "s^2/rad^2",
            "W_x on the velocities of xi - v (default: paper B's)",
            kStateWeightRange);
    weights("w_vq", &w_vq, "1/rad^2",
            "W_v on the positions of v - xi_d (default: paper B's)",
            kStateWeightRange);
    weights("w_vqd", &w_vqd, "s^2/rad^2",
            "W_v on the velocities of v - xi_d (default: paper B's)",
            kStateWeightRange);
    weights("w_tau", &w_tau, "1/(N m)^2", "W_tau on the torque",
            Range::Closed(1e-12, 1e12));
    a->Visit(
        ORTHOLAB_NVP(w_dtau),
        {"1/(N m)^2", "W_dtau on the torque increment per step ([] = 0 each)",
         Range::Closed(0, 1e12), ListShape::EmptyOr(m)});
    a->Visit(ORTHOLAB_NVP(terminal_factor),
             {"", "terminal weights = factor x stage weights",
              Range::Closed(0, 1e4)});
    const ListShape per_joint = ListShape::EmptyOr(m);
    a->Visit(
        ORTHOLAB_NVP(q_min_rad),
        {"rad", "lower bound of v_q ([] = the joints' ranges)", {}, per_joint});
    a->Visit(
        ORTHOLAB_NVP(q_max_rad),
        {"rad", "upper bound of v_q ([] = the joints' ranges)", {}, per_joint});
    a->Visit(ORTHOLAB_NVP(qd_max_radps),
             {"rad/s", "bound of |v_qd| ([] = 3 rad/s each)", Range::Positive(),
              per_joint});
    a->Visit(ORTHOLAB_NVP(tau_min_Nm),
             {"N m",
              "lower torque bound ([] = the actuators' ctrlrange)",
              {},
              per_joint});
    a->Visit(ORTHOLAB_NVP(tau_max_Nm),
             {"N m",
              "upper torque bound ([] = the actuators' ctrlrange)",
              {},
              per_joint});
    a->Visit(ORTHOLAB_NVP(dtau_max_Nm),
             {"N m", "bound of the torque increment per step ([] = 1 N m each)",
              Range::Positive(), per_joint});
    a->OnRead([this](JsonReader& r) {
      CheckOrder(r, q_min_rad, q_max_rad, "q_min_rad");
      CheckOrder(r, tau_min_Nm, tau_max_Nm, "tau_min_Nm");
    });
    a->Visit(ORTHOLAB_NVP(output_site),
             {"", "site whose world position is the bounded output P"});
    a->Visit(ORTHOLAB_NVP(output_axes),
             {"",
              "world axes of P that are bounded ([] = none)",
              {},
              {},
              MpcAxisNames()});
    const ListShape per_axis = ListShape::Exactly(output_axes.size());
    a->Visit(
        ORTHOLAB_NVP(output_min_m),
        {"m", "lower bound of P per output axis (null = none)", {}, per_axis});
    a->Visit(
        ORTHOLAB_NVP(output_max_m),
        {"m", "upper bound of P per output axis (null = none)", {}, per_axis});
    a->OnRead([this](JsonReader& r) {
      for (size_t i = 0; i < output_min_m.size(); ++i) {
        if (output_min_m[i] && output_max_m[i] &&
            *output_min_m[i] >= *output_max_m[i]) {
          r.Fail(
              "output_min_m." + std::to_string(i),
              "expected a lower bound below output_max_m." + std::to_string(i));
        }
      }
    });
    a->Visit(ORTHOLAB_NVP(output_soft),
             {"", "soft output bounds (a penalised slack) instead of hard"});
    a->Visit(ORTHOLAB_NVP(output_penalty_l1),
             {"1/m", "exact L1 penalty on the output slack",
              Range{0.0, 1e12, true}});
    a->Visit(ORTHOLAB_NVP(output_penalty_l2),
             {"1/m^2", "quadratic penalty on the output slack",
              Range{0.0, 1e15, true}});
    a->Visit(ORTHOLAB_NVP(k_s),
             {"rad, rad/s, N m",
              "Stirling difference step, in each coordinate's unit",
              Range{0.0, 1.0, true}});
    a->Visit(ORTHOLAB_NVP(linearization),
             {"",
              "difference scheme of the linearisation: central (paper eq. "
              "6, 6m+1 steps) or forward (one-sided, B analytic, 2m+1 steps)",
              {},
              {},
              DifferenceSchemeNames()});
    a->Visit(ORTHOLAB_NVP(qp_solver),
             {"", "QP solver", {}, {}, QpSolverNames()});
    a->Visit(ORTHOLAB_NVP(qp_max_iterations),
             {"", "QP iteration limit", Range::Closed(1, 1000)});
    a->Visit(ORTHOLAB_NVP(qp_tolerance),
             {"", "QP convergence tolerance", Range{0.0, 1e-4, true}});
    a->Visit(ORTHOLAB_NVP(qp_close_warm_start),
             {"",
              "warm start close to the last answer, with a fallback "
              "(riccati only)"});
    a->Visit(ORTHOLAB_NVP(qp_polish),
             {"",
              "after convergence, the exact solution for the suggested "
              "active set, kept when it is feasible with non-negative "
              "multipliers at qp_tolerance (riccati only)"});
    a->Visit(ORTHOLAB_NVP(model),
             ControllerModelMeta("the MPC linearises and predicts with"));
  }
  // The resolve step: `model` found like the spec's own model.
  void Resolve(const std::string& file, const std::string& path) {
    model_path =
        ResolveControllerModelPath(model, file, JoinPath(path, "model"));
  }

  // The MPC predicts in model timesteps: "" when period_s is the timestep.
  std::string PeriodProblem(double period_s, double timestep_s) const;

  // Fails at <key>.<i> unless lo[i] < hi[i] wherever both are given.
  static void CheckOrder(JsonReader& r, const std::vector<double>& lo,
                         const std::vector<double>& hi, const std::string& key);
};

class MpcController : public ConfiguredController<MpcConfig> {
 public:
  // context.period_s 0: every timestep.
  explicit MpcController(const MpcConfig& config,
                         const ControllerContext& context = {});
  ~MpcController() override;
  static ControllerEntry Entry();

  void Reset(const PlantView& plant) override;
  void Compute(const Observation& obs, const std::vector<double>& reference,
               double dt_s, double* ctrl) override;
  int reference_size() const override { return 2 * m_; }
  std::vector<std::string> reference_names() const override {
    return tracker_.ReferenceNames();
  }
  std::vector<std::string> signal_names() const override;
  void Signals(double* out) const override;

  // The QP of the last Compute (for benchmarks and tests).
  const OcpQp& last_qp() const { return qp_; }
  const OcpQpSolution& last_solution() const { return solution_; }

 private:
  double period_s_ = 0.0;  // the control period (its context)
  // The parts of the QP that depend only on the config and the bounds
  // (Reset), and those that follow the linearisation and xi_d (each step).
  void SetConstantQp();
  void UpdateQp(const LinearModel& lin, const Eigen::VectorXd& xi,
                const Eigen::VectorXd& xi_d, double dt_s);

  int m_ = 0;  // moved joints
  int p_ = 0;  // output axes
  JointTracker tracker_;
  // The prediction model (controller.model): its own, never the plant's.
  ModelPtr model_;
  std::unique_ptr<StirlingLinearizer> linearizer_;
  // The state the model is linearised about, in the prediction model: the
  // plant's true state with the moved joints at their measured values.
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
