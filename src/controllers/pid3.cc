#include "controllers/pid3.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace ortholab {
namespace {

// A 2-link arm in a vertical plane (gravity loads both joints), torque motors
// with limits, joint position and velocity sensors. The example moves j1 and
// holds j2.
const char kPid3ExampleMjcf[] = R"(
<mujoco>
  <option timestep="0.001"/>
  <default><joint type="hinge" axis="0 1 0" armature="0.5" damping="0.1"/></default>
  <worldbody>
    <body name="link1">
      <joint name="j1"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="2"/>
      <body name="link2" pos="0.3 0 0">
        <joint name="j2"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor1" joint="j1" ctrllimited="true" ctrlrange="-60 60"/>
    <motor name="motor2" joint="j2" ctrllimited="true" ctrlrange="-30 30"/>
  </actuator>
  <sensor>
    <jointpos name="q1" joint="j1"/>
    <jointpos name="q2" joint="j2"/>
    <jointvel name="qd1" joint="j1"/>
    <jointvel name="qd2" joint="j2"/>
  </sensor>
</mujoco>)";

}  // namespace

// ------------------------------------------------------------ current loop

MotorCurrentLoop::MotorCurrentLoop(double T_m_s, double kp)
    : T_m_s_(T_m_s), kp_(kp) {
  ORTHOLAB_CHECK(T_m_s > 0, "T_m must be > 0");
  ORTHOLAB_CHECK(kp > 0, "current loop gain must be > 0");
}

void MotorCurrentLoop::Reset(double i0_A) {
  i_A_ = i0_A;
  integral_A_ = i0_A;
}

double MotorCurrentLoop::Pole(double dt_s) const {
  const double a = std::exp(-dt_s / T_m_s_);
  return 1.0 - kp_ * (1.0 - a) / a;
}

double MotorCurrentLoop::Step(double i_cmd_A, double dt_s) {
  if (dt_s <= 0) return i_A_;
  const double a = std::exp(-dt_s / T_m_s_);
  // PI zero at z = a cancels the motor pole: ki dT = kp (1 - a) / a.
  const double error_A = i_cmd_A - i_A_;
  integral_A_ += kp_ * (1.0 - a) / a * error_A;
  const double u_A = kp_ * error_A + integral_A_;
  // Exact solution of i' = (u - i) / T_m over the period, and its mean.
  const double mean_A = u_A + (i_A_ - u_A) * T_m_s_ / dt_s * (1.0 - a);
  i_A_ = u_A + (i_A_ - u_A) * a;
  return mean_A;
}

std::string CurrentLoopPeriodProblem(const Pid3Config& config, double period_s,
                                     double timestep_s) {
  const MotorCurrentLoop loop(config.T_m_s, config.current_kp);
  const double p = loop.Pole(period_s);
  if (p > 0.0 && p < 1.0) return "";
  // p > 0 <=> kp (1 - a) / a < 1 <=> exp(dT / T_m) < 1 + 1 / kp.
  const double max_s = config.T_m_s * std::log1p(1.0 / config.current_kp);
  char buf[512];
  const bool every_step = std::fabs(period_s - timestep_s) <= 1e-9 * timestep_s;
  if (every_step) {
    std::snprintf(buf, sizeof(buf),
                  "pid3's current loop (current_kp %g, T_m_s %g s) rings at "
                  "the control period timestep = %g s (pole %g; stable and "
                  "monotone for 0 < pole < 1): expected timestep < %g s "
                  "(T_m_s ln(1 + 1/current_kp)), or a lower current_kp or a "
                  "larger T_m_s",
                  config.current_kp, config.T_m_s, period_s, p, max_s);
  } else {
    std::snprintf(buf, sizeof(buf),
                  "pid3's current loop (current_kp %g, T_m_s %g s) rings at "
                  "the control period controller.period_s = %g s (timestep "
                  "%g s; pole %g; stable and monotone for 0 < pole < 1): "
                  "expected controller.period_s (a whole multiple of the "
                  "timestep) < %g s (T_m_s ln(1 + 1/current_kp)), or a lower "
                  "current_kp or a larger T_m_s",
                  config.current_kp, config.T_m_s, period_s, timestep_s, p,
                  max_s);
  }
  return buf;
}

std::string Pid3Config::PeriodProblem(double period_s,
                                      double timestep_s) const {
  return CurrentLoopPeriodProblem(*this, period_s, timestep_s);
}

void CheckCurrentLoopPeriod(const Pid3Config& config, double period_s,
                            double timestep_s) {
  std::string problem = CurrentLoopPeriodProblem(config, period_s, timestep_s);
  if (!problem.empty()) throw InputError("", "period_s", problem);
}

// -------------------------------------------------------------- controller

Pid3Controller::Pid3Controller(const Pid3Config& config,
                               const ControllerContext& context)
    : ConfiguredController(config),
      tracker_(config.tracker),
      period_s_(context.period_s) {
  const size_t m = config.tracker.joints.size();
  for (const auto* v :
       {&config.kp_pos_1ps, &config.ki_pos_1ps2, &config.kp_vel_Nmsprad,
        &config.ki_vel_Nmprad, &config.K_t_NmpA}) {
    ORTHOLAB_CHECK(v->size() == m, "expected " + std::to_string(m) +
                                       " gains, got " +
                                       std::to_string(v->size()));
  }
  current_loops_.assign(m, MotorCurrentLoop(config.T_m_s, config.current_kp));
}

ControllerEntry Pid3Controller::Entry() {
  return MakeControllerEntry<Pid3Controller, Pid3Config>(
      "pid3",
      "three-loop PID joint tracker (position, velocity, current over a "
      "motor lag; paper B's baseline)",
      kPid3ExampleMjcf,
      {{"type", "pid3"},
       {"joints", {"j1"}},
       {"actuators", {"motor1"}},
       {"position_signals", {"q1"}},
       {"velocity_signals", {"qd1"}}});
}

void Pid3Controller::Reset(const PlantView& plant) {
  tracker_.Reset(plant);
  // The control period the run loop will call with (the timestep or
  // controller.period_s); Compute re-checks any other period it sees.
  const double period_s =
      period_s_ > 0 ? period_s_ : plant.model()->opt.timestep;
  CheckCurrentLoopPeriod(config_, period_s, plant.model()->opt.timestep);
  checked_period_s_ = period_s;
  if (config_.gravity_compensation) {
    model_ = LoadControllerModel(plant, config_.model_path, "model");
    data_.reset(mj_makeData(model_.get()));
  } else {
    model_.reset();
    data_.reset();
  }
  const int m = tracker_.size();
  pos_integral_radps_ = Eigen::VectorXd::Zero(m);
  vel_integral_Nm_ = Eigen::VectorXd::Zero(m);
  error_rad_ = v_cmd_radps_ = i_cmd_A_ = tau_Nm_ = Eigen::VectorXd::Zero(m);
  for (auto& loop : current_loops_) loop.Reset(0.0);
  started_ = false;
}

void Pid3Controller::Compute(const Observation& obs,
                             const std::vector<double>& reference, double dt_s,
                             double* ctrl) {
  const int m = tracker_.size();
  ORTHOLAB_CHECK(static_cast<int>(reference.size()) == 2 * m,
                 "expected " + std::to_string(2 * m) + " references, got " +
                     std::to_string(reference.size()));
  if (dt_s > 0 && dt_s != checked_period_s_) {
    // A caller that runs it at another period than Reset saw.
    CheckCurrentLoopPeriod(config_, dt_s, obs.model()->opt.timestep);
    checked_period_s_ = dt_s;
  }
  Eigen::VectorXd q, qd;
  tracker_.Measure(obs, &q, &qd);
  if (config_.gravity_compensation) {
    // Ground truth: the feed-forward is evaluated at the plant's true state
    // of every joint (documented in pid3.h and docs/spec.md), on the
    // controller's own model.
    CopyState(model_.get(), obs.GroundTruth(), data_.get());
    ComputeBiasForce(model_.get(), data_.get());
  }
  const std::vector<int>& dofs = tracker_.dof_ids();
  for (int i = 0; i < m; ++i) {
    const double ff_Nm =
        config_.gravity_compensation ? data_->qfrc_bias[dofs[i]] : 0.0;
    if (!started_) {
      // The drive was holding the arm before the run: its current already
      // carries the feed-forward torque.
      current_loops_[i].Reset(ff_Nm / config_.K_t_NmpA[i]);
    }
    double lo_Nm, hi_Nm;
    tracker_.TorqueRange(i, obs.model(), &lo_Nm, &hi_Nm);

    // Position loop (P or PI), the velocity reference (a fraction) fed
    // forward.
    error_rad_(i) = reference[i] - q(i);
    const double pos_step = config_.ki_pos_1ps2[i] * error_rad_(i) * dt_s;
    // Velocity loop (PI).
    auto torque = [&](double pos_integral, double vel_integral, double* v_cmd) {
      *v_cmd = config_.velocity_feedforward * reference[m + i] +
               config_.kp_pos_1ps[i] * error_rad_(i) + pos_integral;
      return config_.kp_vel_Nmsprad[i] * (*v_cmd - qd(i)) + vel_integral +
             ff_Nm;
    };
    double v_cmd;
    torque(pos_integral_radps_(i) + pos_step, 0.0, &v_cmd);
    const double vel_step = config_.ki_vel_Nmprad[i] * (v_cmd - qd(i)) * dt_s;
    double new_pos = pos_integral_radps_(i) + pos_step;
    double new_vel = vel_integral_Nm_(i) + vel_step;
    double tau_cmd_Nm = torque(new_pos, new_vel, &v_cmd);
    if (config_.anti_windup &&
        ((tau_cmd_Nm > hi_Nm && vel_step + pos_step > 0) ||
         (tau_cmd_Nm < lo_Nm && vel_step + pos_step < 0))) {
      // Saturated and integrating further into it: hold both integrators.
      new_pos = pos_integral_radps_(i);
      new_vel = vel_integral_Nm_(i);
      tau_cmd_Nm = torque(new_pos, new_vel, &v_cmd);
    }
    pos_integral_radps_(i) = new_pos;
    vel_integral_Nm_(i) = new_vel;
    v_cmd_radps_(i) = v_cmd;
    // The drive never asks for more current than the motor's limit.
    i_cmd_A_(i) = std::clamp(tau_cmd_Nm, lo_Nm, hi_Nm) / config_.K_t_NmpA[i];
    tau_Nm_(i) =
        config_.K_t_NmpA[i] * current_loops_[i].Step(i_cmd_A_(i), dt_s);
  }
  started_ = true;
  tracker_.WriteTorques(tau_Nm_, obs.model(), ctrl);
  tracker_.WriteHolds(obs, ctrl);
}

std::vector<std::string> Pid3Controller::signal_names() const {
  std::vector<std::string> names;
  for (const auto& j : config_.tracker.joints) {
    for (const char* s : {".error_rad", ".v_cmd_radps", ".i_cmd_A", ".tau_Nm"})
      names.push_back(j + s);
  }
  return names;
}

void Pid3Controller::Signals(double* out) const {
  for (int i = 0; i < tracker_.size(); ++i) {
    *out++ = error_rad_(i);
    *out++ = v_cmd_radps_(i);
    *out++ = i_cmd_A_(i);
    *out++ = tau_Nm_(i);
  }
}

}  // namespace ortholab
