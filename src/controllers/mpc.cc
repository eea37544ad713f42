#include "controllers/mpc.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/error.h"
#include "core/text.h"
#include "model/binding.h"
#include "qp/qp_solver.h"

namespace ortholab {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A 2-link arm in a vertical plane with torque motors and sensors: the
// registry example the contract test runs the MPC on.
const char kArmExampleMjcf[] = R"(
<mujoco>
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="Euler"/>
  <worldbody>
    <body name="l1">
      <joint name="j1" type="hinge" axis="0 1 0" range="-2 2" limited="true" damping="0.5" armature="0.05"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="2"/>
      <body name="l2" pos="0.3 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" range="-2 2" limited="true" damping="0.5" armature="0.05"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.025" mass="1"/>
        <site name="ee" pos="0.25 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor1" joint="j1" ctrllimited="true" ctrlrange="-40 40"/>
    <motor name="motor2" joint="j2" ctrllimited="true" ctrlrange="-20 20"/>
  </actuator>
  <sensor>
    <jointpos name="q1" joint="j1"/><jointpos name="q2" joint="j2"/>
    <jointvel name="qd1" joint="j1"/><jointvel name="qd2" joint="j2"/>
  </sensor>
</mujoco>)";

int AxisIndex(const std::string& a) {
  if (a == "x") return 0;
  if (a == "y") return 1;
  if (a == "z") return 2;
  return -1;
}

}  // namespace

std::vector<std::string> MpcAxisNames() { return {"x", "y", "z"}; }

void MpcConfig::CheckOrder(JsonReader& r, const std::vector<double>& lo,
                           const std::vector<double>& hi,
                           const std::string& key) {
  for (size_t i = 0; i < std::min(lo.size(), hi.size()); ++i) {
    if (lo[i] >= hi[i]) {
      r.Fail(key + "." + std::to_string(i),
             "expected a lower bound below the upper bound " +
                 std::to_string(hi[i]) + ", got " + std::to_string(lo[i]));
    }
  }
}

ControllerEntry MpcController::Entry() {
  return MakeControllerEntry<MpcController, MpcConfig>(
      "mpc",
      "constrained MPC on a Stirling-linearised arm model with a virtual "
      "state (paper B section 2.3)",
      kArmExampleMjcf,
      {{"type", "mpc"},
       {"joints", {"j1", "j2"}},
       {"actuators", {"motor1", "motor2"}},
       {"position_signals", {"q1", "q2"}},
       {"velocity_signals", {"qd1", "qd2"}},
       {"horizon", 20},
       {"w_q", {1e6, 1e6}},
       {"w_qd", {1e3, 1e3}},
       {"w_vq", {1e6, 1e6}},
       {"w_vqd", {1e3, 1e3}},
       {"w_tau", {0.02, 0.02}}});
}

std::string MpcConfig::PeriodProblem(double period_s, double timestep_s) const {
  if (std::fabs(period_s - timestep_s) <= 1e-9 * timestep_s) return "";
  return "mpc predicts in model timesteps: expected controller.period_s "
         "equal to the timestep (" +
         FormatNumber(timestep_s, kMessageDigits) + " s), got " +
         FormatNumber(period_s, kMessageDigits) + " s";
}

MpcController::MpcController(const MpcConfig& config,
                             const ControllerContext& context)
    : ConfiguredController(config),
      period_s_(context.period_s),
      m_(static_cast<int>(config.tracker.joints.size())),
      p_(static_cast<int>(config.output_axes.size())),
      tracker_(config.tracker) {
  ORTHOLAB_CHECK(m_ >= 1, "mpc needs at least one joint");
  for (const auto* w : {&config_.w_q, &config_.w_qd, &config_.w_vq,
                        &config_.w_vqd, &config_.w_tau}) {
    ORTHOLAB_CHECK(static_cast<int>(w->size()) == m_,
                   "mpc weights: one per joint");
  }
  ORTHOLAB_CHECK(
      config_.w_dtau.empty() || static_cast<int>(config_.w_dtau.size()) == m_,
      "mpc w_dtau: empty or one per joint");
  for (const auto& a : config_.output_axes) axes_.push_back(AxisIndex(a));
  QpSolverOptions options;
  options.max_iterations = config_.qp_max_iterations;
  options.tolerance = config_.qp_tolerance;
  options.close_warm_start = config_.qp_close_warm_start;
  options.polish = config_.qp_polish;
  solver_ = MakeQpSolver(config_.qp_solver, options);
}

MpcController::~MpcController() = default;

void MpcController::Reset(const PlantView& plant) {
  // Its horizon steps in model timesteps, one per control step: refused
  // before the run (from the spec's root, as pid3's period check).
  // (Checked at load time too: ResolveControllerSpec.)
  const double step_s = plant.model()->opt.timestep;
  const std::string problem =
      config_.PeriodProblem(period_s_ > 0 ? period_s_ : step_s, step_s);
  if (!problem.empty()) throw InputError("", "period_s", problem);
  tracker_.Reset(plant);
  // The plant's model describes the hardware (joint ranges, torque limits);
  // the prediction runs on the controller's own model, whose joints and
  // actuators have the plant's ids (LoadControllerModel checks the layout).
  const mjModel* m = plant.model();
  linearizer_.reset();
  model_ = LoadControllerModel(plant, config_.model_path, "model");
  const mjModel* own = model_.get();
  int site = -1;
  if (p_ > 0) {
    site = mj_name2id(own, mjOBJ_SITE, config_.output_site.c_str());
    if (site < 0) {
      throw InputError("", "output_site",
                       "the model has no site '" + config_.output_site + "'");
    }
  }
  StirlingConfig stirling{config_.k_s};
  ORTHOLAB_CHECK(ParseDifferenceScheme(config_.linearization, &stirling.scheme),
                 "mpc linearization: unchecked name");
  try {
    linearizer_ = std::make_unique<StirlingLinearizer>(
        own, tracker_.joint_ids(), tracker_.actuator_ids(), site, axes_,
        stirling);
  } catch (const LinearizerArgumentError& e) {
    // The output's arguments come from output_site, the rest from joints.
    throw InputError("", e.argument() == "site_id" ? "output_site" : "joints",
                     e.what());
  }
  measured_.reset(mj_makeData(own));
  // Bounds: the spec's, else the model's.
  xi_min_.resize(2 * m_);
  xi_max_.resize(2 * m_);
  tau_min_.resize(m_);
  tau_max_.resize(m_);
  dtau_max_.resize(m_);
  for (int i = 0; i < m_; ++i) {
    const int j = tracker_.joint_ids()[i];
    const int a = tracker_.actuator_ids()[i];
    double lo = -kInf, hi = kInf;
    if (m->jnt_limited[j]) {
      lo = m->jnt_range[2 * j];
      hi = m->jnt_range[2 * j + 1];
    }
    xi_min_(i) = config_.q_min_rad.empty() ? lo : config_.q_min_rad[i];
    xi_max_(i) = config_.q_max_rad.empty() ? hi : config_.q_max_rad[i];
    double qd = config_.qd_max_radps.empty() ? 3.0 : config_.qd_max_radps[i];
    xi_min_(m_ + i) = -qd;
    xi_max_(m_ + i) = qd;
    double tlo = -kInf, thi = kInf;
    if (m->actuator_ctrllimited[a]) {
      tlo = m->actuator_ctrlrange[2 * a];
      thi = m->actuator_ctrlrange[2 * a + 1];
    }
    tau_min_(i) = config_.tau_min_Nm.empty() ? tlo : config_.tau_min_Nm[i];
    tau_max_(i) = config_.tau_max_Nm.empty() ? thi : config_.tau_max_Nm[i];
    if (!(tau_min_(i) < tau_max_(i))) {
      throw InputError("", "tau_min_Nm",
                       "expected a torque range with min < max for joint " +
                           config_.tracker.joints[i]);
    }
    dtau_max_(i) = config_.dtau_max_Nm.empty() ? 1.0 : config_.dtau_max_Nm[i];
  }
  out_min_ = Eigen::VectorXd::Constant(p_, -kInf);
  out_max_ = Eigen::VectorXd::Constant(p_, kInf);
  for (int i = 0; i < p_; ++i) {
    if (config_.output_min_m[i]) out_min_(i) = *config_.output_min_m[i];
    if (config_.output_max_m[i]) out_max_(i) = *config_.output_max_m[i];
  }
  const int N = config_.horizon;
  const int nx = 3 * m_;
  const int nu = 3 * m_;
  const int ng = m_ + (config_.output_soft ? 2 * p_ : p_);
  qp_.Resize(N, nx, nu, ng);
  SetConstantQp();
  qp_.changed = OcpQpChanges();
  // One linearisation over the horizon: every stage's A and B are written
  // from the same values (SetConstantQp, UpdateQp).
  qp_.changed.same_dynamics = true;
  solver_->Reset();
  tau_prev_ = Eigen::VectorXd::Zero(m_);
  v0_ = Eigen::VectorXd::Zero(2 * m_);
  p_pred_ = Eigen::VectorXd::Zero(p_);
  started_ = false;
  iterations_ = objective_ = 0.0;
}

// Layout: x = [q, qd, tau_prev] (3m); u = [dtau (m), v (2m)]. General
// rows: m torque rows, then per output axis one row (hard) or a lower and
// an upper row relaxed by the axis' slack (soft, one OcpQp soft constraint
// per axis).
void MpcController::SetConstantQp() {
  const int m = m_, N = config_.horizon, p = p_;
  const int ns = config_.output_soft ? p : 0;
  const int X = 0, TP = 2 * m;  // offsets in x
  const int DT = 0, V = m;      // offsets in u
  Eigen::VectorXd wx(2 * m), wv(2 * m), wt(m);
  for (int i = 0; i < m; ++i) {
    wx(i) = config_.w_q[i];
    wx(m + i) = config_.w_qd[i];
    wv(i) = config_.w_vq[i];
    wv(m + i) = config_.w_vqd[i];
    wt(i) = config_.w_tau[i];
  }
  w_v_ = wv;
  for (int k = 0; k < N; ++k) {
    qp_.A[k].setZero();
    qp_.A[k].block(TP, TP, m, m).setIdentity();
    qp_.B[k].setZero();
    qp_.B[k].block(TP, DT, m, m).setIdentity();
    qp_.b[k].setZero();

    qp_.Q[k].setZero();
    qp_.Q[k].diagonal().segment(X, 2 * m) = wx;
    qp_.Q[k].diagonal().segment(TP, m) = wt;
    qp_.R[k].setZero();
    qp_.R[k].diagonal().segment(DT, m) = wt;
    // The torque increment's own weight (w_dtau, 0 when not given).
    for (int i = 0; i < m && !config_.w_dtau.empty(); ++i) {
      qp_.R[k](DT + i, DT + i) += config_.w_dtau[i];
    }
    qp_.R[k].diagonal().segment(V, 2 * m) = wx + wv;
    qp_.S[k].setZero();
    for (int i = 0; i < m; ++i) qp_.S[k](DT + i, TP + i) = wt(i);
    for (int i = 0; i < 2 * m; ++i) qp_.S[k](V + i, X + i) = -wx(i);
    qp_.q[k].setZero();
    qp_.r[k].setZero();

    qp_.lbu[k].segment(DT, m) = -dtau_max_;
    qp_.ubu[k].segment(DT, m) = dtau_max_;
    qp_.lbu[k].segment(V, 2 * m) = xi_min_;
    qp_.ubu[k].segment(V, 2 * m) = xi_max_;

    // Rows 0..m-1: the applied torque tau_prev + dtau within its box.
    qp_.C[k].setZero();
    qp_.D[k].setZero();
    for (int i = 0; i < m; ++i) {
      qp_.C[k](i, TP + i) = 1.0;
      qp_.D[k](i, DT + i) = 1.0;
      qp_.lg[k](i) = tau_min_(i);
      qp_.ug[k](i) = tau_max_(i);
    }
    // Output rows (their C block and bounds follow the linearisation);
    // stage 0 has none: x_0 is measured, nothing to choose.
    for (int a = 0; a < p; ++a) {
      const int lo_row = m + (ns ? 2 * a : a);
      const int hi_row = ns ? lo_row + 1 : lo_row;
      qp_.lg[k](lo_row) = qp_.lg[k](hi_row) = -kInf;
      qp_.ug[k](lo_row) = qp_.ug[k](hi_row) = kInf;
    }
  }
  // P + s >= P_min and P - s <= P_max.
  qp_.soft.assign(ns, {});
  for (int a = 0; a < ns; ++a) {
    qp_.soft[a].lower_rows = {m + 2 * a};
    qp_.soft[a].upper_rows = {m + 2 * a + 1};
    qp_.soft[a].Z = config_.output_penalty_l2;
    qp_.soft[a].z = config_.output_penalty_l1;
  }
  // Terminal: v_N has no stage of its own; minimising the two terminal
  // terms over an unbounded v_N leaves (xi - xi_d)' H (xi - xi_d) with
  // H = W_x W_v / (W_x + W_v), and xi_d is clamped to the state box that
  // would bound v_N.
  const double f = config_.terminal_factor;
  terminal_h_.resize(2 * m);
  qp_.Q[N].setZero();
  qp_.q[N].setZero();
  for (int i = 0; i < 2 * m; ++i) {
    double a = f * wx(i), b = f * wv(i);
    terminal_h_(i) = a + b > 0 ? a * b / (a + b) : 0.0;
    qp_.Q[N](X + i, X + i) = terminal_h_(i);
  }
  qp_.C[N].setZero();
  qp_.lg[N].setConstant(-kInf);
  qp_.ug[N].setConstant(kInf);
}

void MpcController::UpdateQp(const LinearModel& lin, const Eigen::VectorXd& xi,
                             const Eigen::VectorXd& xi_d, double dt_s) {
  const int m = m_, N = config_.horizon, p = p_;
  const int ns = config_.output_soft ? p : 0;
  const int X = 0, TP = 2 * m, DT = 0, V = m;
  qp_.x0.segment(X, 2 * m) = xi;
  qp_.x0.segment(TP, m) = tau_prev_;
  Eigen::VectorXd ref(2 * m);
  for (int k = 0; k <= N; ++k) {
    // xi_d over the horizon: extrapolated from its current value and rate
    // (the tracker sees xi_d only now, as when the admittance makes it).
    ref.head(m) = xi_d.head(m) + (k * dt_s) * xi_d.tail(m);
    ref.tail(m) = xi_d.tail(m);
    if (k == N) break;
    qp_.A[k].block(X, X, 2 * m, 2 * m) = lin.A;
    qp_.A[k].block(X, TP, 2 * m, m) = lin.B;
    qp_.B[k].block(X, DT, 2 * m, m) = lin.B;
    qp_.b[k].segment(X, 2 * m) = lin.w;
    qp_.r[k].segment(V, 2 * m) = -w_v_.cwiseProduct(ref);
    if (k == 0) continue;
    for (int a = 0; a < p; ++a) {
      const int lo_row = m + (ns ? 2 * a : a);
      const int hi_row = ns ? lo_row + 1 : lo_row;
      qp_.C[k].block(lo_row, X, 1, 2 * m) = lin.C.row(a);
      qp_.C[k].block(hi_row, X, 1, 2 * m) = lin.C.row(a);
      qp_.lg[k](lo_row) = out_min_(a) - lin.w_o(a);
      qp_.ug[k](hi_row) = out_max_(a) - lin.w_o(a);
    }
  }
  qp_.q[N].segment(X, 2 * m) =
      -terminal_h_.cwiseProduct(ref.cwiseMax(xi_min_).cwiseMin(xi_max_));
  if (!ns) {
    for (int a = 0; a < p; ++a) {
      qp_.C[N].block(m + a, X, 1, 2 * m) = lin.C.row(a);
      qp_.lg[N](m + a) = out_min_(a) - lin.w_o(a);
      qp_.ug[N](m + a) = out_max_(a) - lin.w_o(a);
    }
  }
}

void MpcController::Compute(const Observation& obs,
                            const std::vector<double>& reference, double dt_s,
                            double* ctrl) {
  const mjModel* m = obs.model();
  const double step_s = m->opt.timestep;
  if (dt_s > 0 && std::fabs(dt_s - step_s) > 1e-9 * step_s) {
    throw std::runtime_error(
        "mpc predicts in model timesteps: controller.period_s must equal the "
        "timestep (" +
        std::to_string(step_s) + " s), got " + std::to_string(dt_s) + " s");
  }
  tracker_.WriteHolds(obs, ctrl);
  Eigen::VectorXd q(m_), qd(m_);
  tracker_.Measure(obs, &q, &qd);
  Eigen::VectorXd xi(2 * m_), xi_d(2 * m_);
  xi << q, qd;
  for (int i = 0; i < 2 * m_; ++i) xi_d(i) = reference[i];
  // The measurement is one step old (sampled after the last step), and the
  // torque applied over that step is tau_prev: linearise about the
  // measured state with it, and start the horizon from the state it
  // predicts for now. This is paper B's fixed first input tau(k|k) = tau(k)
  // (eq. 26, d_3), with the delay in the sensor instead of the drive.
  const mjModel* own = model_.get();
  mjData* md = measured_.get();
  // Ground truth: the joints the MPC does not move, the plant's controls,
  // solver warm start, mocap bodies and applied forces (the hand's) are
  // taken as they truly are; only the moved joints are measured.
  const mjData* d = obs.GroundTruth();
  CopyState(own, d, md);
  mju_copy(md->ctrl, d->ctrl, own->nu);
  mju_copy(md->qacc_warmstart, d->qacc_warmstart, own->nv);
  mju_copy(md->xfrc_applied, d->xfrc_applied, 6 * own->nbody);
  mju_copy(md->qfrc_applied, d->qfrc_applied, own->nv);
  if (!started_) {
    // Start from the torque that holds the arm (gravity, Coriolis) in the
    // prediction model at the true state, so the rate limit does not let it
    // sag for the first milliseconds.
    ComputeBiasForce(own, md);
    for (int i = 0; i < m_; ++i) {
      double bias = md->qfrc_bias[tracker_.dof_ids()[i]];
      tau_prev_(i) = std::clamp(bias, tau_min_(i), tau_max_(i));
    }
    started_ = true;
  }
  for (int i = 0; i < m_; ++i) {
    md->qpos[own->jnt_qposadr[tracker_.joint_ids()[i]]] = q(i);
    md->qvel[tracker_.dof_ids()[i]] = qd(i);
  }
  const LinearModel& lin = linearizer_->Linearize(md, tau_prev_);
  UpdateQp(lin, linearizer_->nominal_next(), xi_d, step_s);
  solver_->SolveInto(qp_, &solution_);
  // From now on only the linearisation's parts change (UpdateQp): the
  // weights and bounds stay, the output rows follow the linearisation.
  qp_.changed.hessian = false;
  qp_.changed.constraints = p_ > 0;
  iterations_ = solution_.iterations;
  if (solution_.status != QpStatus::kSolved) {
    throw std::runtime_error(std::string("mpc: QP ") +
                             QpStatusName(solution_.status) + " after " +
                             std::to_string(solution_.iterations) +
                             " iterations (" + solver_->name() + ")");
  }
  objective_ = solution_.objective;
  const Eigen::VectorXd& u0 = solution_.u[0];
  Eigen::VectorXd tau = tau_prev_ + u0.head(m_);
  tau = tau.cwiseMax(tau_min_).cwiseMin(tau_max_);
  v0_ = u0.segment(m_, 2 * m_);
  if (p_ > 0) p_pred_ = lin.C * solution_.x[1].head(2 * m_) + lin.w_o;
  tracker_.WriteTorques(tau, m, ctrl);
  tau_prev_ = tau;
}

std::vector<std::string> MpcController::signal_names() const {
  std::vector<std::string> n = {"qp_iterations", "qp_objective"};
  for (int i = 0; i < m_; ++i) n.push_back("tau_" + config_.tracker.joints[i]);
  for (int i = 0; i < m_; ++i) n.push_back("v_q_" + config_.tracker.joints[i]);
  for (int a = 0; a < p_; ++a) n.push_back("p_pred_" + config_.output_axes[a]);
  return n;
}

void MpcController::Signals(double* out) const {
  *out++ = iterations_;
  *out++ = objective_;
  for (int i = 0; i < m_; ++i) *out++ = tau_prev_(i);
  for (int i = 0; i < m_; ++i) *out++ = v0_(i);
  for (int a = 0; a < p_; ++a) *out++ = p_pred_(a);
}

}  // namespace ortholab
