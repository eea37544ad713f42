// The run loop's stages one by one (experiment/runner.h): the schedule, the
// bound environment, the trace layout and its checks, the sensor delay, the
// control, the row, the health checks and the safety limits.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "controllers/impedance.h"
#include "core/error.h"
#include "core/text.h"
#include "experiment/runner.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::SpringSpec;
using testing::WhatOf;

using testing::TempDir;

Json JointQpos(double time_s, double value) {
  return {{"time_s", time_s},
          {"element", "joint"},
          {"name", "x"},
          {"field", "qpos"},
          {"value", value}};
}

// The path of the InputError `f` throws ("" and a failure when none).
std::string ErrorPath(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.path();
  }
  ADD_FAILURE() << "expected an InputError";
  return "";
}

class RunStagesTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_.Write("spring.xml", kSpringExampleMjcf); }
  ExperimentSpec Spec(const Json& doc) {
    return ParseExperiment(doc, dir_.File("spec.json"));
  }
  TempDir dir_;
};

TEST_F(RunStagesTest, ScheduleCountsStepsAndPeriodsInTimesteps) {
  Json doc = SpringSpec();
  doc["controller"]["period_s"] = 0.005;
  doc["logging"] = {{"period_s", 0.01}};
  const RunSchedule s = ScheduleRun(Spec(doc), 0.001);
  EXPECT_EQ(s.dt_s, 0.001);
  EXPECT_EQ(s.n_steps, 1000);
  EXPECT_EQ(s.control_every, 5);
  EXPECT_EQ(s.log_every, 10);

  doc = SpringSpec();
  doc["duration"] = 0.0015;  // a step and a half: rounded up
  EXPECT_EQ(ScheduleRun(Spec(doc), 0.001).n_steps, 2);
  EXPECT_EQ(ScheduleRun(Spec(doc), 0.001).control_every, 1);

  doc = SpringSpec();
  doc["controller"]["period_s"] = 0.0015;
  const ExperimentSpec odd = Spec(doc);
  EXPECT_EQ(ErrorPath([&] { ScheduleRun(odd, 0.001); }), "controller.period_s");
  const ExperimentSpec plain = Spec(SpringSpec());
  EXPECT_EQ(ErrorPath([&] { ScheduleRun(plain, 0.0); }), "timestep");
}

TEST_F(RunStagesTest, EnvironmentAppliesInitialValuesAndEventsWhenDue) {
  Json doc = SpringSpec();
  doc["duration"] = 0.05;
  // 0.0105 s is due at step 11 (the first at or after it), 0.02 s at step
  // 20, 0.5 s is past the run's end (50 steps) and never due.
  doc["environment"] = {
      {"initial",
       {{{"element", "joint"},
         {"name", "x"},
         {"field", "qpos"},
         {"value", 0.01}}}},
      {"events",
       {JointQpos(0.02, 0.07), JointQpos(0.0105, 0.05), JointQpos(0.5, 0.3)}}};
  const ExperimentSpec spec = Spec(doc);
  ModelPtr base = LoadExperimentModel(spec);
  Plant plant(base.get());
  mjModel* m = plant.model();
  mjData* d = plant.data();
  const RunSchedule schedule = ScheduleRun(spec, m->opt.timestep);
  RunEnvironment env = BindEnvironment(spec, schedule, m, d);
  EXPECT_DOUBLE_EQ(d->qpos[0], 0.01);
  EXPECT_FALSE(env.hand.has_value());
  // The spec holds its events sorted by time.
  ASSERT_EQ(env.events.size(), 3u);
  EXPECT_EQ(env.events[0].first, 11);
  EXPECT_EQ(env.events[1].first, 20);
  EXPECT_EQ(env.events[2].first, 50);

  env.ApplyDue(10);  // none is due yet
  EXPECT_DOUBLE_EQ(d->qpos[0], 0.01);
  EXPECT_EQ(env.next_event, 0u);
  env.ApplyDue(20);  // both due, in order: the later one's value stays
  EXPECT_DOUBLE_EQ(d->qpos[0], 0.07);
  EXPECT_EQ(env.next_event, 2u);
  d->qpos[0] = 0.0;
  env.ApplyDue(49);  // applied events are not applied again
  EXPECT_DOUBLE_EQ(d->qpos[0], 0.0);
  EXPECT_EQ(env.next_event, 2u);
}

// spring.xml with keyframes "home" (x = 0.02 m, moving at 0.1 m/s) and
// "far".
std::string SpringWithKeyframes() {
  std::string xml = kSpringExampleMjcf;
  xml.insert(xml.rfind("</mujoco>"),
             "<keyframe><key name=\"home\" qpos=\"0.02\" qvel=\"0.1\"/>"
             "<key name=\"far\" qpos=\"0.05\" time=\"3\"/></keyframe>\n");
  return xml;
}

TEST_F(RunStagesTest, StartFromAKeyframeThenTheInitialSettings) {
  dir_.Write("spring.xml", SpringWithKeyframes());
  Json doc = SpringSpec();
  doc["start"] = {{"keyframe", "home"}};
  ExperimentSpec spec = Spec(doc);
  ModelPtr base = LoadExperimentModel(spec);
  Plant plant(base.get());
  mjModel* m = plant.model();
  mjData* d = plant.data();
  const RunSchedule schedule = ScheduleRun(spec, m->opt.timestep);
  BindEnvironment(spec, schedule, m, d);
  EXPECT_EQ(d->qpos[0], 0.02);
  EXPECT_EQ(d->qvel[0], 0.1);
  // The keyframe's time is not the run's clock.
  doc["start"]["keyframe"] = "far";
  doc["environment"] = {{"initial",
                         {{{"element", "joint"},
                           {"name", "x"},
                           {"field", "qvel"},
                           {"value", -0.2}}}}};
  spec = Spec(doc);
  BindEnvironment(spec, schedule, m, d);
  EXPECT_EQ(d->qpos[0], 0.05);
  EXPECT_EQ(d->qvel[0], -0.2);
  EXPECT_EQ(d->time, 0.0);

  doc["start"]["keyframe"] = "hom";
  spec = Spec(doc);
  const InputError e =
      testing::ErrorOf([&] { BindEnvironment(spec, schedule, m, d); });
  EXPECT_EQ(e.path(), "start.keyframe");
  EXPECT_NE(e.message().find("no keyframe 'hom'"), std::string::npos)
      << e.what();
  EXPECT_NE(e.message().find("'home', 'far'"), std::string::npos) << e.what();
  // A model without keyframes says so.
  dir_.Write("spring.xml", kSpringExampleMjcf);
  ModelPtr plain = LoadExperimentModel(spec);
  Plant plain_plant(plain.get());
  EXPECT_NE(WhatOf([&] {
              BindEnvironment(spec, schedule, plain_plant.model(),
                              plain_plant.data());
            }).find("it has none"),
            std::string::npos);
}

TEST_F(RunStagesTest, TraceLayoutPutsEachPartAfterTheLast) {
  ExperimentSpec spec = Spec(SpringSpec());
  ModelPtr base = LoadExperimentModel(spec);
  Plant plant(base.get());
  TraceLayout one = LayOutTrace(spec, plant, {"a", "b"});
  EXPECT_EQ(one.columns, (std::vector<std::string>{
                             "t", "ref", "force", "position", "u.drive",
                             "impedance.a", "impedance.b"}));
  EXPECT_EQ(one.n_ref, 1u);
  EXPECT_EQ(one.sensor_col, 2u);
  EXPECT_EQ(one.ctrl_col, 4u);
  EXPECT_EQ(one.signal_col, 5u);

  spec.reference.push_back(spec.reference[0]);
  TraceLayout two = LayOutTrace(spec, plant, {});
  EXPECT_EQ(two.columns,
            (std::vector<std::string>{"t", "ref_0", "ref_1", "force",
                                      "position", "u.drive"}));
  EXPECT_EQ(two.sensor_col, 3u);
  EXPECT_EQ(two.signal_col, two.columns.size());
}

TEST_F(RunStagesTest, ValidateColumnsNamesTheSpecPathOfAMissingColumn) {
  Json doc = SpringSpec();
  doc["safety"] = {{"limits",
                    {{{"signal", "position"}, {"max_abs", 1.0}},
                     {{"signal", "force"}, {"max", 100.0}}}}};
  const std::vector<std::string> columns = {"t", "ref", "force", "position"};
  ExperimentSpec spec = Spec(doc);
  ModelPtr base = LoadExperimentModel(spec);
  Plant plant(base.get());
  EXPECT_EQ(ValidateColumns(spec, columns, plant), (std::vector<int>{3, 2}));

  doc["safety"]["limits"][1]["signal"] = "speed";
  spec = Spec(doc);
  EXPECT_EQ(ErrorPath([&] { ValidateColumns(spec, columns, plant); }),
            "safety.limits.1.signal");
  doc = SpringSpec();
  doc["metrics"]["reference"] = "target";
  spec = Spec(doc);
  EXPECT_EQ(ErrorPath([&] { ValidateColumns(spec, columns, plant); }),
            "metrics.reference");
  doc = SpringSpec();
  doc["metrics"]["t0_s"] = 1.0;  // the run's end
  spec = Spec(doc);
  EXPECT_EQ(ErrorPath([&] { ValidateColumns(spec, columns, plant); }),
            "metrics.t0_s");
}

TEST(SensorDelayTest, TheControllerSeesTheRowDStepsOlder) {
  const std::vector<double> initial = {1.0, 2.0};
  SensorDelay delay(2, initial);
  std::vector<double> latest = initial;
  for (long k = 0; k < 6; ++k) {
    // Row k - 1 is the latest; with D = 2 step k sees row k - 3.
    const double* seen = delay.Measured(k, latest.data());
    const double expected = k < 3 ? 1.0 : 10.0 * (k - 3);
    EXPECT_EQ(seen[0], expected) << "step " << k;
    EXPECT_EQ(seen[1], k < 3 ? 2.0 : expected + 1.0) << "step " << k;
    latest = {10.0 * k, 10.0 * k + 1.0};  // row k
    delay.Push(k, latest.data());
  }
  SensorDelay none(0, initial);
  none.Push(0, latest.data());
  EXPECT_EQ(none.Measured(1, latest.data()), latest.data());
}

// Writes `u` to its controls, then throws when asked to.
class FixedController : public Controller {
 public:
  FixedController(double u, bool fail, std::string what = "boom")
      : u_(u), fail_(fail), what_(std::move(what)) {}
  void Reset(const PlantView&) override {}
  void Compute(const Observation&, const std::vector<double>&, double,
               double* ctrl) override {
    ctrl[0] = u_;
    if (fail_) throw std::runtime_error(what_);
  }
  std::vector<std::string> signal_names() const override { return {"u2"}; }
  void Signals(double* out) const override { out[0] = 2 * u_; }

 private:
  double u_;
  bool fail_;
  std::string what_;
};

TEST_F(RunStagesTest, ControlCopiesTheControlsAndReportsAThrowAsAnError) {
  ModelPtr base = LoadExperimentModel(Spec(SpringSpec()));
  Plant plant(base.get());
  mjData* d = plant.data();
  std::vector<double> ctrl(1, 0.0);
  const double channels[2] = {0.0, 0.0};
  const Observation measured{0.25, channels, 2, plant.model(), d};

  FixedController ok(3.0, false);
  EXPECT_FALSE(ComputeControl(ok, measured, {40.0}, 0.001, &ctrl, d));
  EXPECT_EQ(ctrl[0], 3.0);
  EXPECT_EQ(d->ctrl[0], 3.0);

  FixedController fails(5.0, true);
  const std::optional<StepFailure> f =
      ComputeControl(fails, measured, {40.0}, 0.001, &ctrl, d);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->status, RunStatus::kError);
  EXPECT_EQ(f->message, "controller failed at t = 0.25 s: boom");
  EXPECT_EQ(d->ctrl[0], 5.0);  // what it wrote before it threw

  // Its text reaches the result and stderr as one bounded line: control
  // characters escaped, bytes that are not UTF-8 too, cut past
  // kForeignMessageBytes.
  FixedController hostile(1.0, true,
                          "line\nnext\x1b[2J\r\xff" + std::string(5000, 'x'));
  const std::optional<StepFailure> h =
      ComputeControl(hostile, measured, {40.0}, 0.001, &ctrl, d);
  ASSERT_TRUE(h);
  const std::string prefix = "controller failed at t = 0.25 s: ";
  EXPECT_EQ(h->message.substr(0, prefix.size() + 27),
            prefix + "line\\nnext\\x1b[2J\\r\\xffxxxx");
  EXPECT_EQ(h->message.find_first_of("\n\r\x1b"), std::string::npos);
  EXPECT_LE(h->message.size(), prefix.size() + kForeignMessageBytes + 30);
  EXPECT_NE(h->message.find("... (5015 bytes)"), std::string::npos)
      << h->message;
}

TEST_F(RunStagesTest, RecordRowFillsEachPartInLayoutOrder) {
  ExperimentSpec spec = Spec(SpringSpec());
  ModelPtr base = LoadExperimentModel(spec);
  Plant plant(base.get());
  FixedController controller(1.5, false);
  const TraceLayout layout =
      LayOutTrace(spec, plant, controller.signal_names());
  std::vector<double> row(layout.columns.size(), -1.0);
  const double obs[2] = {7.0, 8.0};
  RecordRow(layout, 0.5, {40.0}, obs, {1.5}, controller, row.data());
  EXPECT_EQ(row, (std::vector<double>{0.5, 40.0, 7.0, 8.0, 1.5, 3.0}));
}

TEST_F(RunStagesTest, HealthCountsMuJoCoWarningsSinceItStartedAndNonFinite) {
  ModelPtr base = LoadExperimentModel(Spec(SpringSpec()));
  Plant plant(base.get());
  mjModel* m = plant.model();
  mjData* d = plant.data();
  const std::vector<std::string> columns = {"t", "force"};
  std::vector<double> row = {0.5, 1.0};
  d->warning[mjWARN_BADQACC].number = 2;  // before the run: not this run's
  const HealthCheck health(d);
  EXPECT_FALSE(health.Check(m, d, columns, row.data(), 0.5));

  row[1] = std::numeric_limits<double>::infinity();
  std::optional<StepFailure> f = health.Check(m, d, columns, row.data(), 0.5);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->status, RunStatus::kDiverged);
  EXPECT_EQ(f->message, "non-finite force at t = 0.5 s");

  row[1] = 1.0;
  d->qpos[0] = std::nan("");
  f = health.Check(m, d, columns, row.data(), 0.5);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->message, "non-finite qpos[0] at t = 0.5 s");

  // MuJoCo's own check comes first.
  d->warning[mjWARN_BADQACC].number = 3;
  d->warning[mjWARN_BADQACC].lastinfo = 0;
  f = health.Check(m, d, columns, row.data(), 0.75);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->status, RunStatus::kDiverged);
  EXPECT_EQ(f->message, "MuJoCo reported a bad qacc (dof 0) at t = 0.75 s");
}

TEST(CheckLimitsTest, TheFirstLimitBrokenEndsTheRun) {
  std::vector<SignalLimit> limits(3);
  limits[0].signal = "force";
  limits[0].min = -10.0;
  limits[0].max = 50.0;
  limits[1].signal = "position";
  limits[1].max_abs = 0.1;
  limits[2].signal = "force";
  limits[2].max_abs = 45.0;
  const std::vector<int> cols = {1, 2, 1};
  std::vector<double> row = {1.0, 44.0, -0.1};
  EXPECT_FALSE(CheckLimits(limits, cols, row.data(), 1.0));  // all on a bound

  row[1] = 46.0;
  std::optional<StepFailure> f = CheckLimits(limits, cols, row.data(), 1.0);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->status, RunStatus::kSafetyLimit);
  EXPECT_EQ(f->message, "force = 46 outside its limit at t = 1 s");

  row[2] = 0.2;  // the position limit comes before the second force limit
  f = CheckLimits(limits, cols, row.data(), 1.0);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->message, "position = 0.2 outside its limit at t = 1 s");

  row[1] = -11.0;
  f = CheckLimits(limits, cols, row.data(), 1.0);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->message, "force = -11 outside its limit at t = 1 s");
}

}  // namespace
}  // namespace ortholab
