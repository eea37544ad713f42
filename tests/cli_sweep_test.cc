// The ortholab binary's sweep and merge commands end to end: a sweep killed
// and resumed, bad sweeps, rebuilt plugins, shards of different inputs.
#include <gtest/gtest.h>
#include <ortholab/version.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>

#include "cli_test_util.h"
#include "controllers/impedance.h"
#include "controllers/registry.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::Cli;
using testing::kExperiment;
using testing::ReadAll;
using testing::RunCli;
using testing::TempDir;
namespace fs = std::filesystem;

// A real sweep process killed with SIGKILL mid-run, then rerun: the summary
// equals a clean run's, byte for byte.
TEST(CliSweepTest, KillNineThenRerunCompletesTheSweepExactly) {
  TempDir dir;
  const std::string bin = ORTHOLAB_BINARY;
  const std::string args =
      std::string(" sweep ") + kExperiment +
      " --grid controller.kd=100:3000:200 --grid controller.bd=50,100"
      " --set duration=6 --jobs 2 --quiet --layout folders --out ";
  ASSERT_EQ(RunCli(dir, args.substr(1) + dir.File("clean")).code, 0);
  const std::string clean = ReadAll(dir.File("clean/summary.csv"));
  ASSERT_FALSE(clean.empty());

  // Kill it once a few results are on disk, whatever the machine's speed.
  std::string kill_cmd =
      "bash -c '" + bin + args + dir.File("killed") +
      " & pid=$!; while kill -0 $pid 2>/dev/null && [ $(find " +
      dir.File("killed") +
      " -name result.json 2>/dev/null | wc -l) -lt 10 ]; do sleep 0.005; done;"
      " kill -9 $pid; wait $pid; exit 0'";
  ASSERT_EQ(std::system(kill_cmd.c_str()), 0);
  // It really was interrupted: no summary, and not every result.
  EXPECT_FALSE(fs::exists(dir.File("killed/summary.csv")));
  int results = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir.File("killed"))) {
    results += e.path().filename() == "result.json";
  }
  EXPECT_GE(results, 10);
  EXPECT_LT(results, 400);

  Cli rerun = RunCli(dir, args.substr(1) + dir.File("killed"));
  ASSERT_EQ(rerun.code, 0) << rerun.err;
  EXPECT_EQ(ReadAll(dir.File("killed/summary.csv")), clean);
  EXPECT_EQ(ReadAll(dir.File("killed/summary.json")),
            ReadAll(dir.File("clean/summary.json")));
}

TEST(CliSweepTest, JobsOutOfRangeIsExitTwo) {
  TempDir dir;
  for (const char* jobs : {"0", "-1", "100000", "1025"}) {
    Cli r = RunCli(dir, std::string("sweep ") + kExperiment +
                            " --grid controller.kd=100,200 --quiet --jobs " +
                            jobs + " --out " + dir.File("o"));
    EXPECT_EQ(r.code, 2) << jobs << ": " << r.err;
    EXPECT_NE(r.err.find("--jobs"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
  }
  EXPECT_FALSE(fs::exists(dir.File("o")));
  EXPECT_EQ(RunCli(dir, std::string("sweep ") + kExperiment +
                            " --grid controller.kd=100,200 --set duration=0.1"
                            " --quiet --jobs 1024 --out " +
                            dir.File("o"))
                .code,
            0);
}

TEST(CliSweepTest, AnotherSweepIntoTheSameFolderIsRefusedUnlessForced) {
  TempDir dir;
  const std::string base = std::string("sweep ") + kExperiment +
                           " --set duration=0.1 --quiet --out " +
                           dir.File("o") + " ";
  ASSERT_EQ(RunCli(dir, base + "--grid controller.kd=100,200").code, 0);
  const std::string summary = ReadAll(dir.File("o/summary.csv"));
  Cli r = RunCli(dir, base + "--grid controller.kd=300,400");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(r.err, "error: --out: " + dir.File("o") +
                       " holds a different sweep (its sweep.json is "
                       "another plan than this one): use another --out, or "
                       "--force to replace that plan and its summary\n");
  EXPECT_EQ(ReadAll(dir.File("o/summary.csv")), summary);
  // The same sweep again resumes; --force replaces the other plan.
  EXPECT_EQ(RunCli(dir, base + "--grid controller.kd=100,200").code, 0);
  EXPECT_EQ(RunCli(dir, base + "--grid controller.kd=300,400 --force").code, 0);
  EXPECT_NE(ReadAll(dir.File("o/summary.csv")).find(",300,"),
            std::string::npos);
}

TEST(CliSweepTest, BadSweepsAreOneLineErrorsExitTwo) {
  TempDir dir;
  const std::string base =
      std::string("sweep ") + kExperiment + " --out " + dir.File("o") + " ";
  struct Case {
    std::string args, expect;
  };
  for (const Case& c :
       {Case{"--grid controller.kdd=1,2",
             "--grid: controller.kdd: no such field"},
        Case{"--grid controller.kd=5:1:3", "reversed range"},
        Case{"--grid controller.kd=1:5:0", "controller.kd"},
        Case{"--grid controller.kd=abc,def", "expected a number"},
        Case{"--zip controller.kd=1,2 --zip controller.bd=1,2,3",
             "--zip: controller.bd: expected 2 values"},
        Case{"", "no axis to sweep"},
        Case{"--grid controller.kd=1,2 --shard 3/2", "--shard"}}) {
    Cli r = RunCli(dir, base + c.args);
    EXPECT_EQ(r.code, 2) << c.args << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos)
        << c.args << ": " << r.err;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
  }
}

// A plugin rebuilt (its bytes changed) reruns the variants that ran with it,
// says so on stderr, and gives what a fresh folder gives.
TEST(CliTest, SweepResumeRerunsVariantsOfARebuiltPlugin) {
  TempDir dir;
  dir.Write("spring.xml", kSpringExampleMjcf);
  fs::copy_file(std::string(ORTHOLAB_TEST_PLUGIN_DIR) +
                    "/libortholab_test_good_plugin.so",
                dir.File("plug.so"));
  dir.Write("exp.json", R"({
    "name": "p", "model": "spring.xml", "duration": 0.05,
    "plugins": ["plug.so"], "controller": {"type": "test_gain"},
    "reference": {"type": "constant", "value": 1},
    "metrics": {"signal": "force", "reference": "ref"},
    "sweep": {"grid": {"controller.gain_mpNs": [0.001, 0.002]}}})");
  const std::string sweep =
      "sweep " + dir.File("exp.json") + " --jobs 2 --layout folders --out ";
  Cli r = RunCli(dir, sweep + dir.File("out"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("rerun"), std::string::npos) << r.err;
  std::ofstream(dir.File("plug.so"), std::ios::app | std::ios::binary)
      << "rebuilt";
  r = RunCli(dir, sweep + dir.File("out"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(testing::Contains(
      r.err, "sweep: 2 variants rerun: plugin plug.so changed\n"))
      << r.err;
  ASSERT_EQ(RunCli(dir, sweep + dir.File("fresh")).code, 0);
  int compared = 0;
  for (const auto& e : fs::directory_iterator(dir.File("fresh"))) {
    if (!e.is_directory()) continue;
    const std::string id = e.path().filename().string();
    const std::string mine = ReadAll(dir.File("out/" + id + "/result.json"));
    EXPECT_EQ(mine, ReadAll(e.path().string() + "/result.json")) << id;
    const auto plugin =
        nlohmann::json::parse(mine)["identity"]["plugins"]["plug.so"];
    EXPECT_EQ(plugin["controllers"],
              nlohmann::json({"test_gain", "test_hold"}));
    EXPECT_EQ(plugin["abi_version"], ORTHOLAB_PLUGIN_ABI_VERSION);
    ++compared;
  }
  EXPECT_EQ(compared, 2);
}

// The ALGLIB module is code the run loads on demand: a rebuilt module
// reruns the variants that solved with it, as a rebuilt plugin does. The
// binary and its module are copied, so the copy's module can change.
TEST(CliTest, SweepResumeRerunsVariantsOfARebuiltAlglibModule) {
  TempDir dir;
  const fs::path build = fs::path(ORTHOLAB_BINARY).parent_path();
  fs::create_directories(dir.File("bin"));
  fs::copy_file(ORTHOLAB_BINARY, dir.File("bin/ortholab"));
  fs::copy_file(build / "libortholab_alglib.so",
                dir.File("bin/libortholab_alglib.so"));
  const ControllerEntry* mpc = FindController("mpc");
  ASSERT_NE(mpc, nullptr);
  dir.Write("arm.xml", mpc->example_mjcf);
  nlohmann::json doc = {
      {"name", "a"},
      {"model", "arm.xml"},
      {"duration", 0.01},
      {"controller", mpc->example_config},
      {"reference", {{"type", "constant"}, {"value", 0.01}}},
      {"metrics", {{"signal", "q1"}, {"reference", "ref"}}},
      {"sweep", {{"grid", {{"controller.qp_solver", {"riccati", "alglib"}}}}}}};
  doc["controller"]["type"] = "mpc";
  dir.Write("exp.json", doc.dump());
  auto sweep = [&](const std::string& out) {
    const std::string cmd =
        dir.File("bin/ortholab") + " sweep " + dir.File("exp.json") +
        " --jobs 2 --layout folders --out " + dir.File(out) + " >/dev/null 2>" +
        dir.File("err.txt");
    const int status = std::system(cmd.c_str());
    return std::make_pair(WIFEXITED(status) ? WEXITSTATUS(status) : -1,
                          ReadAll(dir.File("err.txt")));
  };
  auto [code, err] = sweep("out");
  ASSERT_EQ(code, 0) << err;
  // Only the alglib variant's identity names the module, with its bytes.
  int with_module = 0;
  for (const auto& e : fs::directory_iterator(dir.File("out"))) {
    if (!e.is_directory()) continue;
    const auto r =
        nlohmann::json::parse(ReadAll(e.path().string() + "/result.json"));
    const bool alglib = r["spec"]["controller"]["qp_solver"] == "alglib";
    EXPECT_EQ(r["identity"].contains("modules"), alglib) << e.path();
    if (!alglib) continue;
    ++with_module;
    EXPECT_EQ(r["identity"]["modules"].size(), 1u);
    EXPECT_TRUE(r["identity"]["modules"].contains("libortholab_alglib.so"));
  }
  EXPECT_EQ(with_module, 1);
  std::ofstream(dir.File("bin/libortholab_alglib.so"),
                std::ios::app | std::ios::binary)
      << "rebuilt";
  std::tie(code, err) = sweep("out");
  ASSERT_EQ(code, 0) << err;
  EXPECT_TRUE(testing::Contains(
      err, "sweep: 1 variant rerun: module libortholab_alglib.so changed\n"))
      << err;
}

// Shards run on different files: merge refuses, exit 2, naming the file.
TEST(CliTest, MergeRefusesShardsOfDifferentInputsNamingTheInput) {
  TempDir dir;
  dir.Write("spring.xml", kSpringExampleMjcf);
  dir.Write("exp.json", R"({
    "name": "m", "model": "spring.xml", "duration": 0.05,
    "controller": {"type": "impedance"},
    "reference": {"type": "constant", "value": 1},
    "metrics": {"signal": "force", "reference": "ref"},
    "sweep": {"grid": {"controller.kd": [400, 800]}}})");
  const std::string sweep = "sweep " + dir.File("exp.json") + " --out ";
  ASSERT_EQ(RunCli(dir, sweep + dir.File("s0") + " --shard 0/2").code, 0);
  dir.Write("spring.xml", std::string(kSpringExampleMjcf) + "<!-- -->");
  ASSERT_EQ(RunCli(dir, sweep + dir.File("s1") + " --shard 1/2").code, 0);
  Cli r = RunCli(dir, "merge " + dir.File("s0") + " " + dir.File("s1") +
                          " --out " + dir.File("m"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_TRUE(testing::Contains(r.err, "spring.xml differs")) << r.err;
  EXPECT_FALSE(fs::exists(dir.File("m")));
}

// The summary files are exports of the store: --summaries never writes
// none (and removes stale ones), `ortholab summary` writes the bytes the
// sweep would have, here or elsewhere; `table` reads the store's export when
// they are absent.
TEST(CliSweepTest, SummariesAreExportsOfTheStore) {
  TempDir dir;
  const std::string args = std::string("sweep ") + kExperiment +
                           " --grid controller.kd=100:3000:4 --set "
                           "duration=0.05 --jobs 2 --quiet --out ";
  ASSERT_EQ(RunCli(dir, args + dir.File("auto")).code, 0);
  ASSERT_TRUE(fs::exists(dir.File("auto/summary.json")));
  Cli r = RunCli(dir, args + dir.File("never") + " --summaries never");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir.File("never/summary.json")));
  EXPECT_FALSE(fs::exists(dir.File("never/summary.csv")));
  const std::string pivot = " --rows controller.kd --metric ah";
  const Cli table_auto = RunCli(dir, "table " + dir.File("auto") + pivot);
  const Cli table_never = RunCli(dir, "table " + dir.File("never") + pivot);
  EXPECT_EQ(table_auto.code, 0) << table_auto.err;
  EXPECT_EQ(table_never.code, 0) << table_never.err;
  EXPECT_NE(table_auto.out.find("controller.kd"), std::string::npos)
      << table_auto.out;
  EXPECT_EQ(table_never.out, table_auto.out);
  r = RunCli(
      dir, "summary " + dir.File("never") + " --out " + dir.File("elsewhere"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir.File("never/summary.json")));
  r = RunCli(dir, "summary " + dir.File("never"));
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* name : {"summary.csv", "summary.json"}) {
    EXPECT_EQ(ReadAll(dir.File(std::string("elsewhere/") + name)),
              ReadAll(dir.File(std::string("auto/") + name)))
        << name;
    EXPECT_EQ(ReadAll(dir.File(std::string("never/") + name)),
              ReadAll(dir.File(std::string("auto/") + name)))
        << name;
  }
  // A resume with never removes the summary it would leave stale.
  ASSERT_EQ(RunCli(dir, args + dir.File("never") + " --summaries never").code,
            0);
  EXPECT_FALSE(fs::exists(dir.File("never/summary.json")));
  // An unknown policy is refused before any run.
  r = RunCli(dir, args + dir.File("bad") + " --summaries sometimes");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--summaries"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace ortholab
