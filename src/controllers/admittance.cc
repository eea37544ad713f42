#include "controllers/admittance.h"

#include <algorithm>
#include <cmath>

#include "controllers/registry.h"
#include "core/error.h"
#include "model/binding.h"

namespace ortholab {
namespace {

// A 3-link arm in the horizontal plane (gravity along the joint axes, so the
// hand alone moves it) with a tool body carrying the wrist force sensor and
// the end-effector site; the registry example drives it with pid3.
const char kAdmittanceExampleMjcf[] = R"(
<mujoco>
  <option timestep="0.001"/>
  <default><joint type="hinge" axis="0 0 1" armature="0.2" damping="0.5"/></default>
  <worldbody>
    <body name="l1">
      <joint name="j1"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="2"/>
      <body name="l2" pos="0.3 0 0">
        <joint name="j2"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1.5"/>
        <body name="l3" pos="0.3 0 0">
          <joint name="j3"/>
          <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.025" mass="1"/>
          <body name="tool" pos="0.2 0 0">
            <site name="wrist"/>
            <geom type="sphere" size="0.02" mass="0.2"/>
            <site name="ee" pos="0.05 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor1" joint="j1" ctrllimited="true" ctrlrange="-80 80"/>
    <motor name="motor2" joint="j2" ctrllimited="true" ctrlrange="-60 60"/>
    <motor name="motor3" joint="j3" ctrllimited="true" ctrlrange="-40 40"/>
  </actuator>
  <sensor>
    <jointpos name="q1" joint="j1"/>
    <jointpos name="q2" joint="j2"/>
    <jointpos name="q3" joint="j3"/>
    <jointvel name="qd1" joint="j1"/>
    <jointvel name="qd2" joint="j2"/>
    <jointvel name="qd3" joint="j3"/>
    <force name="wrist_force" site="wrist"/>
  </sensor>
</mujoco>)";

const char* const kAxisNames[3] = {"x", "y", "z"};

}  // namespace

// ---------------------------------------------------------------- filter

AdmittanceFilter::AdmittanceFilter(double M_kg, double D_Nspm, double K_Npm)
    : M_(M_kg), D_(D_Nspm), K_(K_Npm) {
  ORTHOLAB_CHECK(M_kg > 0 && D_Nspm >= 0 && K_Npm >= 0,
                 "admittance needs M > 0, D >= 0, K >= 0");
}

void AdmittanceFilter::Reset(double x0_m) {
  x0_m_ = x0_m;
  x_m_ = F1_N_ = v1_ = v2_ = 0.0;
}

double AdmittanceFilter::Step(double F_N, double dt_s) {
  if (dt_s <= 0) return v1_;
  const double a0 = M_ + D_ * dt_s + K_ * dt_s * dt_s;
  const double a1 = -(2.0 * M_ + D_ * dt_s);
  const double a2 = M_;
  const double v = (dt_s * (F_N - F1_N_) - a1 * v1_ - a2 * v2_) / a0;
  F1_N_ = F_N;
  v2_ = v1_;
  v1_ = v;
  x_m_ += dt_s * v;
  return v;
}

// ---------------------------------------------------------------- config

void AdmittanceConfig::ReadInner(JsonReader& r) {
  if (!r.Has("inner")) r.Fail("inner", "missing required field");
  spec_file = r.file();
  inner_path = r.PathOf("inner");
  if (inner.is_object() && inner.contains("period_s") &&
      !inner["period_s"].is_null()) {
    throw InputError(r.file(), JoinPath(inner_path, "period_s"),
                     "the inner tracker runs at the admittance's period");
  }
  inner_spec = ParseControllerSpec(inner, r.file(), inner_path);
  inner = inner_spec.ConfigJson();
  inner["type"] = inner_spec.type;
  // The IK works on the admitted axes and moves the inner tracker's joints
  // unless told otherwise.
  ik.axes = axes;
  if (inner.contains("joints") && inner["joints"].is_array())
    ik.joints = inner["joints"].get<std::vector<std::string>>();
}

// ------------------------------------------------------------ controller

std::string AdmittanceConfig::PeriodProblem(double period_s,
                                            double timestep_s) const {
  // The inner tracker runs at the admittance's period.
  if (!inner_spec.config) return "";
  return inner_spec.config->PeriodProblem(period_s, timestep_s);
}

AdmittanceController::AdmittanceController(const AdmittanceConfig& config,
                                           const ControllerContext& context)
    : ConfiguredController(config), ik_(config.ik) {
  const std::string& file = config.spec_file;
  // Paths relative to this controller's config (MakeController prefixes).
  const std::string inner_path = "inner";
  inner_ = MakeController(config.inner_spec, context, file, inner_path);
  const int m = static_cast<int>(config.ik.joints.size());
  const Json inner_config = config.inner_spec.ConfigJson();
  if (!inner_config.contains("joints") ||
      inner_config["joints"] != Json(config.ik.joints)) {
    throw InputError(
        file, JoinPath(inner_path, "joints"),
        "expected the IK's joints " + Json(config.ik.joints).dump() + ", got " +
            (inner_config.contains("joints") ? inner_config["joints"].dump()
                                             : std::string("none")));
  }
  if (inner_->reference_size() != 2 * m) {
    throw InputError(file, JoinPath(inner_path, "type"),
                     "expected a joint tracker with 2 x " + std::to_string(m) +
                         " reference channels, got " +
                         std::to_string(inner_->reference_size()));
  }
  for (int a = 0; a < 3; ++a) {
    filters_.emplace_back(config.M_d_kg, config.D_d_Nspm, config.K_d_Npm);
    admitted_.push_back(std::find(config.axes.begin(), config.axes.end(),
                                  kAxisNames[a]) != config.axes.end());
  }
  xi_d_.assign(2 * m, 0.0);
}

ControllerEntry AdmittanceController::Entry() {
  return MakeControllerEntry<AdmittanceController, AdmittanceConfig>(
      "admittance",
      "hand-force admittance (paper B eq. 9-11) with damped least squares IK "
      "over an inner joint tracker",
      kAdmittanceExampleMjcf,
      {{"type", "admittance"},
       {"axes", {"x", "y"}},
       {"site", "ee"},
       {"inner",
        {{"type", "pid3"},
         {"joints", {"j1", "j2", "j3"}},
         {"actuators", {"motor1", "motor2", "motor3"}},
         {"position_signals", {"q1", "q2", "q3"}},
         {"velocity_signals", {"qd1", "qd2", "qd3"}}}}});
}

void AdmittanceController::Reset(const PlantView& plant) {
  try {
    inner_->Reset(plant);
  } catch (const InputError& e) {
    // The inner's fields sit under inner; its "/..." paths (the run's
    // timestep and period) stay the run's.
    throw InputError(e.file(), NestErrorPath("inner", e.path()), e.message());
  }
  force_adr_.clear();
  for (size_t i = 0; i < 3; ++i) {
    force_adr_.push_back(BindChannel(plant, config_.force_signals[i],
                                     "force_signals." + std::to_string(i)));
  }
  force_site_ =
      mj_name2id(plant.model(), mjOBJ_SITE, config_.force_site.c_str());
  if (force_site_ < 0) {
    throw InputError("", "force_site",
                     "the model has no site '" + config_.force_site + "'");
  }
  model_ = LoadControllerModel(plant, config_.model_path, "model");
  ik_.Reset(model_.get(), "");
  ik_site_ = mj_name2id(plant.model(), mjOBJ_SITE, config_.ik.site.c_str());
  started_ = false;
  P_d_m_.setZero();
  Pd_d_mps_.setZero();
  F_world_N_.setZero();
  ik_error_m_ = 0.0;
  q_cmd_rad_ = Eigen::VectorXd::Zero(ik_.size());
  for (auto& f : filters_) f.Reset();
}

void AdmittanceController::Compute(const Observation& obs,
                                   const std::vector<double>& /*reference*/,
                                   double dt_s, double* ctrl) {
  const mjModel* m = obs.model();
  const mjModel* own = model_.get();
  const mjData* d = obs.GroundTruth();
  const int n = ik_.size();
  if (!started_) {
    // The admittance starts at rest where the arm is. Ground truth: the
    // IK's joints at their true positions.
    for (int i = 0; i < n; ++i)
      q_cmd_rad_(i) = d->qpos[m->jnt_qposadr[ik_.joint_ids()[i]]];
    P_d_m_ = ik_.SitePosition(d, q_cmd_rad_);
    for (int a = 0; a < 3; ++a) filters_[a].Reset(P_d_m_(a));
    started_ = true;
  }
  // The hand force in world axes: the reading rotated out of the sensor
  // site's frame (site_xmat is row-major: world = R local). Ground truth:
  // the sensor's true orientation, which a real controller gets from the
  // forward kinematics of its encoders.
  Eigen::Vector3d f_site(obs.channel(force_adr_[0]), obs.channel(force_adr_[1]),
                         obs.channel(force_adr_[2]));
  Eigen::Map<const Eigen::Matrix<mjtNum, 3, 3, Eigen::RowMajor>> R(
      d->site_xmat + 9 * force_site_);
  F_world_N_ = config_.force_sign * (R * f_site);
  if (config_.compensate_tool_gravity) {
    // The reading carries the weight of the sensor body's subtree, as the
    // controller's model has it.
    const int body = m->site_bodyid[force_site_];
    F_world_N_ -= own->body_subtreemass[body] *
                  Eigen::Map<const Eigen::Vector3d>(own->opt.gravity);
  }
  const double norm = F_world_N_.norm();
  if (config_.dead_band_N > 0) {
    F_world_N_ *=
        norm > config_.dead_band_N ? (norm - config_.dead_band_N) / norm : 0.0;
  }
  for (int a = 0; a < 3; ++a) {
    if (!admitted_[a]) continue;  // held at the start position
    Pd_d_mps_(a) = filters_[a].Step(F_world_N_(a), dt_s);
    P_d_m_(a) = filters_[a].position_m();
    if (config_.max_lead_m > 0) {
      // The measured end effector. Ground truth: the plant's site position
      // at the sample, the forward kinematics of exact joint readings.
      const double p_m = d->site_xpos[3 * ik_site_ + a];
      const double lead = P_d_m_(a) - p_m;
      if (std::fabs(lead) > config_.max_lead_m) {
        P_d_m_(a) = p_m + std::copysign(config_.max_lead_m, lead);
        filters_[a].Reset(P_d_m_(a));  // at rest at the limit
        Pd_d_mps_(a) = 0.0;
      }
    }
  }
  // Ground truth: joints outside the IK's subset sit at their true
  // positions in the IK's model.
  IkSolution s = ik_.Solve(d, q_cmd_rad_, P_d_m_, Pd_d_mps_, dt_s);
  q_cmd_rad_ = s.q_rad;
  ik_error_m_ = s.error_m;
  for (int i = 0; i < n; ++i) {
    xi_d_[i] = s.q_rad(i);
    xi_d_[n + i] = s.qd_radps(i);
  }
  inner_->Compute(obs, xi_d_, dt_s, ctrl);
}

std::vector<std::string> AdmittanceController::signal_names() const {
  std::vector<std::string> names;
  for (const char* a : kAxisNames) names.push_back(std::string("P_d_m_") + a);
  for (const char* a : kAxisNames)
    names.push_back(std::string("Pd_d_mps_") + a);
  for (const char* a : kAxisNames) names.push_back(std::string("F_N_") + a);
  names.push_back("ik_error_m");
  for (const auto& s : inner_->signal_names()) names.push_back("inner_" + s);
  return names;
}

void AdmittanceController::Signals(double* out) const {
  for (int a = 0; a < 3; ++a) *out++ = P_d_m_(a);
  for (int a = 0; a < 3; ++a) *out++ = Pd_d_mps_(a);
  for (int a = 0; a < 3; ++a) *out++ = F_world_N_(a);
  *out++ = ik_error_m_;
  inner_->Signals(out);
}

}  // namespace ortholab
