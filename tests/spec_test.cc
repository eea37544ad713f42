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

// A too-long name exited 4 when its folder could not be made; names with
// control characters made folders with newlines in them. Both are input.
TEST_F(SpecTest, NameMustBeUsableAsAFolder) {
  Json doc = Base();
  doc["name"] = std::string(kMaxRunNameBytes, 'n');
  EXPECT_EQ(ErrorPath(doc), "");
  doc["name"] = std::string(kMaxRunNameBytes + 1, 'n');
  std::string message;
  EXPECT_EQ(ErrorPath(doc, &message), "name");
  EXPECT_EQ(message,
            "expected a name of at most 200 bytes (it names a "
            "folder), got \"" +
                std::string(80, 'n') + "\"... (201 bytes)");
  for (const char* bad : {"a\nb", "tab\there", "bell\x07", "del\x7f"}) {
    doc["name"] = bad;
    EXPECT_EQ(ErrorPath(doc, &message), "name") << bad;
    EXPECT_NE(message.find("without control characters"), std::string::npos)
        << message;
  }
  doc["name"] = "a/b";
  EXPECT_EQ(ErrorPath(doc), "name");
  doc["name"] = "caf\xC3\xA9 run-1";  // UTF-8 and spaces are fine
  EXPECT_EQ(ErrorPath(doc), "");
}

// --set type errors blamed the spec file: they name the flag, the path and
// the spec the set was applied to.
TEST_F(SpecTest, OverrideErrorNamesTheSet) {
  const ExperimentSpec base = Parse(Base());
  try {
    ApplyOverrides(base, {{"controller.kd", 900}, {"duration", "abc"}});
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "--set duration=abc");
    EXPECT_EQ(e.path(), "duration");
    EXPECT_EQ(e.message(),
              "expected a number, got string \"abc\" (--set "
              "applied to " +
                  dir_.File("spec.json") + ")");
  }
  // An error inside a set object names it too.
  try {
    ApplyOverrides(base, {{"controller", {{"type", "impedance"}, {"kd", -1}}}});
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "--set controller={\"kd\":-1,\"type\":\"impedance\"}");
    EXPECT_EQ(e.path(), "controller.kd");
  }
  // An error no set's path explains names every set.
  try {
    ApplyOverrides(base, {{"controller.type", "admittance"}, {"duration", 3}});
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "--set controller.type=admittance --set duration=3");
  }
}

// --set PATH=null silently meant the default: only nullable fields take it.
TEST_F(SpecTest, NullOverrideOnlyForNullableFields) {
  Json doc = Base();
  doc["timestep"] = 0.001;
  const ExperimentSpec base = Parse(doc);
  EXPECT_FALSE(ApplyOverrides(base, {{"timestep", nullptr}}).timestep_s);
  try {
    ApplyOverrides(base, {{"controller.kd", nullptr}});
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "--set controller.kd=null");
    EXPECT_EQ(e.path(), "controller.kd");
    EXPECT_EQ(e.message().rfind("expected a number, got null", 0), 0u)
        << e.message();
  }
  // The same null written in a spec file.
  doc["controller"]["kd"] = nullptr;
  EXPECT_EQ(ErrorPath(doc), "controller.kd");
}

// The text entry point (fuzzing): JSON limits are InputErrors naming the
// file, overrides apply as in LoadExperiment.
TEST_F(SpecTest, ParseExperimentTextAppliesLimitsAndOverrides) {
  const std::string file = dir_.File("spec.json");
  std::string text = Base().dump();
  EXPECT_EQ(ParseExperimentText(text, file, {"duration=3"}).duration_s, 3.0);
  std::string big = text;
  big.replace(big.find("\"duration\":2.0"), 14, "\"duration\":1e999");
  try {
    ParseExperimentText(big, file);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file);
    EXPECT_EQ(e.path(), "duration");
  }
  EXPECT_THROW(ParseExperimentText(text, file, {"duration=1e999"}), InputError);
  EXPECT_THROW(ParseExperimentText("{\"name\": \"a\", \"name\": \"b\"}", file),
               InputError);
}

// An array index past any integer was std::stoul's std::out_of_range (an
// exception the fuzzers flag); it is an unknown path like any other.
TEST_F(SpecTest, HugeArrayIndexInASetIsAnInputError) {
  const ExperimentSpec base = Parse(Base());
  EXPECT_THROW(
      ApplyOverrides(base, {{"metrics.windows.99999999999999999999.name", 1}}),
      InputError);
  Json doc = ExperimentToJson(base);
  EXPECT_NO_THROW(
      AddOmittedField(doc, "metrics.windows.99999999999999999999.a", "--set"));
}

}  // namespace
}  // namespace ortholab
