#include "controllers/joint_tracker.h"

#include <algorithm>
#include <limits>

#include "core/error.h"
#include "model/binding.h"

namespace ortholab {
namespace {

// N m of joint torque per unit of ctrl for a pure torque motor (fixed gain,
// no bias, no activation dynamics); 0 for anything else.
double TorquePerCtrl(const mjModel* m, int a) {
  if (m->actuator_dyntype[a] != mjDYN_NONE ||
      m->actuator_gaintype[a] != mjGAIN_FIXED ||
      m->actuator_biastype[a] != mjBIAS_NONE) {
    return 0.0;
  }
  return m->actuator_gear[6 * a] * m->actuator_gainprm[mjNGAIN * a];
}

// Writes tau into actuator a as ctrl, clamped to its ctrlrange.
void WriteTorque(const mjModel* m, int a, double tau_Nm, double* ctrl) {
  double u = tau_Nm / TorquePerCtrl(m, a);
  if (m->actuator_ctrllimited[a]) {
    u = std::clamp(u, m->actuator_ctrlrange[2 * a],
                   m->actuator_ctrlrange[2 * a + 1]);
  }
  ctrl[a] = u;
}

}  // namespace

FieldMeta ControllerModelMeta(const std::string& use) {
  FieldMeta meta;
  meta.doc = "MJCF file " + use +
             " (found like the spec's own model; it must describe the "
             "plant's joints, actuators and bodies in the same order); \"\" "
             "= a copy of the plant's model as the run starts";
  meta.file = true;
  return meta;
}

void ComputeBiasForce(const mjModel* m, mjData* d) {
  mj_kinematics(m, d);
  mj_comPos(m, d);
  mj_comVel(m, d);
  mj_rne(m, d, 0, d->qfrc_bias);
}

void CopyState(const mjModel* m, const mjData* from, mjData* to) {
  mju_copy(to->qpos, from->qpos, m->nq);
  mju_copy(to->qvel, from->qvel, m->nv);
  mju_copy(to->act, from->act, m->na);
  mju_copy(to->mocap_pos, from->mocap_pos, 3 * m->nmocap);
  mju_copy(to->mocap_quat, from->mocap_quat, 4 * m->nmocap);
  to->time = from->time;
}

JointTracker::JointTracker(const JointTrackerConfig& config) : config_(config) {
  const size_t m = config.joints.size();
  ORTHOLAB_CHECK(m >= 1, "a tracker needs at least one joint");
  ORTHOLAB_CHECK(config.actuators.size() == m &&
                     config.position_signals.size() == m &&
                     config.velocity_signals.size() == m,
                 "expected " + std::to_string(m) + " entries per list");
}

void JointTracker::Reset(const PlantView& plant) {
  const mjModel* m = plant.model();
  const int n = static_cast<int>(config_.joints.size());
  joint_ids_.clear();
  dof_ids_.clear();
  position_adr_.clear();
  velocity_adr_.clear();
  for (int i = 0; i < n; ++i) {
    const int j =
        BindScalarJoint(m, config_.joints[i], "joints." + std::to_string(i));
    joint_ids_.push_back(j);
    dof_ids_.push_back(m->jnt_dofadr[j]);
  }
  actuator_ids_ = BindActuators(plant, config_.actuators, "actuators");
  for (int i = 0; i < n; ++i) {
    const int a = actuator_ids_[i];
    const std::string field = "actuators." + std::to_string(i);
    if (m->actuator_trntype[a] != mjTRN_JOINT ||
        m->actuator_trnid[2 * a] != joint_ids_[i]) {
      throw InputError("", field,
                       "actuator '" + config_.actuators[i] +
                           "' does not drive joint '" + config_.joints[i] +
                           "'");
    }
    if (TorquePerCtrl(m, a) == 0.0) {
      throw InputError("", field,
                       "actuator '" + config_.actuators[i] +
                           "' is not a torque motor (expected fixed gain, no "
                           "bias, no dynamics, non-zero gear)");
    }
    position_adr_.push_back(
        BindChannel(plant, config_.position_signals[i],
                    "position_signals." + std::to_string(i)));
    velocity_adr_.push_back(
        BindChannel(plant, config_.velocity_signals[i],
                    "velocity_signals." + std::to_string(i)));
  }
  // Holds: the other torque motors on joints (position servos and the like
  // hold themselves; writing a torque into them would be wrong).
  hold_actuators_.clear();
  hold_qpos_adr_.clear();
  hold_dof_adr_.clear();
  for (int a = 0; a < m->nu; ++a) {
    if (std::find(actuator_ids_.begin(), actuator_ids_.end(), a) !=
        actuator_ids_.end()) {
      continue;
    }
    if (m->actuator_trntype[a] != mjTRN_JOINT || TorquePerCtrl(m, a) == 0.0)
      continue;
    const int j = m->actuator_trnid[2 * a];
    if (m->jnt_type[j] != mjJNT_HINGE && m->jnt_type[j] != mjJNT_SLIDE)
      continue;
    hold_actuators_.push_back(a);
    hold_qpos_adr_.push_back(m->jnt_qposadr[j]);
    hold_dof_adr_.push_back(m->jnt_dofadr[j]);
  }
  hold_q_rad_.assign(hold_actuators_.size(), 0.0);
  holds_latched_ = false;
}

void JointTracker::Measure(const Observation& obs, Eigen::VectorXd* q,
                           Eigen::VectorXd* qd) const {
  const int n = size();
  q->resize(n);
  qd->resize(n);
  for (int i = 0; i < n; ++i) {
    (*q)(i) = obs.channel(position_adr_[i]);
    (*qd)(i) = obs.channel(velocity_adr_[i]);
  }
}

void JointTracker::WriteHolds(const Observation& obs, double* ctrl) {
  // Ground truth: held joints have no sensors; an ideal drive holds each.
  const mjData* d = obs.GroundTruth();
  if (!holds_latched_) {
    for (size_t h = 0; h < hold_actuators_.size(); ++h)
      hold_q_rad_[h] = d->qpos[hold_qpos_adr_[h]];
    holds_latched_ = true;
  }
  // Held joints have no sensors in the tracker's config: they read the
  // state, as a drive's own encoder loop would.
  for (size_t h = 0; h < hold_actuators_.size(); ++h) {
    const int dof = hold_dof_adr_[h];
    const double tau_Nm =
        config_.hold_kp_Nmprad * (hold_q_rad_[h] - d->qpos[hold_qpos_adr_[h]]) -
        config_.hold_kd_Nmsprad * d->qvel[dof] + d->qfrc_bias[dof];
    WriteTorque(obs.model(), hold_actuators_[h], tau_Nm, ctrl);
  }
}

void JointTracker::WriteTorques(const Eigen::VectorXd& tau, const mjModel* m,
                                double* ctrl) const {
  ORTHOLAB_CHECK(tau.size() == size(), "expected " + std::to_string(size()) +
                                           " torques, got " +
                                           std::to_string(tau.size()));
  for (int i = 0; i < size(); ++i)
    WriteTorque(m, actuator_ids_[i], tau(i), ctrl);
}

void JointTracker::TorqueRange(int i, const mjModel* m, double* lo_Nm,
                               double* hi_Nm) const {
  const int a = actuator_ids_[i];
  if (!m->actuator_ctrllimited[a]) {
    *lo_Nm = -std::numeric_limits<double>::infinity();
    *hi_Nm = std::numeric_limits<double>::infinity();
    return;
  }
  const double k = TorquePerCtrl(m, a);
  const double t0 = k * m->actuator_ctrlrange[2 * a];
  const double t1 = k * m->actuator_ctrlrange[2 * a + 1];
  *lo_Nm = std::min(t0, t1);
  *hi_Nm = std::max(t0, t1);
}

std::vector<std::string> JointTracker::ReferenceNames() const {
  std::vector<std::string> names;
  for (const char* kind : {"q.", "qd."}) {
    for (const std::string& j : config_.joints) names.push_back(kind + j);
  }
  return names;
}

}  // namespace ortholab
