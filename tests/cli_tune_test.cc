// The ortholab binary's tune command end to end: a tune file with flags over
// its keys, and its errors (one line, exit 2).
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_test_util.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::Cli;
using testing::kExperiment;
using testing::ReadAll;
using testing::RunCli;
using testing::TempDir;
namespace fs = std::filesystem;

TEST(CliTuneTest, TuneFileWithFlagsOverridingIt) {
  TempDir dir;
  const std::string experiment = fs::absolute(kExperiment).string();
  const std::string file = dir.Write(
      "tune.json", nlohmann::json{{"experiment", experiment},
                                  {"params", {"controller.kd=200:2000"}},
                                  {"objective", "rms_error"},
                                  {"max_evals", 10},
                                  {"set", {"duration=1"}}}
                       .dump());
  Cli r = RunCli(dir, "tune " + file + " --max-evals 2 --objective ah --quiet" +
                          " --out " + dir.File("out"));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto best = nlohmann::json::parse(ReadAll(dir.File("out/best.json")));
  EXPECT_EQ(best["evaluations"], 2);                      // the flag
  EXPECT_EQ(best["objective_spec"], "ah");                // the flag
  EXPECT_TRUE(best["params"].contains("controller.kd"));  // the file's
  EXPECT_NE(r.out.find("tune: 2 evaluations"), std::string::npos) << r.out;
}

// The flags of constraints, auglag's local method, draws and jobs.
TEST(CliTuneTest, ConstraintLocalDrawsAndJobsFlags) {
  TempDir dir;
  const std::string file = dir.Write(
      "tune.json",
      nlohmann::json{
          {"experiment", fs::absolute(kExperiment).string()},
          {"params", {"controller.kd=200:2000"}},
          {"set", {"duration=1"}},
          {"uncertainty",
           {{"draws", 4},
            {"parameters", {{"controller.md", {{"relative", {-0.1, 0.1}}}}}}}}}
          .dump());
  for (const char* jobs : {"1", "2"}) {
    Cli r =
        RunCli(dir, "tune " + file +
                        " --constraint 'max(ah) <= 1000' --algorithm "
                        "auglag --local cobyla --draws 2 --max-evals 3 "
                        "--quiet --jobs " +
                        jobs + " --out " + dir.File(std::string("j") + jobs));
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("constraint max(ah) <= 1000: "), std::string::npos)
        << r.out;
  }
  const std::string best = ReadAll(dir.File("j1/best.json"));
  EXPECT_EQ(best, ReadAll(dir.File("j2/best.json")));
  const auto b = nlohmann::json::parse(best);
  EXPECT_EQ(b["draws"], 2);
  EXPECT_EQ(b["local"], "cobyla");
  EXPECT_EQ(b["constraint_method"], "native");
  EXPECT_TRUE(b["constraints"][0]["met"].get<bool>());
  // Bad values of the new flags: exit 2.
  for (const char* bad : {" --jobs 0", " --draws 0", " --local newton",
                          " --constraint 'ah < 1'"}) {
    Cli r = RunCli(dir, "tune " + file + bad + " --out " + dir.File("bad"));
    EXPECT_EQ(r.code, 2) << bad << ": " << r.err;
  }
}

TEST(CliTuneTest, TuneFileErrorsAreOneLineExitTwo) {
  TempDir dir;
  const std::string experiment = fs::absolute(kExperiment).string();
  const std::string file = dir.Write(
      "tune.json",
      nlohmann::json{{"experiment", experiment},
                     {"params", {"controller.kd=200:2000", "controller.x=1:2"}}}
          .dump());
  Cli r = RunCli(dir, "tune " + file + " --out " + dir.File("out"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err.rfind("error: " + file + ": params.1: controller.x: ", 0), 0u)
      << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  // The flag given instead: the flag is named.
  r = RunCli(dir, "tune " + file + " --param controller.y=1:2 --out " +
                      dir.File("out"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err.rfind("error: --param: controller.y: ", 0), 0u) << r.err;
  // An experiment needs --param.
  r = RunCli(dir,
             std::string("tune ") + kExperiment + " --out " + dir.File("out"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--param"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace ortholab
