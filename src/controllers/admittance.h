// Paper B's upper loop (section 2.2): the hand force measured at the wrist
// drives an admittance (eq. 9-11) whose output P_d goes through inverse
// kinematics to a joint-space reference xi_d = [q_d; qd_d] for an inner
// tracker (pid3 or mpc). Derivations: docs/paper_b_controllers.md.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "controllers/joint_tracker.h"
#include "controllers/registry.h"
#include "model/binding.h"
#include "model/ik.h"

namespace ortholab {

// One axis of M xdd + D xd + K x = F, as paper eq. 11 (sign of the z^-1
// term corrected, see the doc):
//   a0 v(k) = dT (F(k) - F(k-1)) - a1 v(k-1) - a2 v(k-2),
//   a0 = M + D dT + K dT^2, a1 = -(2 M + D dT), a2 = M,
// which is backward Euler of the model; x integrates v the same way,
// x(k) = x(k-1) + dT v(k), so the K term acts on this x.
class AdmittanceFilter {
 public:
  AdmittanceFilter(double M_kg, double D_Nspm, double K_Npm);
  // At rest at x0 with no force seen yet.
  void Reset(double x0_m = 0.0);
  // Advances one period with F(k); returns v(k). dt_s <= 0 changes nothing.
  double Step(double F_N, double dt_s);
  double position_m() const { return x0_m_ + x_m_; }
  double velocity_mps() const { return v1_; }

 private:
  double M_, D_, K_;
  double x0_m_ = 0.0, x_m_ = 0.0;
  double F1_N_ = 0.0;           // F(k-1)
  double v1_ = 0.0, v2_ = 0.0;  // v(k-1), v(k-2)
};

struct AdmittanceConfig {
  // Wrist force channels (x, y, z in the frame of force_site).
  std::vector<std::string> force_signals = {"wrist_force_x", "wrist_force_y",
                                            "wrist_force_z"};
  std::string force_site = "wrist";
  // +1: the hand force is the reading; -1: its negative (MuJoCo's force
  // sensor reports the force on the sensor's body from its child side, see
  // the doc and the test that pins it).
  double force_sign = -1.0;
  // Subtract the static weight of the sensor body's subtree (the tool) from
  // the world force, as a real wrist sensor is gravity-compensated.
  bool compensate_tool_gravity = true;
  double dead_band_N = 0.0;  // on |F|, subtracted (continuous at the edge)
  // Anti-windup: the desired position may lead the measured end effector by
  // at most this much per axis (0 = no limit). Against a constraint the
  // hand keeps pushing; without it P_d integrates away and the arm jumps
  // when the constraint releases it.
  double max_lead_m = 0.02;
  std::vector<std::string> axes = {"x", "y", "z"};  // admitted world axes
  double M_d_kg = 3.0;
  double D_d_Nspm = 40.0;
  double K_d_Npm = 0.0;
  // The inner tracker's spec as the resolved spec holds it: its resolved
  // config plus "type" (no period_s: it runs at the admittance's period).
  Json inner;
  // The IK's keys sit at this level (site, joints, ik_axes, damping_m, ...);
  // ik_axes defaults to `axes`, joints to the inner tracker's.
  IkConfig ik;
  // The model of the IK's kinematics and of the tool's weight as written
  // ("" = a copy of the plant's); the inner tracker has its own
  // inner.model.
  std::string model;
  // Not fields: filled while reading.
  std::string model_path;     // `model` resolved against the spec file
  ControllerSpec inner_spec;  // `inner` parsed
  std::string spec_file;      // the spec `inner` was read from
  std::string inner_path;     // its JSON path (controller.inner)

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(force_signals),
             {"",
              "wrist force channels x, y, z (N) in the frame of "
              "force_site"});
    a->OnRead([this](JsonReader& r) {
      if (force_signals.size() != 3) {
        r.Fail("force_signals", "expected 3 channels (x, y, z), got " +
                                    std::to_string(force_signals.size()));
      }
    });
    a->Visit(ORTHOLAB_NVP(force_site),
             {"", "site of the force sensor (its frame is the reading's)"});
    a->Visit(ORTHOLAB_NVP(force_sign),
             {"", "1 or -1: the hand force is force_sign x the reading",
              Range::Closed(-1, 1)});
    a->OnRead([this](JsonReader& r) {
      if (force_sign != 1.0 && force_sign != -1.0)
        r.Fail("force_sign", "expected 1 or -1");
    });
    a->Visit(ORTHOLAB_NVP(compensate_tool_gravity),
             {"",
              "subtract the weight of the sensor body's subtree (in "
              "`model`) from the force"});
    a->Visit(ORTHOLAB_NVP(dead_band_N),
             {"N", "dead band subtracted from |F|", Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(max_lead_m),
             {"m",
              "how far P_d may lead the end effector per axis (0 = no "
              "limit)",
              Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(axes),
             {"", "admitted world axes: distinct among x, y, z"});
    a->OnRead([this](JsonReader& r) { CheckAxes(r, "axes", axes); });
    a->Visit(ORTHOLAB_NVP(M_d_kg),
             {"kg", "admittance inertia M_d", Range::Positive()});
    a->Visit(ORTHOLAB_NVP(D_d_Nspm),
             {"N s/m", "admittance damping D_d", Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(K_d_Npm),
             {"N/m", "admittance stiffness K_d", Range::NonNegative()});
    a->Visit(ORTHOLAB_NVP(inner),
             {"",
              "the inner joint tracker's spec, {\"type\": \"pid3\" or "
              "\"mpc\", ...} (required; no period_s of its own)"});
    a->OnRead([this](JsonReader& r) { ReadInner(r); });
    a->Inline(&ik);
    a->Visit(ORTHOLAB_NVP(model),
             ControllerModelMeta(
                 "the IK's kinematics and the tool's weight are computed "
                 "on"));
  }
  // The resolve step: `model` found like the spec's own model.
  void Resolve(const std::string& file, const std::string& path) {
    model_path =
        ResolveControllerModelPath(model, file, JoinPath(path, "model"));
    // The inner tracker's own files (its `model`), under <path>.inner.
    ResolveControllerSpec(inner_spec, file, JoinPath(path, "inner"), nullptr);
  }

  // The inner tracker's PeriodProblem (it runs at this period).
  std::string PeriodProblem(double period_s, double timestep_s) const;

  // Parses `inner` (InputError under <r>.inner), writes it back resolved
  // and makes its joints and the admitted axes the IK's defaults.
  void ReadInner(JsonReader& r);
};

class AdmittanceController : public ConfiguredController<AdmittanceConfig> {
 public:
  // Throws InputError at <path>.inner.joints when the inner tracker's joints
  // are not the IK's.
  // context.period_s 0: every timestep.
  explicit AdmittanceController(const AdmittanceConfig& config,
                                const ControllerContext& context = {});
  static ControllerEntry Entry();

  void Reset(const PlantView& plant) override;
  void Compute(const Observation& obs, const std::vector<double>& reference,
               double dt_s, double* ctrl) override;
  int reference_size() const override { return 0; }
  std::vector<std::string> signal_names() const override;
  void Signals(double* out) const override;

 private:
  std::unique_ptr<Controller> inner_;
  // The IK's and the tool weight's own model (controller.model).
  ModelPtr model_;
  DampedLeastSquaresIk ik_;
  std::vector<AdmittanceFilter> filters_;  // per world axis x, y, z
  std::vector<bool> admitted_;             // per world axis
  std::vector<int> force_adr_;
  int force_site_ = -1;
  int ik_site_ = -1;
  bool started_ = false;
  Eigen::Vector3d P_d_m_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d Pd_d_mps_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d F_world_N_ = Eigen::Vector3d::Zero();
  Eigen::VectorXd q_cmd_rad_;
  std::vector<double> xi_d_;
  double ik_error_m_ = 0.0;
};

}  // namespace ortholab
