#include "controllers/pid3.h"

#include <algorithm>
#include <cmath>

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

// ------------------------------------------------------------------ config

void Pid3Config::Read(JsonReader& r) {
  tracker.Read(r);
  const size_t m = tracker.joints.size();
  kp_pos_1ps = ReadPerJoint(r, "kp_pos_1ps", kp_pos_1ps, m, Range::Positive());
  ki_pos_1ps2 =
      ReadPerJoint(r, "ki_pos_1ps2", ki_pos_1ps2, m, Range::NonNegative());
  kp_vel_Nmsprad =
      ReadPerJoint(r, "kp_vel_Nmsprad", kp_vel_Nmsprad, m, Range::Positive());
  ki_vel_Nmprad =
      ReadPerJoint(r, "ki_vel_Nmprad", ki_vel_Nmprad, m, Range::NonNegative());
  K_t_NmpA = ReadPerJoint(r, "K_t_NmpA", K_t_NmpA, m, Range::Positive());
  current_kp = r.Number("current_kp", current_kp, Range::Positive());
  T_m_s = r.Number("T_m_s", T_m_s, Range::Positive());
  velocity_feedforward = r.Number("velocity_feedforward", velocity_feedforward,
                                  Range::Closed(0.0, 1.0));
  gravity_compensation = r.Bool("gravity_compensation", gravity_compensation);
  anti_windup = r.Bool("anti_windup", anti_windup);
}

Json Pid3Config::ToJson() const {
  Json j = tracker.ToJson();
  j["kp_pos_1ps"] = PerJointToJson(kp_pos_1ps);
  j["ki_pos_1ps2"] = PerJointToJson(ki_pos_1ps2);
  j["kp_vel_Nmsprad"] = PerJointToJson(kp_vel_Nmsprad);
  j["ki_vel_Nmprad"] = PerJointToJson(ki_vel_Nmprad);
  j["K_t_NmpA"] = PerJointToJson(K_t_NmpA);
  j["current_kp"] = current_kp;
  j["T_m_s"] = T_m_s;
  j["velocity_feedforward"] = velocity_feedforward;
  j["gravity_compensation"] = gravity_compensation;
  j["anti_windup"] = anti_windup;
  return j;
}

// -------------------------------------------------------------- controller

Pid3Controller::Pid3Controller(const Pid3Config& config)
    : config_(config), tracker_(config.tracker) {
  const size_t m = config.tracker.joints.size();
  for (const auto* v :
       {&config.kp_pos_1ps, &config.ki_pos_1ps2, &config.kp_vel_Nmsprad,
        &config.ki_vel_Nmprad, &config.K_t_NmpA}) {
    ORTHOLAB_CHECK(v->size() == m, "expected " + std::to_string(m) +
                                       " gains, got " +
                                       std::to_string(v->size()));
  }
  // Whether the current loop rings depends on the control period too: that
  // is checked in Compute.
  current_loops_.assign(m, MotorCurrentLoop(config.T_m_s, config.current_kp));
}

ControllerEntry Pid3Controller::Entry() {
  ControllerEntry e;
  e.type = "pid3";
  e.summary =
      "three-loop PID joint tracker (position, velocity, current over a "
      "motor lag; paper B's baseline)";
  e.make = [](JsonReader& r) {
    Pid3Config c;
    c.Read(r);
    r.Finish();
    return std::make_unique<Pid3Controller>(c);
  };
  e.example_mjcf = kPid3ExampleMjcf;
  e.example_config = {{"type", "pid3"},
                      {"joints", {"j1"}},
                      {"actuators", {"motor1"}},
                      {"position_signals", {"q1"}},
                      {"velocity_signals", {"qd1"}}};
  return e;
}

void Pid3Controller::Reset(const Plant& plant) {
  tracker_.Reset(plant);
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
  Eigen::VectorXd q, qd;
  tracker_.Measure(obs, &q, &qd);
  const std::vector<int>& dofs = tracker_.dof_ids();
  for (int i = 0; i < m; ++i) {
    const double ff_Nm =
        config_.gravity_compensation ? obs.GroundTruth()->qfrc_bias[dofs[i]] : 0.0;
    if (!started_) {
      // The drive was holding the arm before the run: its current already
      // carries the feed-forward torque.
      current_loops_[i].Reset(ff_Nm / config_.K_t_NmpA[i]);
    }
    if (dt_s > 0 && current_loops_[i].Pole(dt_s) < 0.0) {
      throw InputError("", "controller.current_kp",
                       "the current loop rings at this control period "
                       "(pole " +
                           std::to_string(current_loops_[i].Pole(dt_s)) +
                           " < 0): lower current_kp or raise T_m_s");
    }
    double lo_Nm, hi_Nm;
    tracker_.TorqueRange(i, obs.model, &lo_Nm, &hi_Nm);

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
  tracker_.WriteTorques(tau_Nm_, obs.model, ctrl);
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

Json Pid3Controller::Config() const { return config_.ToJson(); }

}  // namespace ortholab
