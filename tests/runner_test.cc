#include "experiment/runner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "controllers/impedance.h"
#include "core/error.h"
#include "core/files.h"
#include "experiment/spec_fields.h"
#include "report/result.h"
#include "runner_test_fixture.h"
#include "sleepy_controller.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::ErrorOf;
using testing::SpringSpec;

using testing::kSpringXml;
using testing::RunnerTest;
using testing::TempDir;

// The trace columns of a SpringSpec run: time, reference, the sensors, the
// `joint` channels asked for, the control and the impedance's signals.
std::vector<std::string> SpringColumns(
    const std::vector<std::string>& joint = {}) {
  std::vector<std::string> columns = {"t", "ref", "force", "position"};
  columns.insert(columns.end(), joint.begin(), joint.end());
  for (const char* c : {"u.drive", "impedance.error_N", "impedance.dx_m",
                        "impedance.x_d_m", "impedance.x_c_m"}) {
    columns.push_back(c);
  }
  return columns;
}

// One environment setting (an event when `time_s` is given).
Json Setting(const std::string& element, const std::string& name,
             const std::string& field, double value,
             std::optional<double> time_s = std::nullopt) {
  Json j = {
      {"element", element}, {"name", name}, {"field", field}, {"value", value}};
  if (time_s) j["time_s"] = *time_s;
  return j;
}

TEST_F(RunnerTest, FixedImpedanceSteadyErrorMatchesClosedForm) {
  // Force-error-driven impedance: at rest k_d dx = e and e = f_r - k f(x_c)
  // where the servo (kp) and bone (k_e) act in series, so
  // e_ss = k_d (f_r - k_s (x_d - x_e)) / (k_d + k_s), k_s = kp k_e/(kp + k_e).
  for (double x_d : {0.0, 0.02}) {
    Json doc = SpringSpec();
    doc["duration"] = 3.0;
    doc["controller"]["x_d_m"] = x_d;
    RunOutput out = Run(doc);
    ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
    const double kp = 40000, ke = 800, kd = 800, fr = 40;
    const double ks = kp * ke / (kp + ke);
    const double e_ss = kd * (fr - ks * x_d) / (kd + ks);
    EXPECT_NEAR(out.metrics["steady_error"].get<double>(), std::fabs(e_ss),
                1e-6 * fr)
        << "x_d = " << x_d;
  }
}

TEST_F(RunnerTest, TraceHasOneRowPerStepAndNamedColumns) {
  RunOutput out = Run(SpringSpec());
  ASSERT_EQ(out.status, RunStatus::kOk);
  EXPECT_EQ(out.steps, 1000);
  EXPECT_EQ(out.trace.rows(), 1000u);
  EXPECT_EQ(out.trace.columns, SpringColumns());
  EXPECT_DOUBLE_EQ(out.trace.values[0][999], 0.999);
}

TEST_F(RunnerTest, EventTakesEffectAtFirstStepAtOrAfterItsTime) {
  Json doc = SpringSpec();
  doc["duration"] = 0.05;
  // 0.0105 s falls between steps 10 and 11: step 11 (t = 0.011) is the
  // first at or after it. 0.02 s is step 20 exactly. The stiffness event
  // rides along to check that the base model is left alone.
  doc["environment"] = {
      {"events",
       {Setting("joint", "x", "qpos", 0.07, 0.02),
        Setting("joint", "x", "qpos", 0.05, 0.0105),
        Setting("tendon", "bone", "stiffness", 1500, 0.0105)}}};
  ExperimentSpec spec = Spec(doc);
  ModelPtr model = LoadExperimentModel(spec);
  RunOutput out = RunExperiment(spec, model.get());
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  // Rows hold sensors computed at the start of each step, after its events.
  const auto& pos = out.trace.values[out.trace.Column("position")];
  EXPECT_LT(std::fabs(pos[10]), 0.01);
  EXPECT_DOUBLE_EQ(pos[11], 0.05);
  EXPECT_NE(pos[19], 0.07);
  EXPECT_DOUBLE_EQ(pos[20], 0.07);
  int bone = mj_name2id(model.get(), mjOBJ_TENDON, "bone");
  EXPECT_EQ(model->tendon_stiffness[bone], 800);
}

TEST_F(RunnerTest, UnstableStepEndsDiverged) {
  Json doc = SpringSpec();
  doc["timestep"] = 0.05;  // omega dt = 10 for the 4e4 N/m servo: unstable
  doc["duration"] = 20.0;
  RunOutput out = Run(doc);
  EXPECT_EQ(out.status, RunStatus::kDiverged);
  EXPECT_FALSE(out.message.empty());
  EXPECT_LT(out.steps, 400);
  // The last logged row is the failing step, and nothing after it.
  EXPECT_EQ(out.trace.rows(), static_cast<size_t>(out.steps));
}

TEST_F(RunnerTest, SafetyLimitEndsTheRun) {
  Json doc = SpringSpec();
  doc["safety"] = {{"limits", {{{"signal", "force"}, {"max_abs", 10.0}}}}};
  RunOutput out = Run(doc);
  EXPECT_EQ(out.status, RunStatus::kSafetyLimit);
  EXPECT_NE(out.message.find("force"), std::string::npos) << out.message;
  const auto& f = out.trace.values[out.trace.Column("force")];
  EXPECT_GT(std::fabs(f.back()), 10.0);
  for (size_t i = 0; i + 1 < f.size(); ++i) EXPECT_LE(std::fabs(f[i]), 10.0);
}

TEST_F(RunnerTest, ControllerRunsAtItsOwnPeriod) {
  Json doc = SpringSpec();
  doc["duration"] = 0.02;
  doc["controller"]["period_s"] = 0.004;
  RunOutput out = Run(doc);
  ASSERT_EQ(out.status, RunStatus::kOk);
  const auto& u = out.trace.values[out.trace.Column("u.drive")];
  for (size_t k = 1; k < u.size(); ++k) {
    if (k % 4 != 0) EXPECT_EQ(u[k], u[k - 1]) << "k = " << k;
  }
  EXPECT_NE(u[4], u[3]);
}

TEST_F(RunnerTest, ComputeTimeIsMeasuredPerCallAgainstTheControlPeriod) {
  // 20 calls of a 10 ms period; calls 3 and 11 sleep 25 ms.
  Json doc = SpringSpec();
  doc["duration"] = 0.2;
  doc["controller"]["period_s"] = 0.01;
  ExperimentSpec spec = Spec(doc);
  testing::UseSleepyController(&spec, {3, 11}, 0.025);
  ModelPtr model = LoadExperimentModel(spec);
  RunOutput out = RunExperiment(spec, model.get());
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  const ComputeTiming& c = out.compute;
  EXPECT_EQ(c.calls, 20);
  EXPECT_DOUBLE_EQ(c.period_s, 0.01);
  EXPECT_TRUE(c.exact);
  EXPECT_EQ(c.over_period, 2);
  EXPECT_GT(c.p50_us, 0.0);
  EXPECT_LT(c.p50_us, 10000.0);
  // The 2 sleeping calls are 10 % of the calls: p99 and max are theirs.
  EXPECT_GE(c.p99_us, 25000.0);
  EXPECT_GE(c.max_us, c.p99_us);
  EXPECT_GT(c.mean_us, 2 * 25000.0 / 20);
  // Every step's control: the period is the timestep, one call a step.
  doc["duration"] = 0.05;
  doc["controller"].erase("period_s");
  spec = Spec(doc);
  testing::UseSleepyController(&spec, {}, 0.0);
  out = RunExperiment(spec, model.get());
  EXPECT_EQ(out.compute.calls, 50);
  EXPECT_DOUBLE_EQ(out.compute.period_s, 0.001);
  EXPECT_LE(out.compute.p50_us, out.compute.p99_us);
  EXPECT_LE(out.compute.p99_us, out.compute.max_us);
}

TEST_F(RunnerTest, ARunThatFailsCountsTheCallsItMade) {
  // Diverges at some step: the calls up to it are timed, no more.
  Json doc = SpringSpec();
  doc["timestep"] = 0.05;  // unstable, as UnstableStepEndsDiverged
  doc["duration"] = 20.0;
  RunOutput out = Run(doc);
  ASSERT_EQ(out.status, RunStatus::kDiverged);
  ASSERT_LT(out.steps, 400);
  EXPECT_EQ(out.compute.calls, out.steps);
  EXPECT_GT(out.compute.max_us, 0.0);
}

TEST_F(RunnerTest, PeriodThatIsNotAMultipleIsAnInputError) {
  Json doc = SpringSpec();
  doc["controller"]["period_s"] = 0.0015;
  const InputError e = ErrorOf([&] { Run(doc); });
  EXPECT_EQ(e.path(), "controller.period_s");
}

TEST_F(RunnerTest, UnknownColumnsAreInputErrors) {
  Json doc = SpringSpec();
  doc["metrics"]["signal"] = "forse";
  const InputError signal_error = ErrorOf([&] { Run(doc); });
  EXPECT_EQ(signal_error.path(), "metrics.signal");
  EXPECT_NE(std::string(signal_error.what()).find("force"), std::string::npos);
  doc = SpringSpec();
  doc["controller"]["force_signal"] = "nothing";
  const InputError force_error = ErrorOf([&] { Run(doc); });
  EXPECT_EQ(force_error.path(), "controller.force_signal");
  EXPECT_EQ(force_error.file(), dir_.File("spec.json"));
}

TEST_F(RunnerTest, WindowsAreScoredSeparately) {
  Json doc = SpringSpec();
  doc["metrics"]["windows"] = {{{"name", "late"}, {"t0_s", 0.5}}};
  RunOutput out = Run(doc);
  ASSERT_EQ(out.status, RunStatus::kOk);
  EXPECT_DOUBLE_EQ(out.metrics["t0_s"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(out.metrics["windows"]["late"]["t0_s"].get<double>(), 0.5);
  EXPECT_LE(out.metrics["windows"]["late"]["max_error"].get<double>(),
            out.metrics["max_error"].get<double>());
}

TEST_F(RunnerTest, JointChannelsAreTraceColumnsOnlyWhenAsked) {
  Json doc = SpringSpec();
  doc["metrics"]["stats"] = {
      {{"name", "mean_x"}, {"stat", "mean"}, {"signal", "qpos.x"}}};
  doc["safety"] = {{"limits", {{{"signal", "qvel.x"}, {"max_abs", 100.0}}}}};
  RunOutput out = Run(doc);
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  EXPECT_EQ(out.trace.columns, SpringColumns({"qpos.x", "qvel.x"}));
  // The same row's state as the jointpos sensor, exactly.
  EXPECT_EQ(out.trace.values[out.trace.Column("qpos.x")],
            out.trace.values[out.trace.Column("position")]);
  // Asking for them changes nothing else.
  RunOutput plain = Run(SpringSpec());
  EXPECT_EQ(out.trace.values[out.trace.Column("force")],
            plain.trace.values[plain.trace.Column("force")]);
  Json metrics = out.metrics;
  metrics.erase("mean_x");
  EXPECT_EQ(metrics, plain.metrics);
}

TEST_F(RunnerTest, ControllerMayBindAJointChannel) {
  Json doc = SpringSpec();
  doc["controller"]["position_signal"] = "qpos.x";
  RunOutput out = Run(doc);
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  EXPECT_GE(out.trace.Column("qpos.x"), 0);
  // The channel equals the position sensor, so the run is the same.
  EXPECT_EQ(out.metrics, Run(SpringSpec()).metrics);
  doc["controller"]["position_signal"] = "qpos.y";
  const InputError e = ErrorOf([&] { Run(doc); });
  EXPECT_EQ(e.path(), "controller.position_signal");
  EXPECT_NE(e.message().find("no joint 'y' (joints: x)"), std::string::npos)
      << e.what();
}

TEST_F(RunnerTest, StartPoseOutsideAJointRangeIsAnInputError) {
  std::string xml = kSpringXml;
  const std::string joint = R"(<joint name="x" type="slide" axis="0 0 1")";
  ASSERT_NE(xml.find(joint), std::string::npos);
  xml.replace(xml.find(joint), joint.size(),
              joint + R"( limited="true" range="-0.05 0.05")");
  dir_.Write("spring.xml", xml);
  Json doc = SpringSpec();
  doc["duration"] = 0.01;
  doc["environment"] = {{"initial",
                         {Setting("tendon", "bone", "stiffness", 900),
                          Setting("joint", "x", "qpos", 0.07)}}};
  const InputError e = ErrorOf([&] { Run(doc); });
  EXPECT_EQ(e.path(), "environment.initial.1.value");
  EXPECT_EQ(e.file(), dir_.File("spec.json"));
  EXPECT_NE(e.message().find("0.07 m, outside its range [-0.05, 0.05]"),
            std::string::npos)
      << e.what();
  // On the bound is inside.
  doc["environment"]["initial"][1]["value"] = 0.05;
  EXPECT_EQ(Run(doc).status, RunStatus::kOk);
}

TEST_F(RunnerTest, ResultJsonIsByteIdenticalBetweenRuns) {
  ExperimentSpec spec = Spec(SpringSpec());
  ModelPtr model = LoadExperimentModel(spec);
  std::string a = DumpJson(ResultJson(spec, RunExperiment(spec, model.get())));
  std::string b = DumpJson(ResultJson(spec, RunExperiment(spec, model.get())));
  EXPECT_EQ(a, b);
  EXPECT_EQ(a.find("wall"), std::string::npos)
      << "timing leaked into result.json";
}

std::string InputErrorPath(const std::function<void()>& f, std::string* what) {
  try {
    f();
  } catch (const InputError& e) {
    if (what) *what = e.message();
    return e.path();
  }
  ADD_FAILURE() << "expected an InputError";
  return "";
}

// test_gain (tests/plugins) integrates x_c += g (r - f_seen) dt, so the
// force it saw at step k is r - (x_c[k] - x_c[k-1]) / (g dt).
TEST_F(RunnerTest, DelayStepsShowTheControllerAnOlderRow) {
  const std::string plugin = std::string(ORTHOLAB_TEST_PLUGIN_DIR) +
                             "/libortholab_test_good_plugin.so";
  for (int delay : {0, 1, 3}) {
    Json doc = SpringSpec();
    doc["plugins"] = {plugin};
    doc["controller"] = {{"type", "test_gain"}, {"gain_mpNs", 5e-3}};
    doc["duration"] = 0.05;
    doc["sensors"] = {{"delay_steps", delay}};
    RunOutput out = Run(doc);
    ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
    const Trace& tr = out.trace;
    const auto& xc = tr.values[tr.Column("test_gain.x_c")];
    const auto& f = tr.values[tr.Column("force")];
    const auto& r = tr.values[tr.Column("ref")];
    const double dt_s = 0.001, g = 5e-3;
    for (size_t k = 1; k < xc.size(); ++k) {
      const double seen = r[k] - (xc[k] - xc[k - 1]) / (g * dt_s);
      // Row k - 1 - delay, or the initial observation (the servo's force
      // at rest) before there is one.
      const long row = static_cast<long>(k) - 1 - delay;
      const double expected = row >= 0 ? f[row] : 0.0;
      ASSERT_NEAR(seen, expected, 1e-6 * (1.0 + std::fabs(expected)))
          << "delay " << delay << ", step " << k;
    }
  }
}

TEST_F(RunnerTest, DelayStepsAreWrittenBackWithTheirDefault) {
  Json doc = SpringSpec();
  EXPECT_EQ(ExperimentToJson(Spec(doc))["sensors"]["delay_steps"], 0);
  ExperimentSpec delayed =
      ApplyOverrides(Spec(doc), {{"sensors.delay_steps", 2}});
  EXPECT_EQ(delayed.sensors.delay_steps, 2);
  EXPECT_EQ(ExperimentToJson(delayed)["sensors"]["delay_steps"], 2);
  std::string what;
  EXPECT_EQ(InputErrorPath(
                [&] {
                  ApplyOverrides(Spec(doc), {{"sensors.delay_steps", -1}});
                },
                &what),
            "sensors.delay_steps");
}

// Holds every actuator at `value_m` from the first call: a step command.
struct HoldConfig {
  double value_m = 0.0;
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(value_m), {"m", "the command held"});
  }
};

class HoldController : public ConfiguredController<HoldConfig> {
 public:
  using ConfiguredController::ConfiguredController;
  void Reset(const PlantView& plant) override { nu_ = plant.model()->nu; }
  void Compute(const Observation&, const std::vector<double>&, double,
               double* ctrl) override {
    std::fill(ctrl, ctrl + nu_, config_.value_m);
  }

 private:
  int nu_ = 0;
};

// The spring model driven by a step command of `value_m` through an
// actuator lag of `tau_s` (0: none); on_step records what the actuator got.
RunOutput RunHeldStep(const ExperimentSpec& parsed, double value_m,
                      double tau_s, std::vector<double>* applied) {
  ExperimentSpec spec = parsed;
  spec.actuation.lag_tau_s = tau_s;
  HoldConfig config;
  config.value_m = value_m;
  spec.controller.type = "test_hold";
  spec.controller.config =
      std::make_shared<TypedControllerConfig<HoldController, HoldConfig>>(
          config);
  ModelPtr model = LoadExperimentModel(spec);
  RunLoopOptions options;
  options.on_step = [applied](const mjModel*, mjData* d, long,
                              const std::vector<std::string>&, const double*,
                              bool) { applied->push_back(d->ctrl[0]); };
  return RunExperiment(spec, model.get(), options);
}

// A step command through the lag: the actuator's input (what MuJoCo's
// actuator gets, and the trace's u column) is 1 - exp(-t/tau) of the step
// at the end of every timestep; without a lag it is the step at once.
TEST_F(RunnerTest, ActuatorLagStepResponseIsOneMinusExpOfTime) {
  Json doc = SpringSpec();
  doc["duration"] = 0.3;
  const ExperimentSpec parsed = Spec(doc);
  const double value_m = 0.01, dt_s = 0.001;
  for (double tau_s : {0.0, 0.002, 0.05}) {
    std::vector<double> applied;
    RunOutput out = RunHeldStep(parsed, value_m, tau_s, &applied);
    ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
    const auto& u = out.trace.values[out.trace.Column("u.drive")];
    ASSERT_EQ(u.size(), 300u);
    ASSERT_EQ(applied.size(), u.size());
    for (size_t k = 0; k < u.size(); ++k) {
      const double t_end_s = (k + 1) * dt_s;
      const double expected =
          tau_s > 0 ? value_m * (1.0 - std::exp(-t_end_s / tau_s)) : value_m;
      ASSERT_NEAR(u[k], expected, 1e-12) << "tau " << tau_s << ", step " << k;
      ASSERT_EQ(applied[k], u[k]) << "tau " << tau_s << ", step " << k;
    }
  }
  // The plant follows the slower input: the carriage lags the servo's
  // target by more with the longer time constant.
  std::vector<double> unused;
  const auto position_at_20_ms = [&](double tau_s) {
    const Trace tr = RunHeldStep(parsed, value_m, tau_s, &unused).trace;
    return tr.values[tr.Column("position")][20];
  };
  const double x_fast = position_at_20_ms(0.002);
  const double x_slow = position_at_20_ms(0.05);
  EXPECT_GT(x_fast, 2 * x_slow);
}

TEST_F(RunnerTest, ActuationIsWrittenOnlyWhenALagIsSet) {
  Json doc = SpringSpec();
  EXPECT_FALSE(ExperimentToJson(Spec(doc)).contains("actuation"));
  // A sweep axis or fitted field is checked against every field's value.
  EXPECT_EQ(ExperimentFieldsJson(Spec(doc))["actuation"]["lag_tau_s"], 0.0);
  EXPECT_EQ(Spec(doc).actuation.lag_tau_s, 0.0);
  doc["actuation"] = {{"lag_tau_s", 0.0}};
  EXPECT_EQ(ExperimentToJson(Spec(doc)), ExperimentToJson(Spec(SpringSpec())));
  doc["actuation"]["lag_tau_s"] = 1.5;
  const Json lagged = ExperimentToJson(Spec(doc));
  EXPECT_EQ(lagged["actuation"]["lag_tau_s"], 1.5);
  EXPECT_EQ(Spec(lagged).actuation.lag_tau_s, 1.5);
  std::string what;
  EXPECT_EQ(
      InputErrorPath(
          [&] {
            ApplyOverrides(Spec(SpringSpec()), {{"actuation.lag_tau_s", -0.1}});
          },
          &what),
      "actuation.lag_tau_s");
}

Json EventWindowsSpec() {
  Json doc = SpringSpec();
  doc["duration"] = 2.0;
  doc["reference"] = {{"type", "constant"}, {"value", 40}};
  doc["environment"] = {
      {"events", {Setting("tendon", "bone", "stiffness", 1500, 1.0)}}};
  doc["metrics"]["windows"] = {
      {{"name", "approach"}, {"t1_event", 0}},
      {{"name", "recovery"}, {"t0_event", 0}, {"from_peak", true}},
      {{"name", "late"}, {"t0_event", 0}, {"t0_s", 0.5}}};
  return doc;
}

TEST_F(RunnerTest, WindowBoundsFollowTheirEvent) {
  for (double event_s : {1.0, 0.6}) {
    ExperimentSpec spec = ApplyOverrides(
        Spec(EventWindowsSpec()), {{"environment.events.0.time_s", event_s}});
    ModelPtr model = LoadExperimentModel(spec);
    RunOutput out = RunExperiment(spec, model.get());
    ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
    const Json& w = out.metrics["windows"];
    EXPECT_NEAR(w["approach"]["t1_s"].get<double>(), event_s, 1e-9);
    EXPECT_NEAR(w["recovery"]["t0_s"].get<double>(), event_s, 1e-9);
    EXPECT_NEAR(w["late"]["t0_s"].get<double>(), event_s + 0.5, 1e-9);
    // The recovery is scored from the largest |error| after the event.
    const Trace& tr = out.trace;
    const auto& t = tr.values[tr.Column("t")];
    const auto& f = tr.values[tr.Column("force")];
    const auto& r = tr.values[tr.Column("ref")];
    double peak_e = 0.0, peak_t_s = -1.0;
    for (size_t k = 0; k < t.size(); ++k) {
      if (t[k] >= event_s - 1e-12 &&
          std::fabs(f[k] - r[k]) > std::fabs(peak_e)) {
        peak_e = f[k] - r[k];
        peak_t_s = t[k];
      }
    }
    EXPECT_DOUBLE_EQ(w["recovery"]["peak_error"].get<double>(), peak_e);
    EXPECT_DOUBLE_EQ(w["recovery"]["peak_time_s"].get<double>(), peak_t_s);
    EXPECT_FALSE(w["approach"].contains("peak_error"));
  }
}

TEST_F(RunnerTest, EventWindowsRoundTripAndCheckTheirIndex) {
  Json doc = EventWindowsSpec();
  doc["metrics"]["from_peak"] = true;
  doc["metrics"]["windows"][0]["from_peak"] = false;
  ExperimentSpec spec = Spec(doc);
  EXPECT_FALSE(spec.metrics.windows[0].config.from_peak);
  EXPECT_TRUE(spec.metrics.windows[2].config.from_peak);  // inherited
  Json resolved = ExperimentToJson(spec);
  EXPECT_EQ(ExperimentToJson(ParseExperiment(resolved, spec.file)), resolved);

  std::string what;
  Json bad = EventWindowsSpec();
  bad["metrics"]["windows"][1]["t0_event"] = 1;
  EXPECT_EQ(InputErrorPath([&] { Spec(bad); }, &what),
            "metrics.windows.1.t0_event");
  EXPECT_NE(what.find("0 to 0"), std::string::npos) << what;

  Json reversed = EventWindowsSpec();
  reversed["metrics"]["windows"][0] = {
      {"name", "before"}, {"t1_event", 0}, {"t0_s", 1.5}};
  EXPECT_EQ(InputErrorPath([&] { Spec(reversed); }, &what),
            "metrics.windows.0.t1_event");

  Json unsorted = EventWindowsSpec();
  unsorted["environment"]["events"].push_back(
      Setting("tendon", "bone", "stiffness", 900, 0.2));
  EXPECT_EQ(InputErrorPath([&] { Spec(unsorted); }, &what),
            "metrics.windows.0.t1_event");
  EXPECT_NE(what.find("time order"), std::string::npos) << what;
}

TEST_F(RunnerTest, StepCountBeyondTheLimitIsAnInputError) {
  // 1e20 s used to wrap to one step and end "error"; near 1e18 steps the
  // trace's reserve threw.
  for (double duration : {1e20, 1e15, 1e7 + 1}) {
    Json doc = SpringSpec();
    doc["duration"] = duration;
    std::string what;
    EXPECT_EQ(InputErrorPath([&] { Run(doc); }, &what), "duration");
    EXPECT_NE(what.find("at most 1e+10 steps are allowed"), std::string::npos)
        << what;
    EXPECT_NE(what.find("timestep 0.001 s"), std::string::npos) << what;
  }
  ExperimentSpec spec = Spec(SpringSpec());
  ModelPtr model = LoadExperimentModel(spec);
  std::string what;
  for (double bad : {std::nan(""), HUGE_VAL, -1.0, 0.0}) {
    ExperimentSpec s = spec;
    s.duration_s = bad;
    EXPECT_EQ(InputErrorPath([&] { RunExperiment(s, model.get()); }, &what),
              "duration")
        << bad;
    s = spec;
    s.timestep_s = bad;
    EXPECT_EQ(InputErrorPath([&] { RunExperiment(s, model.get()); }, &what),
              "timestep")
        << bad;
  }
  // The model's own timestep is checked as well.
  model->opt.timestep = 0;
  EXPECT_EQ(InputErrorPath([&] { RunExperiment(spec, model.get()); }, &what),
            "timestep");
  EXPECT_EQ(what, "expected a timestep > 0 s, got 0 (the model's)");
}

TEST_F(RunnerTest, FarTimesInEventsAndPeriodsAreHandled) {
  Json doc = SpringSpec();
  doc["duration"] = 0.01;
  doc["environment"] = {
      {"events", {Setting("joint", "x", "qpos", 0.05, 1e300)}}};
  RunOutput out = Run(doc);
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  EXPECT_EQ(out.steps, 10);
  EXPECT_EQ(out.trace.values[0].size(), 10u);
  for (double x : out.trace.values[out.trace.Column("position")])
    EXPECT_LT(std::fabs(x), 0.01);  // never applied
  doc = SpringSpec();
  doc["controller"]["period_s"] = 1e300;
  std::string what;
  EXPECT_EQ(InputErrorPath([&] { Run(doc); }, &what), "controller.period_s");
  EXPECT_NE(what.find("expected at most 1e+10 timesteps"), std::string::npos)
      << what;
}

TEST_F(RunnerTest, BodyMassChangesTheRun) {
  // The carriage is a "simple" body: MuJoCo takes its mass matrix from
  // dof_M0, which only mj_setConst recomputes.
  dir_.Write("spring.xml", kSpringXml);
  Json doc = SpringSpec();
  doc["duration"] = 0.2;
  RunOutput plain = Run(doc);
  ASSERT_EQ(plain.status, RunStatus::kOk);
  const int pos = plain.trace.Column("position");
  doc["environment"] = {
      {"initial", {Setting("body", "carriage", "mass", 1.0)}}};  // as compiled
  RunOutput same = Run(doc);
  EXPECT_EQ(same.trace.values, plain.trace.values);
  doc["environment"] = {
      {"initial", {Setting("body", "carriage", "mass", 50.0)}}};
  RunOutput heavy = Run(doc);
  ASSERT_EQ(heavy.status, RunStatus::kOk) << heavy.message;
  // Under the same servo a heavier carriage moves off more slowly.
  EXPECT_LT(std::fabs(heavy.trace.values[pos][20]),
            0.5 * std::fabs(plain.trace.values[pos][20]));

  // Mid-run: the rows up to the event are the plain run's, the state is not
  // reset at it, and after it the motion differs.
  doc["environment"] = {
      {"events", {Setting("body", "carriage", "mass", 50.0, 0.1)}}};
  RunOutput late = Run(doc);
  ASSERT_EQ(late.status, RunStatus::kOk) << late.message;
  for (size_t c = 0; c < late.trace.columns.size(); ++c) {
    for (size_t k = 0; k <= 100; ++k) {
      ASSERT_EQ(late.trace.values[c][k], plain.trace.values[c][k])
          << late.trace.columns[c] << " row " << k;
    }
  }
  EXPECT_NE(late.trace.values[pos][105], plain.trace.values[pos][105]);
}

// Collects what a TraceSink receives.
class CollectingSink : public TraceSink {
 public:
  void Begin(const std::vector<std::string>& columns) override {
    columns_ = columns;
  }
  void Row(const double* row) override {
    rows_.emplace_back(row, row + columns_.size());
  }
  std::vector<std::string> columns_;
  std::vector<std::vector<double>> rows_;
};

TEST_F(RunnerTest, WithoutKeepTraceTheSinkGetsTheRowsAndMetricsAreTheSame) {
  Json doc = SpringSpec();
  doc["metrics"]["windows"] = {{{"name", "late"}, {"t0_s", 0.5}},
                               {{"name", "never"}, {"t0_s", 0.9995}}};
  doc["metrics"]["stats"] = {
      {{"name", "mean_f"}, {"stat", "mean"}, {"signal", "force"}},
      {{"name", "lag"},
       {"stat", "reversal_lag"},
       {"signal", "force"},
       {"reference", "ref"}}};
  ExperimentSpec spec = Spec(doc);
  ModelPtr model = LoadExperimentModel(spec);
  RunOutput kept = RunExperiment(spec, model.get());
  ASSERT_EQ(kept.status, RunStatus::kOk) << kept.message;
  // The metrics scored as the run goes are those of the whole trace.
  EXPECT_EQ(kept.metrics.dump(), ScoreTrace(spec, kept.trace).dump());
  EXPECT_TRUE(kept.metrics["windows"]["never"].contains("error"));
  EXPECT_TRUE(kept.metrics["lag"].is_null());

  CollectingSink sink;
  RunLoopOptions options;
  options.keep_trace = false;
  options.trace_sink = &sink;
  options.metrics_memory_bytes = 256;  // through the spill file
  RunOutput lean = RunExperiment(spec, model.get(), options);
  EXPECT_EQ(lean.status, RunStatus::kOk);
  EXPECT_EQ(lean.metrics.dump(), kept.metrics.dump());
  EXPECT_EQ(lean.trace.columns, kept.trace.columns);
  EXPECT_TRUE(lean.trace.values.empty());
  EXPECT_EQ(lean.trace.rows(), 0u);
  EXPECT_EQ(sink.columns_, kept.trace.columns);
  ASSERT_EQ(sink.rows_.size(), kept.trace.rows());
  for (size_t r = 0; r < sink.rows_.size(); ++r) {
    for (size_t c = 0; c < sink.columns_.size(); ++c) {
      ASSERT_EQ(sink.rows_[r][c], kept.trace.values[c][r]);
    }
  }
}

TEST_F(RunnerTest, AFailedRunIsScoredTheSameWithoutTheTrace) {
  Json doc = SpringSpec();
  doc["safety"] = {{"limits", {{{"signal", "force"}, {"max_abs", 15.0}}}}};
  doc["metrics"]["windows"] = {{{"name", "late"}, {"t0_s", 0.5}}};
  ExperimentSpec spec = Spec(doc);
  ModelPtr model = LoadExperimentModel(spec);
  RunOutput kept = RunExperiment(spec, model.get());
  ASSERT_EQ(kept.status, RunStatus::kSafetyLimit);
  ASSERT_GT(kept.trace.rows(), 10u);
  EXPECT_TRUE(kept.metrics["windows"]["late"].contains("error"));
  RunLoopOptions options;
  options.keep_trace = false;
  options.metrics_memory_bytes = 64;
  RunOutput lean = RunExperiment(spec, model.get(), options);
  EXPECT_EQ(lean.status, kept.status);
  EXPECT_EQ(lean.message, kept.message);
  EXPECT_EQ(lean.metrics.dump(), kept.metrics.dump());
  EXPECT_EQ(kept.metrics.dump(), ScoreTrace(spec, kept.trace).dump());
}

TEST_F(RunnerTest, AggregatesAndEffortEqualTheirSignalsCombined) {
  Json doc = SpringSpec();
  doc["metrics"]["stats"] = Json::parse(R"([
    {"name": "e_force", "stat": "max_abs_error", "signal": "force",
     "reference": "ref"},
    {"name": "e_pos", "stat": "max_abs_error", "signal": "position",
     "reference": "ref"},
    {"name": "e_max", "stat": "max_abs_error", "over": "max",
     "signals": ["force", "position"], "references": ["ref", "ref"]},
    {"name": "e_sum", "stat": "max_abs_error", "over": "sum",
     "signals": ["force", "position"], "references": ["ref", "ref"]},
    {"name": "e_mean", "stat": "max_abs_error", "over": "mean",
     "signals": ["force", "position"], "references": ["ref", "ref"]},
    {"name": "du_rms", "stat": "rms_increment", "signal": "u.drive"},
    {"name": "u_rms", "stat": "rms", "signal": "u.drive"},
    {"name": "energy", "stat": "energy", "signal": "force",
     "velocity": "position"},
    {"name": "late_max", "stat": "max", "over": "max", "t0_s": 0.9995,
     "signals": ["force"]}
  ])");
  ExperimentSpec spec = Spec(doc);
  ModelPtr model = LoadExperimentModel(spec);
  RunOutput kept = RunExperiment(spec, model.get());
  ASSERT_EQ(kept.status, RunStatus::kOk) << kept.message;
  const Json& m = kept.metrics;
  const double a = m["e_force"], b = m["e_pos"];
  EXPECT_EQ(m["e_max"], std::max(a, b));
  EXPECT_EQ(m["e_sum"], a + b);
  EXPECT_EQ(m["e_mean"], (a + b) / 2);
  // By hand from the trace: the increment of the control and the energy.
  const auto& t = kept.trace.values[0];
  const auto& u = kept.trace.values[kept.trace.Column("u.drive")];
  const auto& f = kept.trace.values[kept.trace.Column("force")];
  const auto& x = kept.trace.values[kept.trace.Column("position")];
  double du2 = 0, work = 0;
  for (size_t i = 1; i < t.size(); ++i) {
    du2 += (u[i] - u[i - 1]) * (u[i] - u[i - 1]);
    work += 0.5 * (std::fabs(f[i] * x[i]) + std::fabs(f[i - 1] * x[i - 1])) *
            (t[i] - t[i - 1]);
  }
  EXPECT_NEAR(m["du_rms"].get<double>(), std::sqrt(du2 / (t.size() - 1)),
              1e-12 * std::sqrt(du2));
  EXPECT_GT(m["du_rms"].get<double>(), 0.0);
  EXPECT_NEAR(m["energy"].get<double>(), work, 1e-12 * work);
  EXPECT_GT(m["u_rms"].get<double>(), 0.0);
  // An aggregate whose window the run never reached is null.
  EXPECT_TRUE(m["late_max"].is_null());
  // Scored as the run goes = the whole trace; through the spill file too.
  EXPECT_EQ(m.dump(), ScoreTrace(spec, kept.trace).dump());
  RunLoopOptions options;
  options.keep_trace = false;
  options.metrics_memory_bytes = 64;
  EXPECT_EQ(RunExperiment(spec, model.get(), options).metrics.dump(), m.dump());
}

TEST_F(RunnerTest, RunsOnReusedPlantsAreTheFreshRunsBitForBit) {
  // One cache across runs that change their model (a mass, an event, a
  // timestep), diverge, use another model of the same sizes, or are plain:
  // each is its run on a new plant, so no run leaves anything (model or
  // state) to the next.
  std::string stiff = kSpringXml;
  const std::string from = "stiffness=\"800\"";
  stiff.replace(stiff.find(from), from.size(), "stiffness=\"3000\"");
  dir_.Write("stiff.xml", stiff);
  Json plain = SpringSpec();
  plain["duration"] = 0.05;
  Json changed = plain;
  changed["environment"] = {
      {"initial", {Setting("body", "carriage", "mass", 50.0)}},
      {"events",
       {Setting("tendon", "bone", "stiffness", 1500, 0.01),
        Setting("joint", "x", "qpos", 0.05, 0.02)}}};
  Json fine = plain;
  fine["timestep"] = 0.0005;
  Json unstable = SpringSpec();
  unstable["timestep"] = 0.05;  // diverges (UnstableStepEndsDiverged)
  Json other = plain;
  other["model"] = "stiff.xml";
  PlantCache plants;
  RunLoopOptions reuse;
  reuse.plants = &plants;
  int k = 0;
  for (const Json& doc :
       {changed, plain, unstable, plain, fine, plain, other, plain, changed}) {
    SCOPED_TRACE("run " + std::to_string(k++));
    const ExperimentSpec spec = Spec(doc);
    const ModelPtr model = LoadExperimentModel(spec);
    const RunOutput fresh = RunExperiment(spec, model.get());
    const RunOutput reused = RunExperiment(spec, model.get(), reuse);
    EXPECT_EQ(reused.status, fresh.status);
    EXPECT_EQ(reused.message, fresh.message);
    EXPECT_EQ(reused.steps, fresh.steps);
    EXPECT_EQ(reused.trace.columns, fresh.trace.columns);
    EXPECT_EQ(reused.trace.values, fresh.trace.values);
    EXPECT_EQ(DumpJson(ResultJson(spec, reused)),
              DumpJson(ResultJson(spec, fresh)));
  }
  EXPECT_EQ(plants.size(), 1u);  // one pair for every run
  // The runs differ from each other: the test would see a leak.
  const ExperimentSpec a = Spec(plain), b = Spec(other);
  EXPECT_NE(RunExperiment(a, LoadExperimentModel(a).get()).trace.values,
            RunExperiment(b, LoadExperimentModel(b).get()).trace.values);
}

TEST_F(RunnerTest, AnAggregateOfAMissingColumnNamesItsEntry) {
  Json doc = SpringSpec();
  doc["metrics"]["stats"] = Json::parse(R"([
    {"name": "e", "stat": "rms_error", "over": "max",
     "signals": ["force", "nope"], "references": ["ref", "ref"]}])");
  EXPECT_EQ(ErrorOf([&] { Run(doc); }).path(), "metrics.stats.0.signals.1");
}

// Resident memory of this process now, from /proc/self/statm.
long ResidentBytes() {
  long pages_total = 0, pages_resident = 0;
  FILE* f = std::fopen("/proc/self/statm", "r");
  if (f == nullptr) return -1;
  if (std::fscanf(f, "%ld %ld", &pages_total, &pages_resident) != 2)
    pages_resident = -1;
  std::fclose(f);
  return pages_resident * sysconf(_SC_PAGESIZE);
}

TEST_F(RunnerTest, WithoutKeepTraceMemoryDoesNotGrowWithDuration) {
  // 2e6 steps: keeping the 9 columns would take 144 MB; the metrics'
  // second-pass values (16 bytes a row) go to the spill file past 4 MB.
  Json doc = SpringSpec();
  doc["duration"] = 2000.0;
  ExperimentSpec spec = Spec(doc);
  ModelPtr model = LoadExperimentModel(spec);
  RunLoopOptions options;
  options.keep_trace = false;
  long early = 0, peak = 0;
  options.on_step = [&](const mjModel*, mjData*, long k,
                        const std::vector<std::string>&, const double*, bool) {
    if (k % 100000 != 0) return;
    const long rss = ResidentBytes();
    if (k == 500000) early = rss;
    peak = std::max(peak, rss);
  };
  RunOutput out = RunExperiment(spec, model.get(), options);
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  EXPECT_EQ(out.steps, 2000000);
  ASSERT_GT(early, 0);
  EXPECT_LT(peak - early, 4L << 20) << "early " << early << " peak " << peak;
}

}  // namespace
}  // namespace ortholab
