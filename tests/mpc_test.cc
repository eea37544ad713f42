#include "controllers/mpc.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "controllers/registry.h"
#include "core/error.h"
#include "experiment/runner.h"
#include "model/linearize.h"
#include "test_util.h"

namespace ortholab {
namespace {

// The registry example: a 2-link arm in the x-z plane (joints about y, links
// along x, gravity -z), torque motors limited to 40 and 20 N m.
class MpcLoopTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.Write("arm.xml", MpcController::Entry().example_mjcf);
  }
  static Json Controller() {
    Json c = MpcController::Entry().example_config;
    c["dtau_max_Nm"] = {1.0, 1.0};
    return c;
  }
  // Joint 1 follows 0.3 sin(pi t) from rest at 0 (its reference velocity
  // 0.3 pi cos(pi t) starts at 0.94 rad/s: the MPC must catch up within
  // its torque-rate limit); joint 2 holds 0.
  RunOutput Run(const Json& controller, double duration_s,
                const Json& initial = Json::array()) {
    Json ref = Json::array();
    ref.push_back(
        {{"type", "sine"}, {"amplitude", 0.3}, {"frequency_hz", 0.5}});
    ref.push_back({{"type", "constant"}, {"value", 0.0}});
    ref.push_back({{"type", "sine"},
                   {"amplitude", 0.3 * M_PI},
                   {"frequency_hz", 0.5},
                   {"phase_rad", M_PI / 2}});
    ref.push_back({{"type", "constant"}, {"value", 0.0}});
    Json doc = {{"name", "mpc_loop"},
                {"model", "arm.xml"},
                {"duration", duration_s},
                {"controller", controller},
                {"reference", ref},
                {"environment", {{"initial", initial}}},
                {"metrics",
                 {{"signal", "q1"},
                  {"reference", "ref_0"},
                  {"stats",
                   {{{"name", "max_error_rad"},
                     {"stat", "max_abs_error"},
                     {"signal", "q1"},
                     {"reference", "ref_0"},
                     {"t0_s", 0.5}}}}}}};
    ExperimentSpec spec = ParseExperiment(doc, dir_.File("spec.json"));
    ModelPtr model = LoadExperimentModel(spec);
    return RunExperiment(spec, model.get());
  }
  // The MPC (its `model` = model_file, "" = the plant's copy) after its
  // first Compute on a plant of `model` at rest.
  std::unique_ptr<MpcController> FirstStep(const mjModel* model,
                                           const std::string& model_file) {
    Plant plant(model);
    mj_forward(model, plant.data());
    Json c = Controller();
    if (!model_file.empty()) c["model"] = model_file;
    JsonReader r(c, dir_.File("spec.json"), "controller");
    MpcConfig config = ReadConfig<MpcConfig>(r);
    config.Resolve(dir_.File("spec.json"), "controller");  // its `model`
    auto mpc = std::make_unique<MpcController>(config);
    mpc->Reset(plant);
    mjData* d = plant.data();
    mj_step1(model, d);
    Observation obs{0.0, d->sensordata, model->nsensordata, model, d};
    std::vector<double> ctrl(model->nu, 0.0);
    mpc->Compute(obs, {0.0, 0.0, 0.0, 0.0}, 0.0, ctrl.data());
    return mpc;
  }
  const std::vector<double>& Column(const RunOutput& out,
                                    const std::string& name) {
    int c = out.trace.Column(name);
    EXPECT_GE(c, 0) << name;
    return out.trace.values[c];
  }
  testing::TempDir dir_;
};

TEST_F(MpcLoopTest, TracksWithinItsTorqueAndRateLimits) {
  RunOutput out = Run(Controller(), 3.0);
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  // Once the start-up catch-up is over the arm follows to a fraction of a
  // milliradian (0.3 rad amplitude).
  EXPECT_LT(out.metrics["max_error_rad"].get<double>(), 2e-3);
  const std::vector<double>& u1 = Column(out, "u.motor1");
  const std::vector<double>& u2 = Column(out, "u.motor2");
  double max_step = 0, max_u1 = 0, max_u2 = 0;
  for (size_t i = 1; i < u1.size(); ++i) {
    max_step = std::max(
        {max_step, std::fabs(u1[i] - u1[i - 1]), std::fabs(u2[i] - u2[i - 1])});
  }
  for (size_t i = 0; i < u1.size(); ++i) {
    max_u1 = std::max(max_u1, std::fabs(u1[i]));
    max_u2 = std::max(max_u2, std::fabs(u2[i]));
  }
  // The increment bound is active at the start (the QP lives at it) and
  // never exceeded beyond the solver's tolerance.
  EXPECT_LE(max_step, 1.0 + 1e-6);
  EXPECT_GT(max_step, 0.99);
  EXPECT_LE(max_u1, 40.0);
  EXPECT_LE(max_u2, 20.0);
  // Every QP converged (a failure would have ended the run): the first
  // one cold by the interior point, most later ones by the exact default's
  // active-set finish from the last answer's active set (0 iterations).
  const std::vector<double>& it = Column(out, "mpc.qp_iterations");
  EXPECT_GT(it.front(), 0.0);
  EXPECT_GT(std::count(it.begin(), it.end(), 0.0),
            static_cast<long>(it.size() / 2));
}

// Along a smooth reference the last answer, shifted, is nearly optimal:
// the close warm start keeps its small multipliers and needs fewer
// iterations than the conservative floors, for the same tracking. (The
// interior point alone: with the polish most steps take none.)
TEST_F(MpcLoopTest, CloseWarmStartNeedsFewerIterations) {
  Json close = Controller(), cons = Controller();
  close["qp_polish"] = false;
  cons["qp_polish"] = false;
  cons["qp_close_warm_start"] = false;
  RunOutput a = Run(close, 3.0), b = Run(cons, 3.0);
  ASSERT_EQ(a.status, RunStatus::kOk) << a.message;
  ASSERT_EQ(b.status, RunStatus::kOk) << b.message;
  auto mean = [&](const RunOutput& r) {
    const std::vector<double>& it = Column(r, "mpc.qp_iterations");
    double s = 0;
    for (double v : it) s += v;
    return s / it.size();
  };
  const double ma = mean(a), mb = mean(b);
  std::cout << "mean QP iterations: close " << ma << ", conservative " << mb
            << "\n";
  EXPECT_LT(ma, 0.75 * mb);
  EXPECT_LT(a.metrics["max_error_rad"].get<double>(), 2e-3);
  EXPECT_NEAR(a.metrics["max_error_rad"].get<double>(),
              b.metrics["max_error_rad"].get<double>(), 2e-4);
}

// w_dtau weights the torque increment: the applied torque changes less
// from step to step (summed over the run) while the arm still tracks.
TEST_F(MpcLoopTest, IncrementWeightSmoothsTheTorque) {
  Json plain = Controller(), weighted = Controller();
  weighted["w_dtau"] = {0.5, 0.5};
  RunOutput a = Run(plain, 2.0), b = Run(weighted, 2.0);
  ASSERT_EQ(a.status, RunStatus::kOk) << a.message;
  ASSERT_EQ(b.status, RunStatus::kOk) << b.message;
  auto variation = [&](const RunOutput& r) {
    const std::vector<double>& u = Column(r, "u.motor1");
    double v = 0;
    for (size_t i = 1; i < u.size(); ++i) v += std::fabs(u[i] - u[i - 1]);
    return v;
  };
  const double va = variation(a), vb = variation(b);
  std::cout << "torque variation (N m): plain " << va << ", w_dtau 0.5 " << vb
            << "\n";
  EXPECT_LT(vb, va);
  EXPECT_LT(b.metrics["max_error_rad"].get<double>(), 2e-3);
}

TEST_F(MpcLoopTest, SoftOutputBoundHoldsTheEndEffector) {
  // Joint 1 rotating positively swings the tip down (-z): at 0.3 rad it
  // would reach z = -0.55 sin(0.3) = -0.16 m. Bound it at z >= -0.1 m.
  Json c = Controller();
  c["output_site"] = "ee";
  c["output_axes"] = {"z"};
  c["output_min_m"] = {-0.1};
  c["output_max_m"] = {nullptr};
  RunOutput out = Run(c, 3.0);
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  const std::vector<double>& pz = Column(out, "mpc.p_pred_z");
  double lowest = *std::min_element(pz.begin(), pz.end());
  EXPECT_GT(lowest, -0.1 - 1e-3) << "predicted tip below the bound";
  // Without the bound the same run goes well below it.
  RunOutput free = Run(Controller(), 3.0);
  ASSERT_EQ(free.status, RunStatus::kOk);
  EXPECT_LT(free.metrics["max_error_rad"].get<double>(), 2e-3);
  // The tip's real height from the joint angles: z = -(0.3 sin q1 +
  // 0.25 sin(q1 + q2)). The bound holds to a millimetre (the linear model
  // is relinearised every step); the free run goes 5 cm lower.
  auto lowest_tip = [&](const RunOutput& r) {
    const std::vector<double>& q1 = Column(r, "q1");
    const std::vector<double>& q2 = Column(r, "q2");
    double z_min = 0;
    for (size_t i = 0; i < q1.size(); ++i) {
      z_min = std::min(
          z_min, -(0.3 * std::sin(q1[i]) + 0.25 * std::sin(q1[i] + q2[i])));
    }
    return z_min;
  };
  EXPECT_GT(lowest_tip(out), -0.1 - 1e-3);
  EXPECT_LT(lowest_tip(free), -0.15);
}

TEST_F(MpcLoopTest, InfeasibleHardBoundEndsTheRunWithItsReason) {
  // Start with the tip already below a hard bound: no torque can lift it
  // within one step, so the first QP is infeasible. The run must say so,
  // not apply a wrong torque.
  Json c = Controller();
  c["output_axes"] = {"z"};
  c["output_min_m"] = {-0.1};
  c["output_max_m"] = {nullptr};
  c["output_soft"] = false;
  Json initial = {{{"element", "joint"},
                   {"name", "j1"},
                   {"field", "qpos"},
                   {"value", 0.5}}};
  RunOutput out = Run(c, 0.5, initial);
  EXPECT_EQ(out.status, RunStatus::kError);
  EXPECT_NE(out.message.find("QP"), std::string::npos) << out.message;
  EXPECT_LT(out.steps, 5);
}

TEST_F(MpcLoopTest, AlglibBackendGivesTheSameControl) {
  Json c = Controller();
  RunOutput ours = Run(c, 0.025);
  c["qp_solver"] = "alglib";
  RunOutput ref = Run(c, 0.025);
  ASSERT_EQ(ours.status, RunStatus::kOk) << ours.message;
  ASSERT_EQ(ref.status, RunStatus::kOk) << ref.message;
  const std::vector<double>& a = Column(ours, "u.motor1");
  const std::vector<double>& b = Column(ref, "u.motor1");
  ASSERT_EQ(a.size(), b.size());
  // Both solve the same QPs to ~1e-8 relative, which leaves the first
  // torque determined to ~3e-3 N m (qp_solver_test compares the QPs
  // themselves); over 25 closed-loop steps the two runs stay that close.
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-2) << i;
}

// The one-sided linearisation (B analytic) changes the model by O(k_s)
// in the state columns only: the closed loop tracks as the paper's central
// scheme does, to a small fraction of its error.
TEST_F(MpcLoopTest, ForwardLinearizationTracksAsCentralDoes) {
  Json forward = Controller();
  forward["linearization"] = "forward";
  RunOutput a = Run(Controller(), 3.0), b = Run(forward, 3.0);
  ASSERT_EQ(a.status, RunStatus::kOk) << a.message;
  ASSERT_EQ(b.status, RunStatus::kOk) << b.message;
  const double ea = a.metrics["max_error_rad"].get<double>();
  const double eb = b.metrics["max_error_rad"].get<double>();
  std::cout << "max error: central " << ea << ", forward " << eb << "\n";
  EXPECT_LT(eb, 2e-3);
  EXPECT_NEAR(ea, eb, 0.05 * ea);
}

TEST_F(MpcLoopTest, ControlPeriodMustBeTheTimestep) {
  // Refused as bad input before the run, naming the field.
  Json c = Controller();
  c["period_s"] = 0.002;
  const InputError e = testing::ErrorOf([&] { Run(c, 0.01); });
  EXPECT_EQ(e.file(), dir_.File("spec.json"));
  EXPECT_EQ(e.path(), "controller.period_s");
  EXPECT_NE(e.message().find("expected controller.period_s equal to the "
                             "timestep (0.001 s), got 0.002 s"),
            std::string::npos)
      << e.what();
  // A caller that runs it at another period than Reset saw still fails.
  ModelPtr model = LoadModelFromString(MpcController::Entry().example_mjcf);
  Plant plant(model.get());
  mj_forward(model.get(), plant.data());
  const Json config = Controller();
  JsonReader r(config, dir_.File("spec.json"), "controller");
  MpcController mpc(ReadConfig<MpcConfig>(r));
  mpc.Reset(plant);
  mj_step1(model.get(), plant.data());
  Observation obs{0.0, plant.data()->sensordata, model->nsensordata,
                  model.get(), plant.data()};
  std::vector<double> ctrl(model->nu, 0.0);
  EXPECT_THROW(mpc.Compute(obs, {0.0, 0.0, 0.0, 0.0}, 0.002, ctrl.data()),
               std::runtime_error);
}

// The example arm (links of 2 and 1 kg) with its link masses scaled: a
// model mismatch of one field.
std::string HeavyArm(double factor) {
  std::string s = MpcController::Entry().example_mjcf;
  for (double kg : {2.0, 1.0}) {
    const std::string from = "mass=\"" + std::to_string(int(kg)) + "\"";
    s.replace(s.find(from), from.size(),
              "mass=\"" + std::to_string(kg * factor) + "\"");
  }
  return s;
}

TEST_F(MpcLoopTest, DefaultModelEqualsThePlantsOwn) {
  // The default prediction model is a copy of the plant's: the QP's
  // dynamics are the plant model's own Stirling linearisation at the state
  // the MPC starts from (measured joints = true ones at t = 0), with the
  // plant's bias as the first torque.
  ModelPtr model = LoadModelFromString(MpcController::Entry().example_mjcf);
  Plant plant(model.get());
  mjData* d = plant.data();
  d->qpos[0] = 0.2;
  d->qpos[1] = -0.4;
  mj_forward(model.get(), d);
  const Json config = Controller();
  JsonReader r(config, "spec.json", "controller");
  MpcController mpc(ReadConfig<MpcConfig>(r));
  mpc.Reset(plant);
  mj_step1(model.get(), d);
  Observation obs{0.0, d->sensordata, model->nsensordata, model.get(), d};
  std::vector<double> ctrl(model->nu, 0.0);
  mpc.Compute(obs, {0.2, -0.4, 0.0, 0.0}, 0.0, ctrl.data());
  StirlingLinearizer lin(model.get(), {0, 1}, {0, 1}, -1, {},
                         StirlingConfig{1e-6});
  const LinearModel& expected =
      lin.Linearize(d, Eigen::Vector2d(d->qfrc_bias[0], d->qfrc_bias[1]));
  const OcpQp& qp = mpc.last_qp();
  EXPECT_EQ(Eigen::MatrixXd(qp.A[0].topLeftCorner(4, 4)), expected.A);
  EXPECT_EQ(Eigen::MatrixXd(qp.B[0].topLeftCorner(4, 2)), expected.B);
  EXPECT_EQ(Eigen::VectorXd(qp.b[0].head(4)), expected.w);

  // A model file with the plant's own XML runs the same loop.
  Json c = Controller();
  RunOutput by_copy = Run(c, 0.3);
  c["model"] = "arm.xml";
  RunOutput by_file = Run(c, 0.3);
  ASSERT_EQ(by_copy.status, RunStatus::kOk) << by_copy.message;
  EXPECT_EQ(Column(by_copy, "u.motor1"), Column(by_file, "u.motor1"));
  EXPECT_EQ(Column(by_copy, "u.motor2"), Column(by_file, "u.motor2"));
  // And the resolved spec writes the default model "" (a copy).
  EXPECT_EQ(ParseControllerSpec(Controller(), "spec.json", "controller")
                .ConfigJson()["model"],
            "");
}

// The controller's QP promises one A and B at every stage
// (changed.same_dynamics, which lets the solver read stage 0's only), and
// keeps the promise step after step, with and without output rows.
TEST_F(MpcLoopTest, QpKeepsItsSameDynamicsPromise) {
  ModelPtr model = LoadModelFromString(MpcController::Entry().example_mjcf);
  for (bool outputs : {false, true}) {
    Json c = Controller();
    if (outputs) {
      c["output_site"] = "ee";
      c["output_axes"] = {"z"};
      c["output_min_m"] = {-0.1};
      c["output_max_m"] = {nullptr};
    }
    Plant plant(model.get());
    mjData* d = plant.data();
    mj_forward(model.get(), d);
    JsonReader r(c, "spec.json", "controller");
    MpcController mpc(ReadConfig<MpcConfig>(r));
    mpc.Reset(plant);
    std::vector<double> ctrl(model->nu, 0.0);
    for (int step = 0; step < 5; ++step) {
      mj_step1(model.get(), d);
      Observation obs{step * model->opt.timestep, d->sensordata,
                      model->nsensordata, model.get(), d};
      mpc.Compute(obs, {0.3, 0.0, 0.9, 0.0},
                  step == 0 ? 0.0 : model->opt.timestep, ctrl.data());
      const OcpQp& qp = mpc.last_qp();
      EXPECT_TRUE(qp.changed.same_dynamics);
      EXPECT_NO_THROW(qp.Validate())
          << "outputs " << outputs << " step " << step;
      EXPECT_NE(qp.A[0], Eigen::MatrixXd::Zero(qp.nx, qp.nx));
      for (int i = 0; i < model->nu; ++i) d->ctrl[i] = ctrl[i];
      mj_step2(model.get(), d);
    }
  }
}

TEST_F(MpcLoopTest, MismatchedModelPredictsWithItsOwnDynamics) {
  dir_.Write("heavy.xml", HeavyArm(2.0));
  dir_.Write("heavier.xml", HeavyArm(1.2));
  ModelPtr model = LoadModelFromString(MpcController::Entry().example_mjcf);
  auto first_qp = [&](const std::string& model_file) {
    std::unique_ptr<MpcController> mpc = FirstStep(model.get(), model_file);
    std::vector<double> signals(mpc->signal_names().size());
    mpc->Signals(signals.data());
    return std::make_pair(Eigen::MatrixXd(mpc->last_qp().B[0]), signals[2]);
  };
  auto [B_true, tau_true] = first_qp("");
  auto [B_heavy, tau_heavy] = first_qp("heavy.xml");
  // Twice the link mass, the same armature: the predicted acceleration per
  // N m (dT M^-1, B's velocity rows) drops by about half.
  EXPECT_LT(B_heavy(2, 0), 0.75 * B_true(2, 0));
  EXPECT_GT(B_heavy(2, 0), 0.4 * B_true(2, 0));
  // The first torque starts from the heavier arm's gravity (within the 1 N m
  // increment of the first step).
  EXPECT_GT(std::abs(tau_heavy - tau_true), 1.0);

  // Closed loop: a 20 % heavier model changes what the MPC does, and the
  // tracking still holds (the loop is relinearised at the measured state
  // every step).
  Json c = Controller();
  c["model"] = "heavier.xml";
  RunOutput heavy = Run(c, 3.0);
  RunOutput right = Run(Controller(), 3.0);
  ASSERT_EQ(heavy.status, RunStatus::kOk) << heavy.message;
  EXPECT_NE(Column(heavy, "u.motor1"), Column(right, "u.motor1"));
  // The wrong model costs accuracy (1.3 against 0.35 mrad here) but tracks.
  const double e_heavy = heavy.metrics["max_error_rad"].get<double>();
  const double e_right = right.metrics["max_error_rad"].get<double>();
  EXPECT_GT(e_heavy, 2.0 * e_right);
  EXPECT_LT(e_heavy, 2e-3);
}

TEST_F(MpcLoopTest, AModelFileStepsWithThePlantsIntegrator) {
  // The plant integrates with RK4; the model file, the same arm, says
  // Euler. The MPC predicts the plant's steps: its linearisation is the
  // plant copy's, bit for bit.
  std::string rk4 = MpcController::Entry().example_mjcf;
  const std::string euler = R"(integrator="Euler")";
  ASSERT_NE(rk4.find(euler), std::string::npos);
  dir_.Write("euler.xml", rk4);
  rk4.replace(rk4.find(euler), euler.size(), R"(integrator="RK4")");
  ModelPtr model = LoadModelFromString(rk4);
  const OcpQp own = FirstStep(model.get(), "")->last_qp();
  const OcpQp from_file = FirstStep(model.get(), "euler.xml")->last_qp();
  EXPECT_EQ(Eigen::MatrixXd(from_file.A[0]), Eigen::MatrixXd(own.A[0]));
  EXPECT_EQ(Eigen::MatrixXd(from_file.B[0]), Eigen::MatrixXd(own.B[0]));
  EXPECT_EQ(Eigen::VectorXd(from_file.b[0]), Eigen::VectorXd(own.b[0]));
}

TEST(MpcConfigTest, BadConfigsNameTheField) {
  auto error = [](const Json& patch) -> std::string {
    Json c = MpcController::Entry().example_config;
    for (auto it = patch.begin(); it != patch.end(); ++it) c[it.key()] = *it;
    try {
      ParseControllerSpec(c, "spec.json", "controller");
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error({{"w_q", {1.0}}}).find("controller.w_q"), std::string::npos);
  EXPECT_NE(error({{"tau_min_Nm", {5, 5}}, {"tau_max_Nm", {1, 10}}})
                .find("controller.tau_min_Nm.0"),
            std::string::npos);
  EXPECT_NE(error({{"output_axes", {"w"}}}).find("controller.output_axes.0"),
            std::string::npos);
  EXPECT_NE(error({{"qp_solver", "osqp"}}).find("controller.qp_solver"),
            std::string::npos);
  EXPECT_NE(error({{"horizon", 0}}).find("controller.horizon"),
            std::string::npos);
  EXPECT_NE(
      error({{"linearization", "backward"}}).find("controller.linearization"),
      std::string::npos);
  EXPECT_EQ(error({{"linearization", "forward"}}), "");
  // Weights past what the QP can solve in double precision are refused
  // (1e300 used to end ok with the arm adrift), each naming its path.
  EXPECT_EQ(error({{"w_q", {1e300, 1e8}}}),
            "spec.json: controller.w_q.0: expected a number in [0, 1e+12], "
            "got 1e+300");
  for (const char* key : {"w_qd", "w_vq", "w_vqd"}) {
    EXPECT_NE(error({{key, {1.0, 1e13}}})
                  .find(std::string("controller.") + key +
                        ".1: expected a number "
                        "in [0, 1e+12]"),
              std::string::npos)
        << key;
  }
  EXPECT_NE(error({{"w_tau", {0.0, 1.0}}}).find("controller.w_tau.0"),
            std::string::npos);
  EXPECT_NE(error({{"w_tau", {1.0, 1e13}}}).find("controller.w_tau.1"),
            std::string::npos);
  // w_dtau: empty or one per joint, each in [0, 1e12].
  EXPECT_NE(error({{"w_dtau", {0.5}}}).find("controller.w_dtau"),
            std::string::npos);
  EXPECT_NE(error({{"w_dtau", {0.5, -1.0}}}).find("controller.w_dtau.1"),
            std::string::npos);
  EXPECT_EQ(error({{"w_dtau", {0.0, 1e12}}}), "");
  EXPECT_NE(
      error({{"terminal_factor", 1e5}}).find("controller.terminal_factor"),
      std::string::npos);
  EXPECT_NE(
      error({{"output_penalty_l1", 1e13}}).find("controller.output_penalty_l1"),
      std::string::npos);
  EXPECT_NE(
      error({{"output_penalty_l2", 1e16}}).find("controller.output_penalty_l2"),
      std::string::npos);
  EXPECT_EQ(error({{"qp_tolerance", 1.0}}),
            "spec.json: controller.qp_tolerance: expected a number in (0, "
            "0.0001], got 1");
  // The ends of the ranges are accepted.
  EXPECT_EQ(error({{"w_q", {1e12, 0.0}},
                   {"w_tau", {1e-12, 1e12}},
                   {"terminal_factor", 1e4},
                   {"qp_tolerance", 1e-4}}),
            "");
  // Three joints need their own weights (the defaults are paper B's two).
  Json three = {{"joints", {"a", "b", "c"}},
                {"actuators", {"a", "b", "c"}},
                {"position_signals", {"a", "b", "c"}},
                {"velocity_signals", {"a", "b", "c"}}};
  Json c = three;
  c["type"] = "mpc";  // no weights given: the 2-entry defaults do not fit
  std::string msg;
  try {
    ParseControllerSpec(c, "spec.json", "controller");
  } catch (const InputError& e) {
    msg = e.what();
  }
  EXPECT_NE(msg.find("expected 3"), std::string::npos) << msg;
}

}  // namespace
}  // namespace ortholab
