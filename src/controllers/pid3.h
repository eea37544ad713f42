// Paper B's baseline joint tracker: the industrial three-loop cascade per
// moved joint, position (P or PI) -> velocity (PI) -> current (PI) over a
// first-order model of the motor's electrical lag. Derivation, gains and
// their tuning: docs/paper_b_controllers.md.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "controllers/joint_tracker.h"
#include "controllers/registry.h"
#include "model/binding.h"

namespace ortholab {

// The innermost loop of one drive, in current units (A): the motor's
// electrical lag i' = (u - i) / T_m, discretised exactly for u held over the
// control period, under a discrete PI whose zero cancels the motor's pole,
// so the closed loop is first order: i(k) = r (1 - p^k) for a step r, with
// p = 1 - kp (1 - a) / a and a = exp(-dT / T_m).
class MotorCurrentLoop {
 public:
  MotorCurrentLoop(double T_m_s, double kp);
  // Starts at rest carrying i0_A (the integrator holds it).
  void Reset(double i0_A);
  // Advances by dt_s with the command i_cmd_A held; returns the mean current
  // over the period (what the joint's torque impulse sees). dt_s <= 0 leaves
  // the state as it is and returns the present current.
  double Step(double i_cmd_A, double dt_s);
  double current_A() const { return i_A_; }
  // The closed loop's pole p for period dt_s (stable and monotone for
  // 0 < p < 1).
  double Pole(double dt_s) const;

 private:
  double T_m_s_, kp_;
  double i_A_ = 0.0;         // motor current
  double integral_A_ = 0.0;  // the PI's integral term (in its output units)
};

struct Pid3Config {
  JointTrackerConfig tracker;
  // Per moved joint (JSON: a number for all, an array of m, or an object
  // by joint name or index: ListShape::PerJoint).
  std::vector<double> kp_pos_1ps = {40.0};       // position loop
  std::vector<double> ki_pos_1ps2 = {0.0};       // position loop integral
  std::vector<double> kp_vel_Nmsprad = {200.0};  // velocity loop
  std::vector<double> ki_vel_Nmprad = {4000.0};  // velocity loop integral
  std::vector<double> K_t_NmpA = {1.0};  // torque constant (incl. gear ratio)
  double current_kp = 1.0;               // current loop gain (dimensionless)
  double T_m_s = 0.002;                  // motor electrical time constant L/R
  // Fraction of the reference velocity fed forward into the velocity loop.
  // 0 is the classic cascade (the position loop alone makes the velocity
  // command, so the joint lags a moving reference by about v / kp_pos), 1
  // cancels that lag.
  double velocity_feedforward = 0.0;
  // Adds the bias force (gravity, Coriolis) of the moved dofs to the torque
  // command, as drives with a dynamic model do: computed on the
  // controller's own model (`model`) at the plant's true state of every
  // joint (ground truth, read through obs.GroundTruth()).
  bool gravity_compensation = true;
  // Conditional integration: integrators stop while the torque command is
  // saturated at the actuator's limit and the error pushes further into it.
  bool anti_windup = true;
  // The feed-forward's model as written in the spec ("" = a copy of the
  // plant's), and resolved against the spec file while reading.
  std::string model;
  std::string model_path;  // not a field: filled from `model`

  template <class Archive>
  void Serialize(Archive* a) {
    a->Inline(&tracker);
    const ListShape per_joint = ListShape::PerJoint(tracker.joints);
    a->Visit(ORTHOLAB_NVP(kp_pos_1ps),
             {"1/s", "position loop gain", Range::Positive(), per_joint});
    a->Visit(ORTHOLAB_NVP(ki_pos_1ps2), {"1/s^2", "position loop integral gain",
                                         Range::NonNegative(), per_joint});
    a->Visit(ORTHOLAB_NVP(kp_vel_Nmsprad),
             {"N m s/rad", "velocity loop gain", Range::Positive(), per_joint});
    a->Visit(ORTHOLAB_NVP(ki_vel_Nmprad),
             {"N m/rad", "velocity loop integral gain", Range::NonNegative(),
              per_joint});
    a->Visit(ORTHOLAB_NVP(K_t_NmpA),
             {"N m/A", "torque constant, gear ratio included",
              Range::Positive(), per_joint});
    a->Visit(ORTHOLAB_NVP(current_kp),
             {"", "current loop gain (its integral cancels the motor pole)",
              Range::Positive()});
    a->Visit(ORTHOLAB_NVP(T_m_s),
             {"s", "motor electrical time constant L/R", Range::Positive()});
    a->Visit(ORTHOLAB_NVP(velocity_feedforward),
             {"",
              "fraction of the reference velocity fed into the velocity "
              "loop (0 = the classic cascade)",
              Range::Closed(0.0, 1.0)});
    a->Visit(ORTHOLAB_NVP(gravity_compensation),
             {"",
              "add the bias force (gravity, Coriolis) of `model` at the "
              "plant's true state to the torque command"});
    a->Visit(ORTHOLAB_NVP(anti_windup),
             {"",
              "hold the integrators while the torque is saturated and "
              "the error pushes further into the limit"});
    a->Visit(ORTHOLAB_NVP(model),
             ControllerModelMeta("the gravity feed-forward is computed on"));
  }
  // The resolve step: `model` found like the spec's own model.
  void Resolve(const std::string& file, const std::string& path) {
    model_path =
        ResolveControllerModelPath(model, file, JoinPath(path, "model"));
  }
  // What is wrong with the current loop at this control period ("" when
  // it is stable and monotone): CurrentLoopPeriodProblem.
  std::string PeriodProblem(double period_s, double timestep_s) const;
};

// Throws InputError unless the current loop is stable and monotone
// (0 < p < 1) at the control period period_s: naming `timestep` when the
// controller runs every timestep_s, and controller.period_s when it runs
// less often. Stable for period_s < T_m_s ln(1 + 1 / current_kp).
std::string CurrentLoopPeriodProblem(const Pid3Config& config, double period_s,
                                     double timestep_s);
// Throws InputError("", "period_s", CurrentLoopPeriodProblem) unless it
// is "".
void CheckCurrentLoopPeriod(const Pid3Config& config, double period_s,
                            double timestep_s);

class Pid3Controller : public ConfiguredController<Pid3Config> {
 public:
  // context.period_s 0: every timestep.
  explicit Pid3Controller(const Pid3Config& config,
                          const ControllerContext& context = {});
  static ControllerEntry Entry();

  // Also rejects a control period at which the current loop rings
  // (CheckCurrentLoopPeriod), before the run starts.
  void Reset(const PlantView& plant) override;
  void Compute(const Observation& obs, const std::vector<double>& reference,
               double dt_s, double* ctrl) override;
  int reference_size() const override {
    return 2 * static_cast<int>(config_.tracker.joints.size());
  }
  std::vector<std::string> reference_names() const override {
    return tracker_.ReferenceNames();
  }
  std::vector<std::string> signal_names() const override;
  void Signals(double* out) const override;

 private:
  JointTracker tracker_;
  std::vector<MotorCurrentLoop> current_loops_;
  // The gravity feed-forward's own model and data (controller.model).
  ModelPtr model_;
  DataPtr data_;
  double period_s_ = 0.0;          // the control period (its context)
  double checked_period_s_ = 0.0;  // last period Compute checked
  bool started_ = false;
  // Integral terms in their loop's output units (rad/s and N m), so a
  // saturation clamp or a gain change never makes them jump.
  Eigen::VectorXd pos_integral_radps_, vel_integral_Nm_;
  // Logged per joint.
  Eigen::VectorXd error_rad_, v_cmd_radps_, i_cmd_A_, tau_Nm_;
};

}  // namespace ortholab
