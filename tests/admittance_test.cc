// The admittance upper loop: the discrete filter against the continuous
// model, MuJoCo's force sensor sign, and the closed loop on a 3-link arm
// dragged by a 'hand' force.
#include "controllers/admittance.h"

#include <gtest/gtest.h>

#include <cmath>

#include "controllers/impedance.h"
#include "controllers/registry.h"
#include "core/error.h"
#include "plant/plant.h"
#include "test_util.h"

namespace ortholab {
namespace {

// Max |x| and |v| error of the filter against the exact solution of
// M xdd + D xd + K x = F for a step F from rest, over [0, T].
std::pair<double, double> StepError(double M, double D, double K, double dT,
                                    double T = 2.0) {
  AdmittanceFilter f(M, D, K);
  f.Reset(0.0);
  SecondOrderFilter exact(M, D, K);  // exact for an input held (ZOH)
  exact.Reset();
  const double F = 10.0;
  double ex = 0.0, ev = 0.0;
  for (int k = 1; k * dT <= T + 1e-12; ++k) {
    const double v = f.Step(F, dT);
    exact.Step(F, dT);
    ex = std::max(ex, std::abs(f.position_m() - exact.y()));
    ev = std::max(ev, std::abs(v - exact.ydot()));
  }
  return {ex, ev};
}

TEST(AdmittanceFilterTest, StepConvergesToTheContinuousModelAtFirstOrder) {
  for (double K : {0.0, 400.0}) {
    auto [x1, v1] = StepError(3.0, 40.0, K, 1e-3);
    auto [x2, v2] = StepError(3.0, 40.0, K, 5e-4);
    // Backward Euler: global error O(dT), so halving dT halves it.
    EXPECT_NEAR(v1 / v2, 2.0, 0.1) << "K " << K;
    EXPECT_NEAR(x1 / x2, 2.0, 0.1) << "K " << K;
    // And it is small: F/D = 0.25 m/s, tau = M/D = 75 ms; the first-order
    // error is ~ (dT / 2 tau) (F/D) / e ~ 6e-4 m/s at 1 ms.
    EXPECT_LT(v1, 2e-3) << "K " << K;
  }
}

TEST(AdmittanceFilterTest, SteadyStatesAreExact) {
  // K = 0: the velocity goes to F/D (eq. 11's zero at z = 1 cancels).
  AdmittanceFilter drag(3.0, 40.0, 0.0);
  drag.Reset(0.2);
  for (int k = 0; k < 5000; ++k) drag.Step(10.0, 1e-3);
  EXPECT_NEAR(drag.velocity_mps(), 10.0 / 40.0, 1e-12);
  // K > 0: the position settles at x0 + F/K.
  AdmittanceFilter spring(3.0, 40.0, 400.0);
  spring.Reset(0.2);
  for (int k = 0; k < 5000; ++k) spring.Step(10.0, 1e-3);
  EXPECT_NEAR(spring.position_m(), 0.2 + 10.0 / 400.0, 1e-12);
  EXPECT_NEAR(spring.velocity_mps(), 0.0, 1e-12);
  // No time, no change.
  EXPECT_EQ(spring.Step(1e3, 0.0), spring.velocity_mps());
}

TEST(AdmittanceFilterTest, IsTheDifferenceEquationOfEq11) {
  // a0 v(k) + a1 v(k-1) + a2 v(k-2) = dT (F(k) - F(k-1)), with
  // a1 = -(2M + D dT) (the paper prints +D dT: with it eq. 11 has no pole
  // at z = 1 to cancel its zero, and the K = 0 drag would have DC gain 0).
  const double M = 2.0, D = 30.0, K = 50.0, dT = 1e-3;
  AdmittanceFilter f(M, D, K);
  f.Reset();
  const double a0 = M + D * dT + K * dT * dT, a1 = -(2 * M + D * dT), a2 = M;
  double v1 = 0, v2 = 0, F1 = 0;
  for (int k = 0; k < 50; ++k) {
    const double F = std::sin(0.3 * k) * 7.0;
    const double v = f.Step(F, dT);
    EXPECT_NEAR(a0 * v + a1 * v1 + a2 * v2, dT * (F - F1), 1e-14);
    v2 = v1;
    v1 = v;
    F1 = F;
  }
}

// A tool welded to a fixed base, its wrist site rotated 90 deg about z.
const char kFixedTool[] = R"(
<mujoco>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="base">
      <geom type="box" size=".05 .05 .05" mass="1"/>
      <body name="tool" pos="0 0 -0.1">
        <site name="wrist" quat="0.7071068 0 0 0.7071068"/>
        <geom type="sphere" size=".02" mass="0.5"/>
      </body>
    </body>
  </worldbody>
  <sensor><force name="f" site="wrist"/></sensor>
</mujoco>)";

TEST(AdmittanceTest, MujocoForceSensorReadsMinusTheLoadOnTheChild) {
  // The convention AdmittanceConfig's defaults (force_sign -1,
  // compensate_tool_gravity) rely on: in world axes the reading is the
  // force the parent exerts on the sensor body's subtree, so the hand force
  // is -R f - m_subtree g.
  ModelPtr model = LoadModelFromString(kFixedTool);
  Plant plant(model.get());
  mjData* d = plant.data();
  const int tool = mj_name2id(model.get(), mjOBJ_BODY, "tool");
  const Eigen::Vector3d hand(3.0, -2.0, 1.5);
  for (int i = 0; i < 3; ++i) d->xfrc_applied[6 * tool + i] = hand(i);
  mj_forward(model.get(), d);
  Eigen::Map<const Eigen::Matrix<mjtNum, 3, 3, Eigen::RowMajor>> R(
      d->site_xmat);
  const Eigen::Vector3d reading(d->sensordata[0], d->sensordata[1],
                                d->sensordata[2]);
  const Eigen::Vector3d g(0, 0, -9.81);
  EXPECT_LT((-(R * reading) - 0.5 * g - hand).norm(), 1e-9)
      << "reading " << reading.transpose();
  // The rotation matters: the raw reading is not in world axes.
  EXPECT_GT((-reading - 0.5 * g - hand).norm(), 1.0);
}

// The registry's example arm: 3 links in the horizontal plane (gravity along
// the joint axes), wrist force sensor on body `tool`, site `ee`.
const ControllerEntry& Example() {
  static const ControllerEntry e = AdmittanceController::Entry();
  return e;
}

std::unique_ptr<Controller> Make(const Json& config,
                                 const std::string& file = "t.json") {
  ControllerSpec spec = ParseControllerSpec(config, file, "controller");
  ResolveControllerSpec(spec, file, "controller", nullptr);  // its files
  return MakeController(spec, ControllerContext{}, file, "controller");
}

struct DragResult {
  Eigen::Vector3d ee_start, ee_end, ee_velocity;
  Json last_signals;
};

// Starts the arm bent (q = 0.3, 0.8, 0.6), pushes the tool with `hand` (N,
// world) from t = 0 and runs for T seconds.
DragResult Drag(Controller& c, const Eigen::Vector3d& hand, double T) {
  ModelPtr model = LoadModelFromString(Example().example_mjcf);
  Plant plant(model.get());
  mjData* d = plant.data();
  d->qpos[0] = 0.3;
  d->qpos[1] = 0.8;
  d->qpos[2] = 0.6;
  mj_forward(model.get(), d);
  c.Reset(plant);
  const int tool = mj_name2id(model.get(), mjOBJ_BODY, "tool");
  const int ee = mj_name2id(model.get(), mjOBJ_SITE, "ee");
  DragResult r;
  r.ee_start = Eigen::Map<Eigen::Vector3d>(d->site_xpos + 3 * ee);
  std::vector<double> ctrl(model->nu, 0.0);
  std::vector<double> signals(c.signal_names().size());
  const int steps = static_cast<int>(std::lround(T / model->opt.timestep));
  Eigen::Vector3d before = r.ee_start;
  for (int k = 0; k < steps; ++k) {
    for (int i = 0; i < 3; ++i) d->xfrc_applied[6 * tool + i] = hand(i);
    mj_step1(model.get(), d);
    Observation obs{d->time, d->sensordata, model->nsensordata, model.get(), d};
    c.Compute(obs, {}, k == 0 ? 0.0 : model->opt.timestep, ctrl.data());
    for (int i = 0; i < model->nu; ++i) d->ctrl[i] = ctrl[i];
    mj_step2(model.get(), d);
    if (k == steps - 101)
      before = Eigen::Map<Eigen::Vector3d>(d->site_xpos + 3 * ee);
  }
  r.ee_end = Eigen::Map<Eigen::Vector3d>(d->site_xpos + 3 * ee);
  r.ee_velocity = (r.ee_end - before) / (100 * model->opt.timestep);
  c.Signals(signals.data());
  for (size_t i = 0; i < signals.size(); ++i)
    r.last_signals[c.signal_names()[i]] = signals[i];
  return r;
}

Json Config(double K) {
  Json j = Example().example_config;
  j["M_d_kg"] = 3.0;
  j["D_d_Nspm"] = 40.0;
  j["K_d_Npm"] = K;
  return j;
}

TEST(AdmittanceTest, DragMovesAlongTheForceAtFOverD) {
  auto c = Make(Config(0.0));
  EXPECT_EQ(c->reference_size(), 0);
  const Eigen::Vector3d hand(0.0, 5.0, 0.0);
  DragResult r = Drag(*c, hand, 1.0);
  // The filter's velocity is F/D once tau = M/D = 75 ms has passed 13
  // times (e^-13 ~ 2e-6 of it left); F is what the sensor measures.
  EXPECT_NEAR(r.last_signals["F_N_y"].get<double>(), 5.0, 0.05);
  EXPECT_NEAR(r.last_signals["Pd_d_mps_y"].get<double>(),
              r.last_signals["F_N_y"].get<double>() / 40.0, 1e-4);
  // The arm follows at that speed; what remains is the inner PID's tracking
  // of a reference whose joint velocities change as the arm turns.
  EXPECT_NEAR(r.ee_velocity.y(), 5.0 / 40.0, 0.1 * 5.0 / 40.0);
  EXPECT_NEAR(r.ee_velocity.x(), 0.0, 0.1 * 5.0 / 40.0);
  EXPECT_GT(r.ee_end.y() - r.ee_start.y(), 0.05);
  EXPECT_LT(r.last_signals["ik_error_m"].get<double>(), 1e-6);
}

TEST(AdmittanceTest, WithStiffnessTheDisplacementSettlesAtFOverK) {
  const double K = 200.0;
  auto c = Make(Config(K));
  const Eigen::Vector3d hand(-4.0, 3.0, 0.0);
  DragResult r = Drag(*c, hand, 3.0);
  // At rest the sensor reads the hand force exactly, P_d = P0 + F/K, and
  // the PID's integrators leave no tracking error.
  const Eigen::Vector3d moved = r.ee_end - r.ee_start;
  EXPECT_NEAR(moved.x(), -4.0 / K, 1e-4);
  EXPECT_NEAR(moved.y(), 3.0 / K, 1e-4);
  EXPECT_NEAR(r.last_signals["P_d_m_x"].get<double>() - r.ee_start.x(),
              r.last_signals["F_N_x"].get<double>() / K, 1e-9);
}

TEST(AdmittanceTest, NoForceNoMotion) {
  auto c = Make(Config(0.0));
  DragResult r = Drag(*c, Eigen::Vector3d::Zero(), 0.5);
  EXPECT_LT((r.ee_end - r.ee_start).norm(), 1e-6);
}

std::string PathOfError(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.path();
  }
  return "no error";
}

TEST(AdmittanceTest, ErrorsNameTheField) {
  Json bad = Config(0.0);
  bad["joints"] = {"j1", "j2"};
  EXPECT_EQ(PathOfError([&] { Make(bad); }), "controller.inner.joints");
  bad = Config(0.0);
  bad["inner"]["kp_vel_Nmsprad"] = {1.0};
  EXPECT_EQ(PathOfError([&] { Make(bad); }), "controller.inner.kp_vel_Nmsprad");
  bad = Config(0.0);
  bad["inner"]["period_s"] = 0.01;
  EXPECT_EQ(PathOfError([&] { Make(bad); }), "controller.inner.period_s");
  bad = Config(0.0);
  bad["force_signals"] = {"a", "b"};
  EXPECT_EQ(PathOfError([&] { Make(bad); }), "controller.force_signals");
  // Names the inner cannot bind are reported under inner.
  bad = Config(0.0);
  bad["inner"]["actuators"] = {"motor1", "motor2", "nope"};
  auto c = Make(bad);
  ModelPtr model = LoadModelFromString(Example().example_mjcf);
  Plant plant(model.get());
  EXPECT_EQ(PathOfError([&] { ResetController(*c, plant, ""); }),
            "controller.inner.actuators.2");
}

TEST(AdmittanceTest, ItsModelWeighsTheTool) {
  // The plant's tool weighs 0.2 kg; a model that says 0.5 kg subtracts too
  // much weight from the reading: F = (m_plant - m_model) g at rest.
  testing::TempDir dir;
  std::string heavy_tool = Example().example_mjcf;
  const std::string from = "size=\"0.02\" mass=\"0.2\"";
  heavy_tool.replace(heavy_tool.find(from), from.size(),
                     "size=\"0.02\" mass=\"0.5\"");
  dir.Write("heavy_tool.xml", heavy_tool);
  Json j = Config(0.0);
  EXPECT_EQ(
      ParseControllerSpec(j, "t.json", "controller").ConfigJson()["model"], "");
  DragResult right = Drag(*Make(j), Eigen::Vector3d::Zero(), 0.2);
  EXPECT_NEAR(right.last_signals["F_N_z"].get<double>(), 0.0, 1e-6);
  j["model"] = "heavy_tool.xml";
  auto c = Make(j, dir.File("spec.json"));
  EXPECT_EQ(ParseControllerSpec(j, dir.File("spec.json"), "controller")
                .ConfigJson()["model"],
            "heavy_tool.xml");
  DragResult wrong = Drag(*c, Eigen::Vector3d::Zero(), 0.2);
  EXPECT_NEAR(wrong.last_signals["F_N_z"].get<double>(), 0.3 * 9.81, 1e-3);
  // Gravity is along z, which this example does not admit: no motion.
  EXPECT_LT((wrong.ee_end - wrong.ee_start).norm(), 1e-6);
}

TEST(AdmittanceTest, ModelErrorsNameTheirOwnField) {
  Json bad = Config(0.0);
  bad["model"] = "nope.xml";
  EXPECT_EQ(PathOfError([&] { Make(bad); }), "controller.model");
  bad = Config(0.0);
  bad["inner"]["model"] = "nope.xml";
  EXPECT_EQ(PathOfError([&] { Make(bad); }), "controller.inner.model");
  // At Reset the inner's period problem is under the inner (the spec's
  // load-time check names timestep).
  ModelPtr model = LoadModelFromString(Example().example_mjcf);
  model->opt.timestep = 0.002;  // the inner pid3's current loop rings
  Plant plant(model.get());
  auto c = Make(Config(0.0));
  EXPECT_EQ(PathOfError([&] { ResetController(*c, plant, ""); }),
            "controller.inner.period_s");
}

TEST(AdmittanceTest, SignalsIncludeTheInnersPrefixed) {
  auto c = Make(Config(0.0));
  std::vector<std::string> names = c->signal_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "inner_j2.error_rad"),
            names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "P_d_m_x"), names.end());
}

}  // namespace
}  // namespace ortholab
