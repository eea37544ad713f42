// Composing specs (experiment/compose.h): "extends" deep-merges other spec
// files under a spec, later wins, paths relative to the file naming them;
// missing files and cycles are bad input naming the chain.
#include "experiment/compose.h"

#include <gtest/gtest.h>

#include "controllers/impedance.h"
#include "experiment/spec.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::TempDir;

TEST(ComposeTest, DeepMergeMergesObjectsAndReplacesEverythingElse) {
  const Json a = Json::parse(
      R"({"x": 1, "o": {"p": 1, "q": [1, 2]}, "l": [1, 2, 3], "s": "a"})");
  const Json b = Json::parse(R"({"o": {"q": [3], "r": 2}, "l": [4], "n": 5})");
  EXPECT_EQ(DeepMerge(a, b),
            Json::parse(R"({"x": 1, "o": {"p": 1, "q": [3], "r": 2},
                            "l": [4], "s": "a", "n": 5})"));
}

// A robot's defaults in one file, a run in another; the base's paths are
// relative to the base, and later files win.
class ComposeFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.Write("robots/spring.xml", kSpringExampleMjcf);
    dir_.Write("robots/spring.json", R"({
      "model": "spring.xml",
      "duration": 2.0,
      "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800},
      "metrics": {"signal": "force", "reference": "ref"}
    })");
    dir_.Write("robots/stiff.json", R"({
      "extends": "spring.json",
      "controller": {"kd": 1600}
    })");
  }
  TempDir dir_;
};

TEST_F(ComposeFilesTest, ExtendsMergesTheBaseUnderTheFileWithItsPathsRebased) {
  const std::string run = dir_.Write("runs/run.json", R"({
    "extends": "../robots/stiff.json",
    "name": "run",
    "duration": 1.0,
    "reference": {"type": "step", "final": 40, "start_s": 0.2}
  })");
  ExperimentSpec spec = LoadExperiment(run);
  EXPECT_EQ(spec.duration_s, 1.0);  // the file's own key wins
  EXPECT_EQ(spec.controller.ConfigJson()["kd"], 1600.0);  // stiff over spring
  EXPECT_EQ(spec.controller.ConfigJson()["bd"], 100.0);   // from spring.json
  // spring.xml, written in robots/spring.json, from runs/.
  EXPECT_EQ(spec.model, "../robots/spring.xml");
  EXPECT_EQ(spec.model_path, dir_.File("robots/spring.xml"));
  EXPECT_EQ(spec.extends_files,
            std::vector<std::string>({dir_.File("robots/spring.json"),
                                      dir_.File("robots/stiff.json")}));
  // --set applies over the composed document, so to keys only a base has.
  ExperimentSpec set = LoadExperiment(run, {"controller.md=2"});
  EXPECT_EQ(set.controller.ConfigJson()["md"], 2.0);
  EXPECT_EQ(set.controller.ConfigJson()["kd"], 1600.0);
  // Parsing the composed document again gives the same spec (sweeps).
  EXPECT_EQ(ExperimentToJson(ParseExperiment(spec.document, run)),
            ExperimentToJson(spec));
}

TEST_F(ComposeFilesTest, AMissingFileOrACycleIsBadInputNamingTheChain) {
  const std::string missing =
      dir_.Write("runs/missing.json", R"({"extends": "nope.json"})");
  EXPECT_INPUT_ERROR([&] { LoadExperiment(missing); }, "extends",
                     "no such spec file 'nope.json'");
  dir_.Write("robots/a.json", R"({"extends": "b.json"})");
  dir_.Write("robots/b.json", R"({"extends": ["spring.json", "a.json"]})");
  const std::string cyclic =
      dir_.Write("runs/cycle.json", R"({"extends": "../robots/a.json"})");
  try {
    LoadExperiment(cyclic);
    FAIL() << "accepted a cycle";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), dir_.File("robots/b.json"));
    EXPECT_EQ(e.path(), "extends.1");
    EXPECT_NE(e.message().find("a cycle: " + cyclic +
                               " -> ../robots/a.json -> b.json -> a.json"),
              std::string::npos)
        << e.what();
  }
  const std::string bad = dir_.Write("runs/bad.json", R"({"extends": 3})");
  EXPECT_INPUT_ERROR([&] { LoadExperiment(bad); }, "extends",
                     "expected a spec file name or a list of them");
}

}  // namespace
}  // namespace ortholab
