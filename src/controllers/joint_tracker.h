// What the joint-space trackers of paper B (pid3, mpc) share: which joints
// they move, which motors and sensors those are, and the stiff PD that holds
// every other joint where it started. The reference of a tracker is
// xi_d = [q_d(joints); qd_d(joints)], 2 m channels for m moved joints.
#pragma once

#include <ortholab/config.h>

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "controllers/controller.h"
#include "core/json_reader.h"
#include "plant/plant.h"

namespace ortholab {

struct JointTrackerConfig {
  // Moved joints, their torque actuators and their measured position and
  // velocity channels, all the same length m >= 1.
  std::vector<std::string> joints;
  std::vector<std::string> actuators;
  std::vector<std::string> position_signals;
  std::vector<std::string> velocity_signals;
  // Every other actuator whose transmission is a joint is a hold: a PD to
  // the joint's position at the first Compute plus the model's bias force
  // (gravity, Coriolis) at the current state.
  double hold_kp_Nmprad = 2000.0;
  double hold_kd_Nmsprad = 50.0;

  // Shared by pid3 and mpc: their configs Inline it, so these keys sit at
  // the top level of the controller's JSON.
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(joints),
             {"", "moved joints (hinge or slide), m >= 1"});
    a->OnRead([this](JsonReader& r) {
      if (joints.empty()) r.Fail("joints", "expected at least one joint");
    });
    // A list of names, one per moved joint.
    const auto per_joint = [this](const std::string& what) {
      return FieldMeta{
          "", what + ", one per joint", {}, ListShape::Exactly(joints.size())};
    };
    a->Visit(ORTHOLAB_NVP(actuators),
             per_joint("torque motors of the moved joints"));
    a->Visit(ORTHOLAB_NVP(position_signals),
             per_joint("measured joint position channels (rad)"));
    a->Visit(ORTHOLAB_NVP(velocity_signals),
             per_joint("measured joint velocity channels (rad/s)"));
    a->Visit(ORTHOLAB_NVP(hold_kp_Nmprad),
             {"N m/rad",
              "stiffness of the PD that holds every other torque-driven "
              "joint at its start position",
              Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(hold_kd_Nmsprad),
             {"N m s/rad", "damping of the hold PD", Range::NonNegative()});
  }
};

// The meta of a model-based controller's `model` field: an MJCF file, ""
// for a copy of the plant's model; left out of the resolved spec while "".
// `use` says what the controller predicts with it.
FieldMeta ControllerModelMeta(const std::string& use);

// The model's bias force qfrc_bias (gravity, Coriolis, centrifugal) at d's
// qpos and qvel: the stages of mj_forward it depends on (kinematics, com
// positions and velocities, then RNE without acceleration), nothing else.
void ComputeBiasForce(const mjModel* m, mjData* d);

// Copies the state a step or a bias force starts from (qpos, qvel, act,
// mocap poses) between two mjData of models with the same layout.
void CopyState(const mjModel* m, const mjData* from, mjData* to);

// Resolved ids plus the hold PD; one per controller instance.
class JointTracker {
 public:
  explicit JointTracker(const JointTrackerConfig& config);

  // Binds names (InputError at controller.<field>.<i>); clears the holds.
  void Reset(const PlantView& plant);
  int size() const { return static_cast<int>(joint_ids_.size()); }

  // Measured q and qd of the moved joints from the observation channels.
  void Measure(const Observation& obs, Eigen::VectorXd* q,
               Eigen::VectorXd* qd) const;
  // Writes the hold torques into ctrl for every held actuator (latches the
  // hold positions on the first call after Reset). Ground truth: reads the
  // held joints' true state and the plant's own bias force through
  // obs.GroundTruth(), as an ideal drive on each held joint would (held
  // joints have no sensors in the config, and they are not what a
  // comparison of trackers or models measures).
  void WriteHolds(const Observation& obs, double* ctrl);
  // Writes tau (m) into the moved actuators, clamped to their ctrlrange when
  // the actuator is ctrllimited.
  void WriteTorques(const Eigen::VectorXd& tau, const mjModel* m,
                    double* ctrl) const;
  // The torque bounds of moved joint i in N m (its ctrlrange times the gear
  // and gain; infinite when the actuator is not ctrllimited).
  void TorqueRange(int i, const mjModel* m, double* lo_Nm, double* hi_Nm) const;

  const std::vector<int>& joint_ids() const { return joint_ids_; }
  const std::vector<int>& dof_ids() const { return dof_ids_; }
  const std::vector<int>& actuator_ids() const { return actuator_ids_; }
  const JointTrackerConfig& config() const { return config_; }
  // The reference entries by name: q.<joint> for each moved joint, then
  // qd.<joint> (Controller::reference_names).
  std::vector<std::string> ReferenceNames() const;

 private:
  JointTrackerConfig config_;
  std::vector<int> joint_ids_, dof_ids_, actuator_ids_;
  std::vector<int> position_adr_, velocity_adr_;
  // Held actuators, their joint's qpos/dof address and latched position.
  std::vector<int> hold_actuators_, hold_qpos_adr_, hold_dof_adr_;
  std::vector<double> hold_q_rad_;
  bool holds_latched_ = false;
};

}  // namespace ortholab
