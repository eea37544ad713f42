// Position-based impedance controllers of paper A (Su et al.): the fixed
// impedance driven by the force error (eq. 3-4) and the indirect adaptive
// impedance with online estimates of the bone's stiffness and position
// (section 3; update law derived in docs/paper_a.md).
#pragma once

#include <ortholab/config.h>

#include <Eigen/Dense>
#include <algorithm>

#include "controllers/registry.h"

namespace ortholab {

// m dd(y) + b d(y) + k y = u, discretised exactly for an input held over each
// step (zero-order hold), so the filter is the continuous model at its
// samples whatever the control period.
class SecondOrderFilter {
 public:
  SecondOrderFilter(double m, double b, double k);
  void Reset(double y = 0.0, double ydot = 0.0);
  // Advances by dt_s with u held; dt_s <= 0 leaves the state as it is.
  void Step(double u, double dt_s);
  double y() const { return state_(0); }
  double ydot() const { return state_(1); }

 private:
  double m_, b_, k_;
  double cached_dt_s_ = -1.0;
  Eigen::Matrix2d phi_;
  Eigen::Vector2d gamma_;
  Eigen::Vector2d state_ = Eigen::Vector2d::Zero();
};

// Limits how fast a position command may move: the push rods' maximum
// speed. A speed of 0 means no limit.
class RateLimiter {
 public:
  explicit RateLimiter(double max_speed_mps) : max_speed_mps_(max_speed_mps) {}
  void Reset(double value) { value_ = value; }
  double Next(double target, double dt_s) {
    if (max_speed_mps_ <= 0 || dt_s <= 0) return value_ = target;
    double step = max_speed_mps_ * dt_s;
    value_ += std::clamp(target - value_, -step, step);
    return value_;
  }

 private:
  double max_speed_mps_;
  double value_ = 0.0;
};

// A 1-DoF plant both controllers' registry examples run on: a PD servo
// carriage against a tendon spring, with a load cell and a position sensor.
extern const char kSpringExampleMjcf[];

// Fields both paper-A controllers share (same names in their JSON). kd's
// range differs: the fixed impedance allows a pure damper (kd = 0), the
// adaptive law divides by k_d + k~_e and needs kd > 0.
struct ImpedanceBaseConfig {
  double md = 1.0;    // kg, target inertia
  double bd = 100.0;  // N s/m, target damping
  double kd = 800.0;  // N/m, target stiffness
  // The push rods' maximum speed, as a limit on the command (0 = none).
  double max_speed_mps = 0.0;
  std::string force_signal = "force";              // channel read as f
  std::string position_signal = "position";        // channel read as x
  std::vector<std::string> actuators = {"drive"};  // commanded x_c

  template <class Archive>
  void SerializeBase(Archive* a, Range kd_range) {
    a->Visit(ORTHOLAB_NVP(md), {"kg", "target inertia m_d", Range::Positive()});
    a->Visit(ORTHOLAB_NVP(bd),
             {"N s/m", "target damping b_d", Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(kd), {"N/m", "target stiffness k_d", kd_range});
    a->Visit(ORTHOLAB_NVP(max_speed_mps),
             {"m/s", "the push rods' speed limit on the command (0 = none)",
              Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(force_signal),
             {"", "measured channel read as the contact force f (N)"});
    a->Visit(ORTHOLAB_NVP(position_signal),
             {"", "measured channel read as the position x (m)"});
    a->Visit(ORTHOLAB_NVP(actuators),
             {"", "position actuators commanded with x_c (m)"});
  }
  void ValidateBase(JsonReader& r) const {
    if (actuators.empty()) {
      r.Fail("actuators", "expected at least one actuator");
    }
  }
};

struct ImpedanceConfig : ImpedanceBaseConfig {
  double x_d_m = 0.0;  // rest point of the impedance
  // When > 0 the rest point follows the reference through a nominal bone:
  // x_d = x_d_m + f_r / nominal_ke_Npm (zero steady error if the bone is the
  // nominal one and x_d_m its rest position).
  double nominal_ke_Npm = 0.0;

  template <class Archive>
  void Serialize(Archive* a) {
    SerializeBase(a, Range::NonNegative());
    a->Visit(ORTHOLAB_NVP(x_d_m), {"m", "rest point x_d of the impedance"});
    a->Visit(
        ORTHOLAB_NVP(nominal_ke_Npm),
        {"N/m", "when > 0, x_d = x_d_m + f_r / nominal_ke_Npm (a known bone)",
         Range::NonNegative()});
  }
  void Validate(JsonReader& r) const { ValidateBase(r); }
};

class ImpedanceController : public ConfiguredController<ImpedanceConfig> {
 public:
  explicit ImpedanceController(const ImpedanceConfig& config);
  static ControllerEntry Entry();

  void Reset(const PlantView& plant) override;
  void Compute(const Observation& obs, const std::vector<double>& reference,
               double dt_s, double* ctrl) override;
  std::vector<std::string> signal_names() const override;
  void Signals(double* out) const override;

 private:
  SecondOrderFilter filter_;
  RateLimiter limiter_;
  int force_adr_ = -1, position_adr_ = -1;
  std::vector<int> actuators_;
  bool started_ = false;
  double error_N_ = 0.0;
  double x_d_m_ = 0.0;
  double x_c_m_ = 0.0;
};

struct AdaptiveImpedanceConfig : ImpedanceBaseConfig {
  double xi1 = 50.0;     // stiffness adaptation gain
  double xi2 = 80.0;     // position adaptation gain
  double ke0_Npm = 0.0;  // k~_e(0)
  double xe0_m = 0.0;    // x~_e(0)
  // Lower bound of k~_e (projection): the estimate never falls below it, so
  // x_d = f_r / k~_eq + x~_e is finite from the first step even at
  // k~_e(0) = 0. A priori knowledge: no bone is softer than this.
  double ke_min_Npm = 100.0;

  template <class Archive>
  void Serialize(Archive* a) {
    SerializeBase(a, Range::Positive());
    a->Visit(ORTHOLAB_NVP(xi1),
             {"1/(m^2 s)", "stiffness adaptation gain (SI units)",
              Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(xi2),
             {"1/s", "position adaptation gain", Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(ke0_Npm),
             {"N/m", "initial stiffness estimate", Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(xe0_m), {"m", "initial bone position estimate"});
    a->Visit(ORTHOLAB_NVP(ke_min_Npm),
             {"N/m", "lower bound of the stiffness estimate (projection)",
              Range::Positive()});
  }
  void Validate(JsonReader& r) const { ValidateBase(r); }
};

class AdaptiveImpedanceController
    : public ConfiguredController<AdaptiveImpedanceConfig> {
 public:
  explicit AdaptiveImpedanceController(const AdaptiveImpedanceConfig& config);
  static ControllerEntry Entry();

  void Reset(const PlantView& plant) override;
  void Compute(const Observation& obs, const std::vector<double>& reference,
               double dt_s, double* ctrl) override;
  std::vector<std::string> signal_names() const override;
  void Signals(double* out) const override;

  double ke_hat_Npm() const;
  double xe_hat_m() const;

 private:
  SecondOrderFilter filter_;
  RateLimiter limiter_;
  int force_adr_ = -1, position_adr_ = -1;
  std::vector<int> actuators_;
  bool started_ = false;
  // Linear parameterisation of the estimates: theta_k = k~_e,
  // theta_x = k~_e x~_e, so f~_e = theta_k x - theta_x.
  double theta_k_ = 0.0, theta_x_ = 0.0;
  double f_hat_N_ = 0.0, x_d_m_ = 0.0, x_c_m_ = 0.0;
};

}  // namespace ortholab
