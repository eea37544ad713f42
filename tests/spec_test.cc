// Load-time checks of the experiment spec: a scored reference that never
// leaves the baseline is bad input naming the field, before any run.
#include "experiment/spec.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "controllers/impedance.h"
#include "core/error.h"
#include "experiment/spec_fields.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::TempDir;

class SpecTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_.Write("spring.xml", kSpringExampleMjcf); }
  static Json Base() {
    return Json::parse(R"({
      "name": "spring",
      "model": "spring.xml",
      "duration": 2.0,
      "controller": {"type": "impedance"},
      "reference": {"type": "step", "final": 40, "start_s": 0.5},
      "metrics": {"signal": "force", "reference": "ref"}
    })");
  }
  ExperimentSpec Parse(const Json& doc) {
    return ParseExperiment(doc, dir_.File("spec.json"));
  }
  // The path of the InputError parsing `doc` throws ("" if none).
  std::string ErrorPath(const Json& doc, std::string* message = nullptr) {
    try {
      Parse(doc);
    } catch (const InputError& e) {
      if (message != nullptr) *message = e.message();
      return e.path();
    }
    return "";
  }
  TempDir dir_;
};

TEST_F(SpecTest, ReferenceAtTheBaselineIsAnInputError) {
  Json doc = Base();
  doc["reference"] = {{"type", "constant"}, {"value", 0.0}};
  std::string message;
  EXPECT_EQ(ErrorPath(doc, &message), "metrics.reference");
  EXPECT_NE(message.find("stays at the baseline 0 from t = 0 to 2 s"),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("set metrics.scale"), std::string::npos) << message;

  // A constant number as the reference, equal to a non-zero baseline.
  doc = Base();
  doc["metrics"]["reference"] = 3.0;
  doc["metrics"]["baseline"] = 3.0;
  EXPECT_EQ(ErrorPath(doc), "metrics.reference");

  // Flat shapes of every kind.
  for (const char* flat :
       {R"({"type": "step", "initial": 0, "final": 0})",
        R"({"type": "ramp", "slope_per_s": 0})",
        R"({"type": "sine", "amplitude": 0, "frequency_hz": 1})",
        R"({"type": "piecewise_linear", "points": [[0, 0], [5, 0]]})",
        R"({"type": "step", "final": 40, "start_s": 3.0})"}) {
    doc = Base();
    doc["reference"] = Json::parse(flat);
    EXPECT_EQ(ErrorPath(doc), "metrics.reference") << flat;
  }
}

TEST_F(SpecTest, ReferenceThatMovesOrAScaleIsFine) {
  EXPECT_EQ(ErrorPath(Base()), "");
  for (
      const char* moving :
      {R"({"type": "constant", "value": 40})",
       R"({"type": "ramp", "slope_per_s": 1, "start_s": 1.5})",
       R"({"type": "sine", "amplitude": 1, "frequency_hz": 0.1})",
       R"({"type": "piecewise_linear", "points": [[0, 0], [1, 0], [1.5, 2]]})"}) {
    Json doc = Base();
    doc["reference"] = Json::parse(moving);
    EXPECT_EQ(ErrorPath(doc), "") << moving;
  }
  // The rest value of the signal is not 0: the same reference moves from it.
  Json doc = Base();
  doc["reference"] = {{"type", "constant"}, {"value", 0.0}};
  doc["metrics"]["baseline"] = 5.0;
  EXPECT_EQ(ErrorPath(doc), "");
  // An explicit scale defines the percentages (paper B's drag runs score
  // the hand force against 0 with scale 1).
  doc = Base();
  doc["metrics"]["reference"] = 0.0;
  doc["metrics"]["scale"] = 1.0;
  EXPECT_EQ(ErrorPath(doc), "");
  // A reference column that is not one of the spec's signals is not judged.
  doc = Base();
  doc["metrics"]["reference"] = "position";
  EXPECT_EQ(ErrorPath(doc), "");
}

TEST_F(SpecTest, WindowsAreCheckedOverTheirOwnRange) {
  Json doc = Base();  // the step comes at 0.5 s
  doc["metrics"]["windows"] = {{{"name", "after"}, {"t0_s", 0.5}},
                               {{"name", "before"}, {"t1_s", 0.4}}};
  std::string message;
  EXPECT_EQ(ErrorPath(doc, &message), "metrics.windows.1.reference");
  EXPECT_NE(message.find("from t = 0 to 0.4 s"), std::string::npos) << message;
  doc["metrics"]["windows"][1]["scale"] = 40.0;
  EXPECT_EQ(ErrorPath(doc), "");
}

// --set (and so sweeps and tune, which set paths the same way) reaches a
// field the file leaves at its default: the field list knows it.
TEST(SpecOverrideTest, SetReachesAFieldTheFileLeavesAtItsDefault) {
  const std::string file = "experiments/paper_b/tracking_pid.json";
  ExperimentSpec base = LoadExperiment(file);
  EXPECT_EQ(base.controller.ConfigJson()["model"], "");
  EXPECT_FALSE(base.document["controller"].contains("model"));
  ExperimentSpec set =
      LoadExperiment(file, {"controller.model=mjcf/xmate_er3pro.xml"});
  EXPECT_EQ(set.controller.ConfigJson()["model"], "mjcf/xmate_er3pro.xml");
  ExperimentSpec delayed = LoadExperiment(file, {"sensors.delay_steps=3"});
  EXPECT_EQ(delayed.sensors.delay_steps, 3);
}

// A path that names no field is bad input naming the --set, the path and
// the keys allowed there.
TEST(SpecOverrideTest, SetOfAnUnknownFieldNamesTheSetAndTheAllowedKeys) {
  const std::string file = "experiments/paper_b/tracking_pid.json";
  try {
    LoadExperiment(file, {"sensors.delay_stepz=3"});
    FAIL() << "accepted an unknown field";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "--set sensors.delay_stepz=3");
    EXPECT_EQ(e.path(), "sensors.delay_stepz");
    EXPECT_NE(e.message().find("delay_steps"), std::string::npos)
        << e.message();
  }
}

// The resolved spec writes every field, defaults too, with its schema.
TEST(SpecSchemaTest, ResolvedSpecWritesEveryDefaultAndTheSchemaVersion) {
  const Json j =
      ExperimentToJson(LoadExperiment("experiments/paper_b/tracking_pid.json"));
  EXPECT_EQ(j["schema_version"], kSpecSchemaVersion);
  EXPECT_EQ(j["plugins"], Json::array());
  EXPECT_EQ(j["sensors"]["delay_steps"], 0);
  EXPECT_TRUE(j["metrics"].contains("t0_event"));
  EXPECT_TRUE(j["metrics"].contains("from_peak"));
  // Read back, it writes the same bytes.
  EXPECT_EQ(ExperimentToJson(
                ParseExperiment(j, "experiments/paper_b/tracking_pid.json")),
            j);
}

// The hand estimate's compensation (docs/spec.md): every field for fit and
// sweeps, in the resolved spec only when not the paper's 1 and 0.
TEST(SpecSchemaTest, HandEstimateCompensationIsResolvedOnlyWhenSet) {
  const std::string file = "experiments/paper_b/drag_pid.json";
  const ExperimentSpec paper = LoadExperiment(file);
  const Json est = ExperimentToJson(paper)["sensors"]["derived"][1];
  EXPECT_EQ(est["type"], "hand_estimate");
  EXPECT_FALSE(est.contains("friction_compensation"));
  EXPECT_FALSE(est.contains("inertia_compensation"));
  EXPECT_EQ(ExperimentFieldsJson(
                paper)["sensors"]["derived"][1]["friction_compensation"],
            1.0);
  const Json set = ExperimentToJson(LoadExperiment(
      file,
      {"sensors.derived.1.inertia_compensation=0.5"}))["sensors"]["derived"][1];
  EXPECT_EQ(set["inertia_compensation"], 0.5);
  EXPECT_FALSE(set.contains("friction_compensation"));
}

TEST(SpecSchemaTest, MigrateAddsTheVersionToASchemaOneFile) {
  Json v1 = {{"name", "x"}, {"duration", 1.0}};
  EXPECT_EQ(SpecSchemaVersion(v1, "f.json"), 1);
  Json v2 = MigrateSpec(v1, "f.json");
  EXPECT_EQ(v2["schema_version"], 2);
  v2.erase("schema_version");
  EXPECT_EQ(v2, v1);  // schema 1 -> 2 changes no field
  EXPECT_EQ(MigrateSpec(MigrateSpec(v1, "f.json"), "f.json"),
            MigrateSpec(v1, "f.json"));
}

TEST(SpecSchemaTest, ANewerSchemaVersionIsBadInputNamingIt) {
  for (const Json& version : {Json(3), Json("2"), Json(0)}) {
    Json doc = {{"name", "x"}, {"schema_version", version}};
    try {
      MigrateSpec(doc, "f.json");
      FAIL() << "accepted schema_version " << version.dump();
    } catch (const InputError& e) {
      EXPECT_EQ(e.path(), "schema_version");
      EXPECT_NE(e.message().find(version.dump()), std::string::npos)
          << e.message();
    }
  }
}

// The 7-joint MPC predicts in timesteps: another period is refused when
// the spec loads, naming the field and what was expected.
TEST(SpecResolveTest, MpcPeriodOtherThanTheTimestepIsRefusedAtLoadTime) {
  try {
    LoadExperiment("experiments/paper_b/tracking_mpc_7dof.json",
                   {"controller.period_s=0.002"});
    FAIL() << "accepted controller.period_s=0.002";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "controller.period_s");
    EXPECT_NE(e.message().find("equal to the timestep (0.001 s)"),
              std::string::npos)
        << e.message();
  }
  EXPECT_NO_THROW(LoadExperiment("experiments/paper_b/tracking_mpc_7dof.json",
                                 {"controller.period_s=0.001"}));
}

// An array index past any integer was std::stoul's std::out_of_range (an
// exception the fuzzers flag); it is an unknown path like any other.
TEST_F(SpecTest, HugeArrayIndexInASetIsAnInputError) {
  const ExperimentSpec base = Parse(Base());
  EXPECT_THROW(
      ApplyOverrides(base, {{"metrics.windows.99999999999999999999.name", 1}}),
      InputError);
}

TEST_F(SpecTest, AggregateStatisticReadsItsSignalsAndRoundTrips) {
  Json doc = Base();
  doc["metrics"]["stats"] = Json::parse(R"([
    {"name": "rms_all", "stat": "rms_error", "over": "mean",
     "signals": ["force", "position"], "references": ["ref", "ref"]},
    {"name": "work", "stat": "energy", "over": "sum",
     "signals": ["force"], "velocities": ["position"]},
    {"name": "work1", "stat": "energy", "signal": "force",
     "velocity": "position"}
  ])");
  ExperimentSpec spec = Parse(doc);
  ASSERT_EQ(spec.metrics.stats.size(), 3u);
  const StatSpec& agg = spec.metrics.stats[0];
  EXPECT_TRUE(agg.aggregate);
  EXPECT_EQ(agg.over_kind, AggregateKind::kMean);
  using Pairs = std::vector<std::pair<std::string, std::string>>;
  EXPECT_EQ(agg.Columns(), (Pairs{{"force", "ref"}, {"position", "ref"}}));
  EXPECT_EQ(spec.metrics.stats[1].Columns(), (Pairs{{"force", "position"}}));
  EXPECT_EQ(spec.metrics.stats[2].Columns(), (Pairs{{"force", "position"}}));
  // Written back with the keys it was read with, and read again the same.
  const Json back = ExperimentToJson(spec)["metrics"]["stats"];
  EXPECT_EQ(back[0]["signals"], doc["metrics"]["stats"][0]["signals"]);
  EXPECT_EQ(back[1]["velocities"], Json::array({"position"}));
  EXPECT_EQ(back[2]["velocity"], "position");
  EXPECT_FALSE(back[2].contains("reference"));
  EXPECT_FALSE(back[0].contains("signal"));
  Json again = Base();
  again["metrics"]["stats"] = back;
  EXPECT_EQ(ExperimentToJson(Parse(again))["metrics"]["stats"], back);
}

TEST_F(SpecTest, SingleStatisticsAreWrittenBackAsBefore) {
  Json doc = Base();
  doc["metrics"]["stats"] = Json::parse(
      R"([{"name": "m", "stat": "max_abs_error", "signal": "force",
           "reference": "ref"}])");
  const Json back = ExperimentToJson(Parse(doc))["metrics"]["stats"][0];
  std::vector<std::string> keys;
  for (const auto& [k, v] : back.items()) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::string>{"name", "reference", "signal",
                                            "stat", "t0_s", "t1_s"}));
}

TEST_F(SpecTest, BadAggregatesAreInputErrorsNamingTheField) {
  auto with = [&](const char* stat) {
    Json doc = Base();
    doc["metrics"]["stats"] = Json::array({Json::parse(stat)});
    return ErrorPath(doc);
  };
  std::string message;
  Json doc = Base();
  doc["metrics"]["stats"] = Json::array({Json::parse(
      R"({"name": "a", "stat": "max_abs_error", "over": "max",
          "signals": ["force", "position"], "references": ["ref"]})")});
  EXPECT_EQ(ErrorPath(doc, &message), "metrics.stats.0.references");
  EXPECT_NE(message.find("expected 2 columns"), std::string::npos) << message;
  EXPECT_EQ(with(R"({"name": "a", "stat": "rms", "over": "median",
                     "signals": ["force"]})"),
            "metrics.stats.0.over");
  EXPECT_EQ(with(R"({"name": "a", "stat": "rms", "signals": ["force"]})"),
            "metrics.stats.0.over");
  EXPECT_EQ(with(R"({"name": "a", "stat": "rms", "over": "sum",
                     "signals": []})"),
            "metrics.stats.0.signals");
  EXPECT_EQ(with(R"({"name": "a", "stat": "rms", "over": "sum",
                     "signals": ["force"], "references": ["ref"]})"),
            "metrics.stats.0.references");
  EXPECT_EQ(with(R"({"name": "a", "stat": "energy", "signal": "force"})"),
            "metrics.stats.0.velocity");
  EXPECT_EQ(with(R"({"name": "a", "stat": "energy", "over": "sum",
                     "signals": ["force"]})"),
            "metrics.stats.0.velocities");
}

// A per-joint field takes one number for every joint: the mpc's weights
// too (w_q with paper B's 2 weights on 7 joints was refused at run time).
TEST(SpecPerJointTest, OneNumberAppliesToEveryJoint) {
  const std::string file = "experiments/paper_b/tracking_mpc_7dof.json";
  ExperimentSpec spec = LoadExperiment(file, {"controller.w_q=1e6"});
  EXPECT_EQ(spec.controller.ConfigJson()["w_q"],
            Json(std::vector<double>(7, 1e6)));
  // Two weights for seven joints still name the field and the count.
  EXPECT_INPUT_ERROR(
      [&] { LoadExperiment(file, {"controller.w_q=[1e8, 8e7]"}); },
      "controller.w_q", "expected 7 numbers");
}

// One joint of a per-joint field by name or by index, whether the file wrote
// one number (kp_pos_1ps: 125) or a list (kp_vel_Nmsprad: [800, 40]).
TEST(SpecPerJointTest, SetOneJointByNameOrIndexWhateverFormTheFileUsed) {
  const std::string file = "experiments/paper_b/tracking_pid.json";
  auto field = [&](const std::string& set, const char* key) {
    return LoadExperiment(file, {set}).controller.ConfigJson()[key];
  };
  EXPECT_EQ(field("controller.kp_pos_1ps.j5=100", "kp_pos_1ps"),
            Json({125.0, 100.0}));
  EXPECT_EQ(field("controller.kp_pos_1ps.1=100", "kp_pos_1ps"),
            Json({125.0, 100.0}));
  EXPECT_EQ(field("controller.kp_vel_Nmsprad.j2=100", "kp_vel_Nmsprad"),
            Json({100.0, 40.0}));
  EXPECT_EQ(field("controller.kp_vel_Nmsprad.1=100", "kp_vel_Nmsprad"),
            Json({800.0, 100.0}));
  // Both in one command, one on each joint.
  ExperimentSpec both = LoadExperiment(
      file, {"controller.kp_pos_1ps.j2=1", "controller.kp_pos_1ps.1=2"});
  EXPECT_EQ(both.controller.ConfigJson()["kp_pos_1ps"], Json({1.0, 2.0}));
  // A joint the controller does not move names the --set and the joints.
  try {
    LoadExperiment(file, {"controller.kp_pos_1ps.j3=100"});
    FAIL() << "accepted j3";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "--set controller.kp_pos_1ps.j3=100");
    EXPECT_EQ(e.path(), "controller.kp_pos_1ps.j3");
    EXPECT_NE(e.message().find("(j2, j5)"), std::string::npos) << e.what();
  }
}

TEST(SpecSchemaTest, TheSpecSchemaHasTheFieldListsAndEveryControllerType) {
  const Json s = ExperimentJsonSchema();
  const Json& spec = s["else"];  // a file without "extends"
  EXPECT_EQ(spec["properties"]["duration"]["x-unit"], "s");
  EXPECT_EQ(spec["properties"]["controller"]["$ref"], "#/$defs/controller");
  EXPECT_EQ(spec["additionalProperties"], false);
  EXPECT_EQ(spec["required"],
            Json({"name", "model", "duration", "controller", "metrics"}));
  std::vector<std::string> types;
  for (const Json& c : s["$defs"]["controller"]["allOf"]) {
    types.push_back(c["if"]["properties"]["type"]["const"]);
    EXPECT_TRUE(c["then"]["properties"].contains("period_s"));
  }
  EXPECT_EQ(types, ControllerTypes());
  const Json& pid3 =
      s["$defs"]["controller"]["allOf"]
       [std::find(types.begin(), types.end(), "pid3") - types.begin()];
  EXPECT_EQ(pid3["then"]["properties"]["kp_pos_1ps"]["x-unit"], "1/s");
  EXPECT_EQ(pid3["then"]["additionalProperties"], false);
}

}  // namespace
}  // namespace ortholab
