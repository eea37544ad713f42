#include "controllers/impedance.h"

#include <algorithm>
#include <unsupported/Eigen/MatrixFunctions>

#include "core/error.h"
#include "model/binding.h"

namespace ortholab {

const char kSpringExampleMjcf[] = R"(
<mujoco>
  <option timestep="0.001" gravity="0 0 0"/>
  <worldbody>
    <body name="carriage">
      <joint name="x" type="slide" axis="0 0 1"/>
      <geom type="box" size=".02 .02 .01" mass="1"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="bone" stiffness="800" springlength="0"><joint joint="x" coef="1"/></fixed>
  </tendon>
  <actuator>
    <general name="drive" joint="x" gainprm="40000" biastype="affine" biasprm="0 -40000 -400"/>
  </actuator>
  <sensor>
    <actuatorfrc name="force" actuator="drive"/>
    <jointpos name="position" joint="x"/>
  </sensor>
</mujoco>)";

SecondOrderFilter::SecondOrderFilter(double m, double b, double k)
    : m_(m), b_(b), k_(k) {
  ORTHOLAB_CHECK(m > 0, "filter mass must be > 0");
}

void SecondOrderFilter::Reset(double y, double ydot) { state_ << y, ydot; }

void SecondOrderFilter::Step(double u, double dt_s) {
  if (dt_s <= 0) return;
  if (dt_s != cached_dt_s_) {
    Eigen::Matrix3d aug = Eigen::Matrix3d::Zero();
    aug(0, 1) = 1.0;
    aug(1, 0) = -k_ / m_;
    aug(1, 1) = -b_ / m_;
    aug(1, 2) = 1.0 / m_;
    Eigen::Matrix3d e = (aug * dt_s).exp();
    phi_ = e.topLeftCorner<2, 2>();
    gamma_ = e.topRightCorner<2, 1>();
    cached_dt_s_ = dt_s;
  }
  state_ = phi_ * state_ + gamma_ * u;
}

// ---------------------------------------------------------------- impedance

ImpedanceController::ImpedanceController(const ImpedanceConfig& config)
    : ConfiguredController(config),
      filter_(config.md, config.bd, config.kd),
      limiter_(config.max_speed_mps) {}

ControllerEntry ImpedanceController::Entry() {
  return MakeControllerEntry<ImpedanceController, ImpedanceConfig>(
      "impedance",
      "fixed position-based impedance driven by the force error (paper A eq. "
      "4)",
      kSpringExampleMjcf,
      {{"type", "impedance"}, {"md", 1.0}, {"bd", 100.0}, {"kd", 800.0}});
}

void ImpedanceController::Reset(const PlantView& plant) {
  force_adr_ = BindChannel(plant, config_.force_signal, "force_signal");
  position_adr_ =
      BindChannel(plant, config_.position_signal, "position_signal");
  actuators_ = BindActuators(plant, config_.actuators, "actuators");
  filter_.Reset();
  started_ = false;
  error_N_ = 0.0;
  x_d_m_ = x_c_m_ = config_.x_d_m;
}

void ImpedanceController::Compute(const Observation& obs,
                                  const std::vector<double>& reference,
                                  double dt_s, double* ctrl) {
  const double f_r = reference[0];
  if (!started_) {
    // The impedance starts where the robot is, at rest.
    filter_.Reset(obs.channel(position_adr_), 0.0);
    limiter_.Reset(obs.channel(position_adr_));
    started_ = true;
  }
  error_N_ = f_r - obs.channel(force_adr_);
  x_d_m_ = config_.x_d_m +
           (config_.nominal_ke_Npm > 0 ? f_r / config_.nominal_ke_Npm : 0.0);
  // md xdd_c + bd xd_c + kd (x_c - x_d) = f_r - f (eq. 4 with x_d held over
  // the step, as the paper's eq. 9 assumes), so a change of x_d is filtered
  // by the impedance instead of jumping to the servo.
  filter_.Step(config_.kd * x_d_m_ + error_N_, dt_s);
  x_c_m_ = limiter_.Next(filter_.y(), dt_s);
  for (int a : actuators_) ctrl[a] = x_c_m_;
}

std::vector<std::string> ImpedanceController::signal_names() const {
  return {"error_N", "dx_m", "x_d_m", "x_c_m"};
}

void ImpedanceController::Signals(double* out) const {
  out[0] = error_N_;
  out[1] = x_c_m_ - x_d_m_;
  out[2] = x_d_m_;
  out[3] = x_c_m_;
}

// ------------------------------------------------------- adaptive impedance

AdaptiveImpedanceController::AdaptiveImpedanceController(
    const AdaptiveImpedanceConfig& config)
    : ConfiguredController(config),
      filter_(config.md, config.bd, config.kd),
      limiter_(config.max_speed_mps) {}

ControllerEntry AdaptiveImpedanceController::Entry() {
  return MakeControllerEntry<AdaptiveImpedanceController,
                             AdaptiveImpedanceConfig>(
      "adaptive_impedance",
      "indirect adaptive impedance with online bone stiffness and position "
      "estimates (paper A section 3)",
      kSpringExampleMjcf,
      {{"type", "adaptive_impedance"}, {"xi1", 50.0}, {"xi2", 80.0}});
}

void AdaptiveImpedanceController::Reset(const PlantView& plant) {
  force_adr_ = BindChannel(plant, config_.force_signal, "force_signal");
  position_adr_ =
      BindChannel(plant, config_.position_signal, "position_signal");
  actuators_ = BindActuators(plant, config_.actuators, "actuators");
  theta_k_ = std::max(config_.ke0_Npm, config_.ke_min_Npm);
  theta_x_ = theta_k_ * config_.xe0_m;
  started_ = false;
  f_hat_N_ = x_d_m_ = x_c_m_ = 0.0;
  filter_.Reset();
}

double AdaptiveImpedanceController::ke_hat_Npm() const { return theta_k_; }
double AdaptiveImpedanceController::xe_hat_m() const {
  return theta_x_ / theta_k_;
}

void AdaptiveImpedanceController::Compute(const Observation& obs,
                                          const std::vector<double>& reference,
                                          double dt_s, double* ctrl) {
  const double f_r = reference[0];
  const double f = obs.channel(force_adr_);
  const double x = obs.channel(position_adr_);
  if (!started_) {
    // The impedance starts where the robot is, at rest.
    filter_.Reset(x, 0.0);
    limiter_.Reset(x);
    started_ = true;
  }
  // Estimator (eq. 28 with Pi = diag(1/xi1, 1/xi2)):
  //   d(k~)/dt = -xi1 x (f~ - f),  d(k~ x~)/dt = xi2 (f~ - f),
  // integrated in the linear parameters, so no division happens here.
  // Backward Euler over the step (x, f held): the new residual is the old one
  // divided by 1 + dt (xi1 x^2 + xi2), which is stable for any gains (forward
  // Euler diverges once dt (xi1 x^2 + xi2) > 2). The projection then keeps
  // k~ >= ke_min.
  const double eps_N = (theta_k_ * x - theta_x_ - f) /
                       (1.0 + dt_s * (config_.xi1 * x * x + config_.xi2));
  theta_k_ =
      std::max(theta_k_ - config_.xi1 * x * eps_N * dt_s, config_.ke_min_Npm);
  theta_x_ += config_.xi2 * eps_N * dt_s;
  f_hat_N_ = theta_k_ * x - theta_x_;
  // x_d = f_r / k~_eq + x~_e, k~_eq = kd k~ / (kd + k~)  (eq. 16).
  x_d_m_ = f_r * (1.0 / theta_k_ + 1.0 / config_.kd) + theta_x_ / theta_k_;
  // Impedance about x_d driven by the contact force (eq. 9):
  //   md xdd_c + bd xd_c + kd (x_c - x_d) = -f.
  filter_.Step(config_.kd * x_d_m_ - f, dt_s);
  x_c_m_ = limiter_.Next(filter_.y(), dt_s);
  for (int a : actuators_) ctrl[a] = x_c_m_;
}

std::vector<std::string> AdaptiveImpedanceController::signal_names() const {
  return {"ke_hat_Npm", "xe_hat_m", "f_hat_N", "x_d_m", "x_c_m"};
}

void AdaptiveImpedanceController::Signals(double* out) const {
  out[0] = theta_k_;
  out[1] = theta_x_ / theta_k_;
  out[2] = f_hat_N_;
  out[3] = x_d_m_;
  out[4] = x_c_m_;
}

}  // namespace ortholab
