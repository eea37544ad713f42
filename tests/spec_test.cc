// Load-time checks of the experiment spec: a scored reference that never
// leaves the baseline is bad input naming the field, before any run.
#include "experiment/spec.h"

#include <gtest/gtest.h>

#include "controllers/impedance.h"
#include "core/error.h"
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

// `model` is left out of the resolved spec while empty, yet --set (and so
// sweeps and tune, which set paths the same way) reach it.
TEST(SpecOverrideTest, SetReachesAControllerFieldTheResolvedSpecOmits) {
  const std::string file = "experiments/paper_b/tracking_pid.json";
  ExperimentSpec base = LoadExperiment(file);
  EXPECT_FALSE(base.controller.config.contains("model"));
  ExperimentSpec set =
      LoadExperiment(file, {"controller.model=mjcf/xmate_er3pro.xml"});
  EXPECT_EQ(set.controller.config["model"], "mjcf/xmate_er3pro.xml");
  Json doc = ExperimentToJson(base);
  SetSpecAtPath(doc, "controller.model", "x.xml", "sweep");
  EXPECT_EQ(doc["controller"]["model"], "x.xml");
  // A key that is no field of the controller stays an error.
  EXPECT_THROW(LoadExperiment(file, {"controller.modle=x.xml"}), InputError);
}

}  // namespace
}  // namespace ortholab
