// The three-loop PID on small inline models: integral action, the current
// loop's closed form, anti-windup, holds, config errors.
#include "controllers/pid3.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "controllers/registry.h"
#include "core/error.h"
#include "experiment/runner.h"
#include "experiment/spec.h"
#include "plant/plant.h"
#include "test_models.h"
#include "test_util.h"

namespace ortholab {
namespace {

// A pendulum (point-ish mass 1 kg at 0.5 m, armature 1 kg m^2): J ~ 1.25
// kg m^2, gravity torque up to 4.9 N m. At q = 0 the link is horizontal.
const char kPendulum[] = R"(
<mujoco>
  <option timestep="0.001"/>
  <worldbody>
    <body name="link">
      <joint name="j" type="hinge" axis="0 1 0" armature="1"/>
      <geom type="sphere" pos="0.5 0 0" size="0.02" mass="1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="m" joint="j" ctrllimited="true" ctrlrange="-%LIMIT% %LIMIT%"/>
  </actuator>
  <sensor>
    <jointpos name="q" joint="j"/>
    <jointvel name="qd" joint="j"/>
  </sensor>
</mujoco>)";

std::string Pendulum(double limit_Nm, bool gravity = true) {
  std::string s = kPendulum;
  const std::string l = std::to_string(limit_Nm);
  for (size_t p; (p = s.find("%LIMIT%")) != std::string::npos;)
    s.replace(p, 7, l);
  if (!gravity) {
    s.replace(s.find("<option "), 8, "<option gravity=\"0 0 0\" ");
  }
  return s;
}

// Two links in a vertical plane: j1 moves, j2 is held.
std::string TwoLink() {
  using testing::JointElements;
  const std::string limit = R"(ctrllimited="true" ctrlrange="-200 200")";
  return testing::ArmMjcf(
      R"(<option timestep="0.001"/>
         <default><joint type="hinge" axis="0 1 0" armature="0.5"/></default>)",
      {{R"(name="j1")", 0.4, 3}, {R"(name="j2")", 0.4, 2}},
      testing::Section(
          "actuator",
          JointElements("motor", {{"m1", "j1", limit}, {"m2", "j2", limit}})) +
          testing::Section(
              "sensor",
              JointElements("jointpos", {{"q1", "j1"}, {"q2", "j2"}}) +
                  JointElements("jointvel", {{"qd1", "j1"}, {"qd2", "j2"}})));
}

// The pendulum with twice the link mass: a model mismatch of one field.
std::string HeavyPendulum(double limit_Nm) {
  std::string s = Pendulum(limit_Nm);
  s.replace(s.find("mass=\"1\""), 8, "mass=\"2\"");
  return s;
}

Json OneJoint(Json extra = Json::object()) {
  Json j = {{"joints", {"j"}},
            {"actuators", {"m"}},
            {"position_signals", {"q"}},
            {"velocity_signals", {"qd"}}};
  for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = *it;
  return j;
}

std::unique_ptr<Pid3Controller> Make(const Json& config,
                                     const std::string& file = "test.json") {
  JsonReader r(config, file, "controller");
  Pid3Config c = ReadConfig<Pid3Config>(r);
  r.Finish();
  c.Resolve(file, "controller");  // the resolve step: its `model`
  return std::make_unique<Pid3Controller>(c);
}

// Runs `steps` control periods (= timesteps); reference(t) gives xi_d and
// `each` sees the state after every step.
void RunLoop(Controller& c, Plant& plant, int steps,
             const std::function<std::vector<double>(double)>& reference,
             const std::function<void(const mjData*)>& each = nullptr) {
  const mjModel* m = plant.model();
  mjData* d = plant.data();
  std::vector<double> ctrl(m->nu, 0.0);
  for (int k = 0; k < steps; ++k) {
    mj_step1(m, d);
    const double t = d->time;
    Observation obs{t, d->sensordata, m->nsensordata, m, d};
    c.Compute(obs, reference(t), k == 0 ? 0.0 : m->opt.timestep, ctrl.data());
    for (int i = 0; i < m->nu; ++i) d->ctrl[i] = ctrl[i];
    mj_step2(m, d);
    if (each) each(d);
  }
}

TEST(Pid3Test, StepSettlesWithZeroSteadyErrorByIntegralAction) {
  ModelPtr model = LoadModelFromString(Pendulum(50));
  Plant plant(model.get());
  // No gravity feed-forward: the velocity loop's integrator must carry the
  // 4.9 N m load.
  auto c = Make(OneJoint({{"gravity_compensation", false}}));
  c->Reset(plant);
  RunLoop(*c, plant, 3000, [](double) {
    return std::vector<double>{0.5, 0.0};
  });
  // The only equilibrium of the cascade with an integrator has e = 0; the
  // slowest closed-loop mode is near the velocity PI's zero ki/kp = 20 1/s,
  // so after 3 s the transient is e^-60 of the step: below 1e-9 rad.
  EXPECT_NEAR(plant.data()->qpos[0], 0.5, 1e-9);
  EXPECT_NEAR(plant.data()->qvel[0], 0.0, 1e-9);
}

TEST(Pid3Test, RampLagsByTheUnfedVelocityOverThePositionGain) {
  // On a ramp q_d = v t the velocity PI drives qd to the velocity command
  // ff v + kp_pos e, so in steady state e = (1 - ff) v / kp_pos: the classic
  // cascade (ff = 0) lags by v / kp_pos, full feed-forward removes the lag.
  for (const double ff : {0.0, 0.5, 1.0}) {
    ModelPtr model = LoadModelFromString(Pendulum(50, /*gravity=*/false));
    Plant plant(model.get());
    auto c =
        Make(OneJoint({{"velocity_feedforward", ff}, {"kp_pos_1ps", 20.0}}));
    c->Reset(plant);
    const double v_radps = 0.2;
    double error_rad = 0.0;
    RunLoop(
        *c, plant, 4000,
        [&](double t) {
          return std::vector<double>{v_radps * t, v_radps};
        },
        [&](const mjData* d) { error_rad = v_radps * d->time - d->qpos[0]; });
    // On the steady ramp the offset is the same at every sample.
    const double expected_rad = (1.0 - ff) * v_radps / 20.0;
    EXPECT_NEAR(error_rad, expected_rad, 1e-9) << "ff " << ff;
  }
}

TEST(Pid3Test, WithoutIntegratorsGravityLeavesTheClosedFormError) {
  ModelPtr model = LoadModelFromString(Pendulum(50));
  Plant plant(model.get());
  auto c = Make(OneJoint({{"gravity_compensation", false},
                          {"ki_vel_Nmprad", 0.0},
                          {"kp_pos_1ps", 20.0},
                          {"kp_vel_Nmsprad", 50.0}}));
  c->Reset(plant);
  RunLoop(*c, plant, 4000, [](double) {
    return std::vector<double>{0.5, 0.0};
  });
  // At rest kp_vel kp_pos e = tau_gravity(q): e = bias / (kp_pos kp_vel).
  const mjData* d = plant.data();
  EXPECT_NEAR(0.5 - d->qpos[0], d->qfrc_bias[0] / (20.0 * 50.0), 1e-9);
  EXPECT_GT(std::abs(0.5 - d->qpos[0]), 1e-3);  // the case is not trivial

  // The model's bias fed forward removes it without any integrator.
  plant.Reset();
  auto ff = Make(OneJoint({{"gravity_compensation", true},
                           {"ki_vel_Nmprad", 0.0},
                           {"kp_pos_1ps", 20.0},
                           {"kp_vel_Nmsprad", 50.0}}));
  ff->Reset(plant);
  RunLoop(*ff, plant, 4000, [](double) {
    return std::vector<double>{0.5, 0.0};
  });
  EXPECT_NEAR(plant.data()->qpos[0], 0.5, 1e-9);
}

TEST(Pid3Test, CurrentLoopStepIsFirstOrderAsDerived) {
  const double T_m = 0.002, kp = 1.0, dT = 0.001;
  MotorCurrentLoop loop(T_m, kp);
  loop.Reset(0.0);
  const double a = std::exp(-dT / T_m);
  const double p = 1.0 - kp * (1.0 - a) / a;
  EXPECT_DOUBLE_EQ(loop.Pole(dT), p);
  // Mean over period k of the exact motor response: r (1 - beta p^k) with
  // c = T_m (1 - a) / dT, beta = c + (1 - c)(p - a) / (1 - a).
  const double c = T_m * (1.0 - a) / dT;
  const double beta = c + (1.0 - c) * (p - a) / (1.0 - a);
  const double r = 3.0;
  for (int k = 0; k < 30; ++k) {
    const double mean = loop.Step(r, dT);
    EXPECT_NEAR(mean, r * (1.0 - beta * std::pow(p, k)), 1e-12) << k;
    // Sampled current: r (1 - exp(-t / T_closed)), T_closed = -dT / ln p.
    const double t = (k + 1) * dT, T_closed = -dT / std::log(p);
    EXPECT_NEAR(loop.current_A(), r * (1.0 - std::exp(-t / T_closed)), 1e-12)
        << k;
  }
  // For dT -> 0 the discrete design tends to the continuous PI with ki/kp =
  // 1/T_m: T_closed -> T_m / kp, with a relative error O(dT / T_m).
  const double small = 1e-7;
  const double T_closed = -small / std::log(loop.Pole(small));
  EXPECT_NEAR(T_closed, T_m / kp, 1e-4 * T_m / kp);
}

TEST(Pid3Test, CurrentLoopStartsAtRestCarryingTheLoad) {
  MotorCurrentLoop loop(0.002, 1.0);
  loop.Reset(2.5);
  for (int k = 0; k < 10; ++k) EXPECT_NEAR(loop.Step(2.5, 0.001), 2.5, 1e-12);
  EXPECT_EQ(loop.Step(7.0, 0.0), 2.5);  // no time, no change
}

double PeakOvershoot(bool anti_windup, double kp_pos = 2.0) {
  // A 5 N m motor on a 1.25 kg m^2 rotor (no gravity): a 1 rad step
  // saturates the torque for most of the move.
  ModelPtr model = LoadModelFromString(Pendulum(5, /*gravity=*/false));
  Plant plant(model.get());
  auto c =
      Make(OneJoint({{"anti_windup", anti_windup}, {"kp_pos_1ps", kp_pos}}));
  c->Reset(plant);
  double peak = 0.0;
  RunLoop(
      *c, plant, 6000,
      [](double) {
        return std::vector<double>{1.0, 0.0};
      },
      [&](const mjData* d) { peak = std::max(peak, d->qpos[0] - 1.0); });
  return peak;
}

TEST(Pid3Test, AntiWindupBoundsTheOvershootAfterSaturation) {
  const double with = PeakOvershoot(true), without = PeakOvershoot(false);
  // Without it the velocity integrator winds up over the seconds-long
  // saturated move and must unwind past the target. With conditional
  // integration it stays near zero, and since kp_pos^2 e <= 2 a_max (2^2 x
  // 1 rad <= 2 x 4 rad/s^2) the braking the position loop asks for is always
  // available: no overshoot is left beyond the linear loop's (none).
  EXPECT_GT(without, 1.0);
  EXPECT_LT(with, 1e-3);
}

TEST(Pid3Test, HeldJointStaysPutWhileTheOtherMoves) {
  ModelPtr model = LoadModelFromString(TwoLink());
  Plant plant(model.get());
  auto c = Make({{"joints", {"j1"}},
                 {"actuators", {"m1"}},
                 {"position_signals", {"q1"}},
                 {"velocity_signals", {"qd1"}}});
  c->Reset(plant);
  double worst = 0.0, coupling = 0.0;
  std::vector<double> M(4);
  RunLoop(
      *c, plant, 3000,
      [](double t) {
        const double w = 2.0 * M_PI / 2.0;
        return std::vector<double>{0.5 * std::sin(w * t),
                                   0.5 * w * std::cos(w * t)};
      },
      [&](const mjData* d) {
        worst = std::max(worst, std::abs(d->qpos[1]));
        mj_fullM(model.get(), M.data(), d->qM);
        coupling = std::max(coupling, std::abs(M[2] * d->qacc[0]));
      });
  // The hold cancels gravity and Coriolis (the model's bias); what is left
  // is the inertial coupling M21 qdd1 against the hold's stiffness, at most
  // doubled by the hold's dynamics: |q2| <= 2 max|M21 qdd1| / kp.
  EXPECT_GT(worst, 0.0);
  EXPECT_LT(worst, 2.0 * coupling / 2000.0);
  EXPECT_LT(worst, 1e-2);
}

std::string PathOfError(const Json& config) {
  try {
    Make(config);
  } catch (const InputError& e) {
    return e.path() + ": " + e.message();
  }
  return "no error";
}

TEST(Pid3Test, ConfigErrorsNameTheField) {
  Json base = OneJoint();
  Json bad = base;
  bad["actuators"] = {"m", "m2"};
  EXPECT_EQ(PathOfError(bad),
            "controller.actuators: expected 1 entries (one per joint), got 2");
  bad = base;
  bad["kp_vel_Nmsprad"] = {1.0, 2.0};
  EXPECT_EQ(PathOfError(bad),
            "controller.kp_vel_Nmsprad: expected 1 numbers, got 2");
  bad = base;
  bad["kp_pos_1ps"] = -1.0;
  EXPECT_NE(PathOfError(bad).find("controller.kp_pos_1ps: "),
            std::string::npos);
  bad = base;
  bad["joints"] = Json::array();
  EXPECT_EQ(PathOfError(bad), "controller.joints: expected at least one joint");
}

TEST(Pid3Test, PerJointGainsAreANumberOrAnArray) {
  Json two = {
      {"joints", {"j1", "j2"}},           {"actuators", {"m1", "m2"}},
      {"position_signals", {"q1", "q2"}}, {"velocity_signals", {"qd1", "qd2"}},
      {"kp_vel_Nmsprad", {300.0, 40.0}},  {"ki_vel_Nmprad", 100.0}};
  auto c = Make(two);
  Json j = WriteConfig(c->config());
  EXPECT_EQ(j["kp_vel_Nmsprad"], Json({300.0, 40.0}));
  EXPECT_EQ(j["ki_vel_Nmprad"], Json(100.0));
  EXPECT_EQ(c->reference_size(), 4);
}

TEST(Pid3Test, ResetRejectsAnActuatorOnAnotherJoint) {
  ModelPtr model = LoadModelFromString(TwoLink());
  Plant plant(model.get());
  auto c = Make({{"joints", {"j1"}},
                 {"actuators", {"m2"}},
                 {"position_signals", {"q1"}},
                 {"velocity_signals", {"qd1"}}});
  EXPECT_INPUT_ERROR([&] { ResetController(*c, plant, ""); },
                     "controller.actuators.0", "");
}

// The controls of `steps` periods of a sine on j1 of the two-link arm (j2
// held), from a fresh plant.
std::vector<double> TwoLinkControls(Controller& c, int steps) {
  ModelPtr model = LoadModelFromString(TwoLink());
  Plant plant(model.get());
  plant.data()->qpos[1] = 0.3;  // a pose with gravity and coupling on both
  c.Reset(plant);
  std::vector<double> controls;
  RunLoop(
      c, plant, steps,
      [](double t) {
        return std::vector<double>{0.5 * std::sin(3.0 * t),
                                   1.5 * std::cos(3.0 * t)};
      },
      [&](const mjData* d) {
        for (int i = 0; i < model->nu; ++i) controls.push_back(d->ctrl[i]);
      });
  return controls;
}

TEST(Pid3Test, DefaultModelFeedsForwardThePlantsOwnBias) {
  ModelPtr model = LoadModelFromString(Pendulum(50));
  Plant plant(model.get());
  mjData* d = plant.data();
  d->qpos[0] = 0.3;
  d->qvel[0] = 0.7;
  auto c = Make(OneJoint());
  c->Reset(plant);
  mj_step1(model.get(), d);
  Observation obs{0.0, d->sensordata, model->nsensordata, model.get(), d};
  std::vector<double> ctrl(model->nu, 0.0);
  c->Compute(obs, {0.3, 0.0}, 0.0, ctrl.data());
  // The drive starts carrying the feed-forward: with K_t = 1 the first
  // torque is the bias force, computed on the controller's copy of the
  // model at the true state, bit for bit the plant's own qfrc_bias.
  std::vector<double> signals(c->signal_names().size());
  c->Signals(signals.data());
  EXPECT_EQ(signals[3], d->qfrc_bias[0]);
  EXPECT_GT(std::abs(signals[3]), 1.0);

  // A model file with the plant's own XML gives the same controls as the
  // default copy, with Coriolis coupling and a held joint.
  testing::TempDir dir;
  dir.Write("two_link.xml", TwoLink());
  Json j = {{"joints", {"j1"}},
            {"actuators", {"m1"}},
            {"position_signals", {"q1"}},
            {"velocity_signals", {"qd1"}}};
  auto by_copy = Make(j);
  j["model"] = "two_link.xml";
  auto by_file = Make(j, dir.File("spec.json"));
  EXPECT_EQ(TwoLinkControls(*by_copy, 500), TwoLinkControls(*by_file, 500));
}

TEST(Pid3Test, MismatchedModelFeedsForwardItsOwnGravity) {
  testing::TempDir dir;
  dir.Write("heavy.xml", HeavyPendulum(50));
  Json gains = {{"gravity_compensation", true},
                {"ki_vel_Nmprad", 0.0},
                {"kp_pos_1ps", 20.0},
                {"kp_vel_Nmsprad", 50.0},
                {"model", "heavy.xml"}};
  ModelPtr model = LoadModelFromString(Pendulum(50));
  Plant plant(model.get());
  auto c = Make(OneJoint(gains), dir.File("spec.json"));
  c->Reset(plant);
  RunLoop(*c, plant, 4000, [](double) {
    return std::vector<double>{0.5, 0.0};
  });
  // At rest kp_pos kp_vel e + bias_model(q) = bias_plant(q): without
  // integrators the feed-forward's error is left as a position error.
  const double q = plant.data()->qpos[0];
  ModelPtr heavy = LoadModelFromString(HeavyPendulum(50));
  Plant heavy_plant(heavy.get());
  heavy_plant.data()->qpos[0] = q;
  mj_forward(heavy.get(), heavy_plant.data());
  const double bias_plant = plant.data()->qfrc_bias[0];
  const double bias_model = heavy_plant.data()->qfrc_bias[0];
  EXPECT_NEAR(0.5 - q, (bias_plant - bias_model) / (20.0 * 50.0), 1e-9);
  EXPECT_GT(std::abs(0.5 - q), 3e-3);  // twice the weight: a visible error
  // The same gains with the true model leave no error
  // (WithoutIntegratorsGravityLeavesTheClosedFormError).
}

TEST(Pid3Test, ModelIsResolvedInTheResolveStepAndWrittenBackAsWritten) {
  EXPECT_EQ(WriteConfig(Make(OneJoint())->config())["model"], "");
  testing::TempDir dir;
  const std::string heavy = dir.Write("mjcf/heavy.xml", HeavyPendulum(50));
  auto c = Make(OneJoint({{"model", "mjcf/heavy.xml"}}), dir.File("spec.json"));
  EXPECT_EQ(WriteConfig(c->config())["model"], "mjcf/heavy.xml");  // as written
  EXPECT_EQ(std::filesystem::canonical(c->config().model_path),
            std::filesystem::canonical(heavy));
  // The resolved config reads back to itself.
  EXPECT_EQ(
      WriteConfig(
          Make(WriteConfig(c->config()), dir.File("spec.json"))->config()),
      WriteConfig(c->config()));
  // A missing file is an input error of the resolve step.
  EXPECT_EQ(PathOfError(OneJoint({{"model", "nope.xml"}})).substr(0, 41),
            "controller.model: no such MJCF file 'nope");
  // A model of another arm is an input error at Reset.
  dir.Write("two_link.xml", TwoLink());
  ModelPtr model = LoadModelFromString(Pendulum(50));
  Plant plant(model.get());
  auto other = Make(OneJoint({{"model", "two_link.xml"}}), dir.File("s.json"));
  EXPECT_INPUT_ERROR([&] { ResetController(*other, plant, ""); },
                     "controller.model", "expected a model of the plant");
  // Without the feed-forward the model is not loaded.
  auto unused = Make(
      OneJoint({{"model", "two_link.xml"}, {"gravity_compensation", false}}),
      dir.File("s.json"));
  EXPECT_NO_THROW(unused->Reset(plant));
}

std::string ResetError(double timestep_s) {
  ModelPtr model = LoadModelFromString(Pendulum(50));
  model->opt.timestep = timestep_s;
  Plant plant(model.get());
  auto c = Make(OneJoint());
  return testing::PathAndMessage([&] { ResetController(*c, plant, ""); });
}

TEST(Pid3Test, ARingingCurrentLoopIsRejectedBeforeTheRun) {
  // current_kp 1, T_m 2 ms: 0 < p < 1 for dT < T_m ln 2 = 1.386 ms.
  EXPECT_EQ(ResetError(0.001), "no error");
  EXPECT_EQ(ResetError(0.00138), "no error");
  const std::string e = ResetError(0.0014);
  // At Reset the period it runs at is its `period_s` (relative, under the
  // controller's path); at load time the spec names timestep.
  EXPECT_EQ(e.substr(0, 21), "controller.period_s: ") << e;
  EXPECT_NE(e.find("expected timestep < 0.00138629 s"), std::string::npos) << e;

  // Controlled every few steps the period is controller.period_s.
  Pid3Config config;
  try {
    CheckCurrentLoopPeriod(config, 0.002, 0.001);
    FAIL() << "no error";
  } catch (const InputError& err) {
    EXPECT_EQ(err.path(), "period_s");  // relative to the controller
    EXPECT_NE(err.message().find("controller.period_s = 0.002 s (timestep "
                                 "0.001 s"),
              std::string::npos)
        << err.message();
    EXPECT_NE(err.message().find("expected controller.period_s"),
              std::string::npos)
        << err.message();
  }
  EXPECT_NO_THROW(CheckCurrentLoopPeriod(config, 0.001, 0.0005));
  // A larger T_m_s or a lower current_kp widens the stable range.
  config.current_kp = 0.5;  // T_m ln 3 = 2.197 ms
  EXPECT_NO_THROW(CheckCurrentLoopPeriod(config, 0.002, 0.002));
}

TEST(Pid3Test, ASpecWithARingingCurrentLoopIsBadInputAtLoadTime) {
  testing::TempDir dir;
  dir.Write("pendulum.xml", Pendulum(50));
  Json ctrl = OneJoint();
  ctrl["type"] = "pid3";
  Json doc = {
      {"name", "ringing"},
      {"model", "pendulum.xml"},
      {"duration", 0.1},
      {"timestep", 0.002},
      {"controller", ctrl},
      {"reference",
       {{{"type", "constant"}, {"value", 0.0}},
        {{"type", "constant"}, {"value", 0.0}}}},
      {"metrics", {{"signal", "q"}, {"reference", "ref_0"}, {"scale", 1.0}}}};
  const std::string file = dir.File("spec.json");
  // Every timestep: the timestep is what to change.
  InputError e = testing::ErrorOf([&] { ParseExperiment(doc, file); });
  EXPECT_EQ(e.file(), file);
  EXPECT_EQ(e.path(), "timestep");
  // At a period of two 1 ms steps the loop rings too, naming the period.
  doc["timestep"] = 0.001;
  doc["controller"]["period_s"] = 0.002;
  e = testing::ErrorOf([&] { ParseExperiment(doc, file); });
  EXPECT_EQ(e.path(), "controller.period_s");
  doc["controller"]["period_s"] = 0.001;
  EXPECT_NO_THROW(ParseExperiment(doc, file));
}

}  // namespace
}  // namespace ortholab
