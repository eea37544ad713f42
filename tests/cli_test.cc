// The ortholab binary end to end: exit codes, files written, one-line errors.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>
#include <ortholab/version.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <tuple>

#include "cli_test_util.h"
#include "controllers/impedance.h"
#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using testing::ReadAll;
using testing::TempDir;

using testing::Cli;
using testing::kExperiment;
using testing::RunCli;

nlohmann::json ShippedSpringSpec() {
  return nlohmann::json::parse(ReadAll(kExperiment));
}

TEST(CliTest, RunWritesResultAndTrace) {
  TempDir dir;
  Cli r = RunCli(dir, std::string("run ") + kExperiment + " --trace --out " +
                          dir.File("out"));
  ASSERT_EQ(r.code, 0) << r.err;
  std::string run = dir.File("out/spring_1dof_impedance");
  auto result = nlohmann::json::parse(ReadAll(run + "/result.json"));
  for (const char* key : {"schema_version", "experiment", "spec", "status",
                          "message", "metrics", "versions"}) {
    EXPECT_TRUE(result.contains(key)) << key;
  }
  EXPECT_EQ(result["status"], "ok");
  EXPECT_EQ(result["spec"]["timestep"], nullptr);
  // The MuJoCo the binary runs, whatever its version.
  EXPECT_EQ(result["versions"]["mujoco"], mj_versionString());
  EXPECT_TRUE(fs::exists(run + "/timing.json"));
  std::string trace = ReadAll(run + "/trace.csv");
  EXPECT_EQ(trace.rfind("t,ref,force,", 0), 0u) << trace.substr(0, 80);
  // Nothing temporary is left behind.
  for (const auto& f : fs::directory_iterator(run)) {
    EXPECT_EQ(f.path().string().find(".tmp."), std::string::npos) << f.path();
  }
}

// `run` records the spec files "extends" merged in (docs/spec.md): the
// worker runs the spec the command parsed, not its resolved document (which
// has no `extends`) parsed again.
TEST(CliTest, RunIdentityNamesTheExtendedFiles) {
  TempDir dir;
  dir.Write("robots/spring.xml", kSpringExampleMjcf);
  dir.Write("robots/spring.json", R"({
      "model": "spring.xml", "duration": 0.05,
      "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800},
      "metrics": {"signal": "force", "reference": "ref"}})");
  const std::string spec = dir.Write("runs/run.json", R"({
    "extends": "../robots/spring.json", "name": "run",
    "reference": {"type": "step", "final": 40}})");
  Cli r = RunCli(dir, "run " + spec + " --out " + dir.File("out"));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto result =
      nlohmann::json::parse(ReadAll(dir.File("out/run/result.json")));
  EXPECT_TRUE(result["identity"]["files"].contains("../robots/spring.json"))
      << result["identity"]["files"].dump();
  EXPECT_FALSE(result["spec"].contains("extends"));
}

// `table --verdicts` is the paper mode's: summary or full, exit 2 elsewhere.
TEST(CliTest, TableVerdictsIsSummaryOrFullAndOnlyForAPaper) {
  TempDir dir;
  fs::create_directories(dir.File("runs"));
  Cli c = RunCli(dir, "table " + dir.File("runs") + " --verdicts full");
  EXPECT_EQ(c.code, 2) << c.err;
  EXPECT_NE(
      c.err.find("--verdicts: only for a folder holding paper_tables.json"),
      std::string::npos)
      << c.err;
  c = RunCli(dir, "table " + dir.File("runs") + " --verdicts all");
  EXPECT_EQ(c.code, 2) << c.err;
  EXPECT_NE(c.err.find("--verdicts"), std::string::npos) << c.err;
}

// ORTHOLAB_ISA=portable forces the QP kernels' portable path and the run's
// identity says so; an unknown value is bad input naming the variable.
TEST(CliTest, IsaSwitchForcesThePortablePath) {
  TempDir dir;
  ASSERT_EQ(
      RunCli(dir, std::string("run ") + kExperiment + " --out " + dir.File("p"),
             "ORTHOLAB_ISA=portable")
          .code,
      0);
  const auto result = nlohmann::json::parse(
      ReadAll(dir.File("p/spring_1dof_impedance/result.json")));
  const std::string isa = result["identity"]["ortholab"]["isa"];
  EXPECT_EQ(isa.rfind("portable ", 0), 0u) << isa;
  const Cli bad =
      RunCli(dir, std::string("run ") + kExperiment + " --out " + dir.File("b"),
             "ORTHOLAB_ISA=sse9");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("ORTHOLAB_ISA"), std::string::npos) << bad.err;
}

TEST(CliTest, TwoRunsGiveByteIdenticalResults) {
  TempDir dir;
  ASSERT_EQ(
      RunCli(dir, std::string("run ") + kExperiment + " --out " + dir.File("a"))
          .code,
      0);
  ASSERT_EQ(
      RunCli(dir, std::string("run ") + kExperiment + " --out " + dir.File("b"))
          .code,
      0);
  std::string a = ReadAll(dir.File("a/spring_1dof_impedance/result.json"));
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, ReadAll(dir.File("b/spring_1dof_impedance/result.json")));
}

TEST(CliTest, SetOverridesAnyField) {
  TempDir dir;
  Cli r = RunCli(
      dir, std::string("run ") + kExperiment +
               " --set controller.kd=900 --set environment.initial.0.value=1500"
               " --set name=variant --out " +
               dir.File("out"));
  ASSERT_EQ(r.code, 0) << r.err;
  auto result =
      nlohmann::json::parse(ReadAll(dir.File("out/variant/result.json")));
  EXPECT_EQ(result["spec"]["controller"]["kd"], 900.0);
  EXPECT_EQ(result["spec"]["environment"]["initial"][0]["value"], 1500.0);
}

TEST(CliTest, PrintSpecShowsTheResolvedSpecWithoutRunning) {
  TempDir dir;
  Cli r = RunCli(dir, std::string("run ") + kExperiment +
                          " --print-spec --set controller.kd=900 --out " +
                          dir.File("out"));
  ASSERT_EQ(r.code, 0) << r.err;
  auto spec = nlohmann::json::parse(r.out);
  EXPECT_EQ(spec["controller"]["kd"], 900.0);
  EXPECT_EQ(spec["timestep"], nullptr);  // every default present
  EXPECT_TRUE(spec["sensors"].contains("seed"));
  EXPECT_FALSE(fs::exists(dir.File("out")));
  // Bad overrides are still bad input.
  EXPECT_EQ(RunCli(dir, std::string("run ") + kExperiment +
                            " --print-spec --set controller.nope=1")
                .code,
            2);
}

TEST(CliTest, PluginOptionErrorsAreOneLineExitTwo) {
  TempDir dir;
  const std::string out = " --out " + dir.File("out");
  for (const std::string& command : {"run" + out, "sweep" + out, "render" + out,
                                     "tune --param controller.kd=1:2" + out,
                                     std::string("linearize --t 0")}) {
    Cli r = RunCli(dir, command + " " + kExperiment + " --plugin " +
                            dir.File("missing.so"));
    EXPECT_EQ(r.code, 2) << command << ": " << r.err;
    EXPECT_EQ(r.err,
              "error: " + dir.File("missing.so") + ": no such plugin file\n")
        << command;
  }
  EXPECT_FALSE(fs::exists(dir.File("out")));
}

// A run folder whose last run died shows no result: `check` on it fails.
class CliDeadRunTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.Write("ok.json", R"({"checks": [{"experiment": "spring_1dof_impedance",
                                          "status": "ok"}]})");
    Cli r = RunCli(dir_, std::string("run ") + kExperiment + " --trace --out " +
                             dir_.File("D"));
    ASSERT_EQ(r.code, 0) << r.err;
    ASSERT_EQ(Check().code, 0);
  }
  Cli Check() {
    return RunCli(dir_, "check " + dir_.File("ok.json") + " " + dir_.File("D"));
  }
  std::string Result() const {
    return dir_.File("D/spring_1dof_impedance/result.json");
  }
  // `ortholab ARGS` in a child (after `setup` runs in it); its pid.
  pid_t Start(const std::string& args, const std::function<void()>& setup) {
    const std::string cmd = std::string("exec ") + ORTHOLAB_BINARY + " " +
                            args + " >" + dir_.File("out.txt") + " 2>&1";
    pid_t pid = fork();
    if (pid == 0) {
      setup();
      execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    return pid;
  }
  TempDir dir_;
};

TEST_F(CliDeadRunTest, RunKilledBySigtermMidRunLeavesNoResult) {
  pid_t pid = Start(std::string("run ") + kExperiment +
                        " --set duration=3600 --trace --out " + dir_.File("D"),
                    [] {});
  // Killed once the run has started (the old result is gone then), whatever
  // the machine's speed; an hour of simulated time cannot finish first.
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (fs::exists(Result()) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  EXPECT_FALSE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << ReadAll(dir_.File("out.txt"));
  EXPECT_FALSE(fs::exists(Result()));
  EXPECT_EQ(Check().code, 1);
}

TEST_F(CliDeadRunTest, RunThatHitsTheFileSizeLimitLeavesNoResult) {
  // A full disk, portably: RLIMIT_FSIZE with SIGXFSZ ignored gives EFBIG.
  pid_t pid =
      Start(std::string("run ") + kExperiment +
                " --set controller.kd=900 --trace --out " + dir_.File("D"),
            [] {
              signal(SIGXFSZ, SIG_IGN);
              struct rlimit limit = {20000, 20000};
              setrlimit(RLIMIT_FSIZE, &limit);
            });
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 4) << ReadAll(dir_.File("out.txt"));
  EXPECT_FALSE(fs::exists(Result()));
  EXPECT_EQ(Check().code, 1);
}

// A result edited by hand (a metric changed, checksum untouched) is named
// and refused by check, table and report: exit 2, nothing shown.
TEST_F(CliDeadRunTest, AHandEditedResultIsRefusedByEveryReader) {
  nlohmann::json r = nlohmann::json::parse(ReadAll(Result()));
  r["metrics"]["steady_error"] = 0.0;
  std::ofstream(Result()) << r.dump(2) << "\n";
  const std::string d = dir_.File("D");
  for (const std::string& command :
       {"check " + dir_.File("ok.json") + " " + d, "table " + d,
        "report " + d + " --no-plots --out " + dir_.File("r.md")}) {
    Cli c = RunCli(dir_, command);
    EXPECT_EQ(c.code, 2) << command << "\n" << c.out << c.err;
    EXPECT_NE(c.err.find(Result() + ": not a verified result: "
                                    "content_fnv1a64 does not match"),
              std::string::npos)
        << c.err;
    EXPECT_EQ(c.out.find("spring_1dof_impedance"), std::string::npos) << c.out;
  }
  EXPECT_FALSE(fs::exists(dir_.File("r.md")));
}

TEST_F(CliDeadRunTest, ControllerThatThrowsInResetLeavesNoOldResult) {
  const std::string spec =
      dir_.Write("throws.json", R"({
    "name": "spring_1dof_impedance",
    "model": ")" + std::string(ORTHOLAB_TEST_SOURCE_DIR) +
                                    R"(/mjcf/spring_1dof.xml",
    "duration": 1.0,
    "controller": {"type": "throws_in_reset"},
    "reference": {"type": "step", "final": 40.0},
    "metrics": {"signal": "force", "reference": "ref"}
  })");
  Cli r = RunCli(dir_, "run " + spec + " --plugin " + ORTHOLAB_TEST_PLUGIN_DIR +
                           "/libortholab_test_reset_throwing_plugin.so --out " +
                           dir_.File("D"));
  EXPECT_NE(r.code, 0) << r.out;
  // Either no result, or this run's failure: never the old ok one.
  if (fs::exists(Result())) {
    EXPECT_NE(nlohmann::json::parse(ReadAll(Result()))["status"], "ok");
  }
  EXPECT_NE(Check().code, 0);
}

TEST(CliTest, MetricsCommandScoresTheTraceLikeTheRun) {
  TempDir dir;
  ASSERT_EQ(RunCli(dir, std::string("run ") + kExperiment + " --trace --out " +
                            dir.File("o"))
                .code,
            0);
  std::string run = dir.File("o/spring_1dof_impedance");
  Cli m = RunCli(
      dir, "metrics " + run + "/trace.csv --signal force --reference ref");
  ASSERT_EQ(m.code, 0) << m.err;
  auto from_cli = nlohmann::json::parse(m.out);
  auto from_run =
      nlohmann::json::parse(ReadAll(run + "/result.json"))["metrics"];
  for (const char* key :
       {"overshoot_pct", "steady_error", "rms_error", "max_error", "samples"}) {
    EXPECT_EQ(from_cli[key], from_run[key]) << key;
  }
  Cli c = RunCli(dir, "metrics " + run +
                          "/trace.csv --signal force --reference 40 --t0 1 "
                          "--band 0.05 --weights 1,1,1");
  ASSERT_EQ(c.code, 0) << c.err;
  auto j = nlohmann::json::parse(c.out);
  EXPECT_DOUBLE_EQ(j["band_abs"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j["t0_s"].get<double>(), 1.0);
  Cli bad = RunCli(
      dir, "metrics " + run + "/trace.csv --signal nope --reference ref");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--signal"), std::string::npos) << bad.err;
}

TEST(CliTest, DivergedRunExitsThreeWithItsStatusRecorded) {
  TempDir dir;
  Cli r = RunCli(dir, std::string("run ") + kExperiment +
                          " --set timestep=0.05 --set safety.limits=[] --out " +
                          dir.File("out"));
  EXPECT_EQ(r.code, 3) << r.err;
  auto result = nlohmann::json::parse(
      ReadAll(dir.File("out/spring_1dof_impedance/result.json")));
  EXPECT_EQ(result["status"], "diverged");
  EXPECT_NE(result["message"].get<std::string>().find("qacc"),
            std::string::npos);
  // MuJoCo's warning did not leak onto stdout or into a log file.
  EXPECT_EQ(r.out.find("WARNING"), std::string::npos);
}

TEST(CliTest, SafetyLimitExitsThree) {
  TempDir dir;
  Cli r = RunCli(dir, std::string("run ") + kExperiment +
                          " --set safety.limits.0.max_abs=5 --out " +
                          dir.File("out"));
  EXPECT_EQ(r.code, 3);
  auto result = nlohmann::json::parse(
      ReadAll(dir.File("out/spring_1dof_impedance/result.json")));
  EXPECT_EQ(result["status"], "safety_limit");
}

struct BadCase {
  const char* label;
  std::function<void(nlohmann::json&)> edit;
  std::string extra_args;
  std::string expect_path;  // JSON path the message must name
  std::string expect_text;  // and what was expected
};

class BadInputTest : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadInputTest, OneLineErrorNamingFileAndPathExitTwo) {
  const BadCase& c = GetParam();
  TempDir dir;
  nlohmann::json spec = ShippedSpringSpec();
  spec["model"] = fs::absolute("mjcf/spring_1dof.xml").string();
  if (c.edit) c.edit(spec);
  std::string file = dir.Write("exp.json", spec.dump(2));
  Cli r = RunCli(
      dir, "run " + file + " " + c.extra_args + " --out " + dir.File("out"));
  EXPECT_EQ(r.code, 2) << r.err;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
  if (c.expect_path != "--set")
    EXPECT_NE(r.err.find(file), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(c.expect_path + ": "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(c.expect_text), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.File("out"))) << "bad input left output behind";
}

std::string WriteMalformedModel() {
  static TempDir dir;  // lives for the whole test program
  return dir.Write("broken.xml",
                   "<mujoco><worldbody><body><geom type='sphere'/></body>");
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadInputTest,
    ::testing::Values(
        BadCase{"unknown_key", [](auto& s) { s["durration"] = 3; }, "",
                "durration", "unknown key"},
        BadCase{"wrong_type", [](auto& s) { s["duration"] = "long"; }, "",
                "duration", "expected a number, got string"},
        BadCase{"missing_field", [](auto& s) { s.erase("controller"); }, "",
                "controller", "missing required field"},
        BadCase{"negative_mass", [](auto& s) { s["controller"]["md"] = -1; },
                "", "controller.md", "expected a number > 0, got -1"},
        BadCase{"zero_timestep", [](auto& s) { s["timestep"] = 0; }, "",
                "timestep", "expected a number > 0, got 0"},
        BadCase{"negative_duration", [](auto& s) { s["duration"] = -2; }, "",
                "duration", "expected a number > 0, got -2"},
        BadCase{"missing_mjcf", [](auto& s) { s["model"] = "mjcf/nope.xml"; },
                "", "model", "no such MJCF file"},
        BadCase{"malformed_mjcf",
                [](auto& s) { s["model"] = WriteMalformedModel(); }, "",
                "model", "MuJoCo could not load the model"},
        BadCase{"unknown_controller",
                [](auto& s) { s["controller"]["type"] = "pidd"; }, "",
                "controller.type", "expected one of"},
        BadCase{"unknown_controller_key",
                [](auto& s) { s["controller"]["kdd"] = 1; }, "",
                "controller.kdd", "unknown key"},
        BadCase{"unknown_sensor",
                [](auto& s) { s["controller"]["force_signal"] = "f"; }, "",
                "controller.force_signal", "no sensor channel"},
        BadCase{"set_missing_path", nullptr, "--set controller.kdd=3",
                "controller.kdd", "unknown key (expected one of: actuators"},
        BadCase{"set_wrong_type", nullptr, "--set controller.kd=abc",
                "controller.kd", "expected a number, got string"},
        BadCase{"set_without_value", nullptr, "--set controller.kd", "--set",
                "expected PATH=VALUE"},
        BadCase{"event_unknown_field",
                [](auto& s) {
                  s["environment"]["events"] = {{{"time_s", 1},
                                                 {"element", "tendon"},
                                                 {"name", "bone"},
                                                 {"field", "stiff"},
                                                 {"value", 1}}};
                },
                "", "environment.events.0.field", "expected one of"},
        BadCase{"event_unknown_name",
                [](auto& s) {
                  s["environment"]["events"] = {{{"time_s", 1},
                                                 {"element", "tendon"},
                                                 {"name", "tibia"},
                                                 {"field", "stiffness"},
                                                 {"value", 1}}};
                },
                "", "environment.events.0.name", "no tendon named 'tibia'"}),
    [](const ::testing::TestParamInfo<BadCase>& info) {
      return info.param.label;
    });

TEST(CliTest, MalformedJsonGivesLineAndColumn) {
  TempDir dir;
  std::string file =
      dir.Write("exp.json", "{\n  \"name\": \"x\",\n  \"duration\": ,\n}\n");
  Cli r = RunCli(dir, "run " + file + " --out " + dir.File("out"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(file + ": invalid JSON at line 3"), std::string::npos)
      << r.err;
}

TEST(CliTest, MissingSpecFileAndBadUsageExitTwo) {
  TempDir dir;
  Cli r = RunCli(dir, "run " + dir.File("none.json"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("none.json: cannot open"), std::string::npos) << r.err;
  EXPECT_EQ(RunCli(dir, "run").code, 2);
  EXPECT_EQ(RunCli(dir, "frobnicate").code, 2);
  EXPECT_EQ(RunCli(dir, "--help").code, 0);
}

}  // namespace
}  // namespace ortholab

namespace ortholab {
namespace {

TEST(CliTest, ARerunWithoutTraceLeavesNoStaleTrace) {
  TempDir dir;
  const std::string run = std::string("run ") + kExperiment + " --out " +
                          dir.File("out") + " --quiet";
  ASSERT_EQ(RunCli(dir, run + " --trace").code, 0);
  const std::string folder = dir.File("out/spring_1dof_impedance");
  ASSERT_TRUE(fs::exists(folder + "/trace.csv"));
  ASSERT_EQ(RunCli(dir, run + " --set controller.kd=900").code, 0);
  EXPECT_FALSE(fs::exists(folder + "/trace.csv"));
  auto result = nlohmann::json::parse(ReadAll(folder + "/result.json"));
  auto timing = nlohmann::json::parse(ReadAll(folder + "/timing.json"));
  EXPECT_EQ(result["spec"]["controller"]["kd"], 900.0);
  EXPECT_EQ(timing["result_content_fnv1a64"], result["content_fnv1a64"]);
}

TEST(CliTest, OutputFilesAreMode0644UnderATightUmask) {
  TempDir dir;
  const mode_t old = umask(077);
  Cli r = RunCli(dir, std::string("run ") + kExperiment + " --trace --out " +
                          dir.File("out"));
  umask(old);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"result.json", "timing.json", "trace.csv"}) {
    struct stat st;
    ASSERT_EQ(
        stat(dir.File(std::string("out/spring_1dof_impedance/") + f).c_str(),
             &st),
        0);
    EXPECT_EQ(st.st_mode & 07777, 0644u) << f;
  }
}

}  // namespace
}  // namespace ortholab

namespace ortholab {
namespace {

// merge --summaries, as sweep's: auto writes the pair for a plan of at most
// 20 000 variants, never writes none (and removes the one a merge in place
// would leave stale), `ortholab summary` then writes the same bytes; an
// unknown policy is exit 2 before anything is written.
TEST(CliTest, MergeWritesItsSummariesAsSweepDoes) {
  TempDir dir;
  const std::string sweep = std::string("sweep ") + kExperiment +
                            " --grid controller.kd=100:3000:4 --set "
                            "duration=0.05 --jobs 1 --quiet --out ";
  for (const char* k : {"0", "1"})
    ASSERT_EQ(RunCli(dir, sweep + dir.File(std::string("s") + k) + " --shard " +
                              k + "/2")
                  .code,
              0);
  const std::string shards = dir.File("s0") + " " + dir.File("s1");
  Cli r = RunCli(dir, "merge " + shards + " --out " + dir.File("auto"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(testing::Contains(r.out, "auto/summary.csv")) << r.out;
  ASSERT_TRUE(fs::exists(dir.File("auto/summary.json")));
  r = RunCli(dir, "merge " + shards + " --out " + dir.File("never") +
                      " --summaries never");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(testing::Contains(r.out, "`ortholab summary ")) << r.out;
  EXPECT_TRUE(fs::exists(dir.File("never/results.sqlite")));
  EXPECT_FALSE(fs::exists(dir.File("never/summary.json")));
  EXPECT_FALSE(fs::exists(dir.File("never/summary.csv")));
  ASSERT_EQ(RunCli(dir, "summary " + dir.File("never")).code, 0);
  for (const char* name : {"summary.csv", "summary.json"})
    EXPECT_EQ(ReadAll(dir.File(std::string("never/") + name)),
              ReadAll(dir.File(std::string("auto/") + name)))
        << name;
  // In place with never: the earlier pair would be stale, so it goes.
  r = RunCli(dir, "merge " + dir.File("auto") + " --out " + dir.File("auto") +
                      " --summaries never");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir.File("auto/summary.json")));
  EXPECT_FALSE(fs::exists(dir.File("auto/summary.csv")));
  r = RunCli(dir, "merge " + shards + " --out " + dir.File("always") +
                      " --summaries always");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(ReadAll(dir.File("always/summary.json")),
            ReadAll(dir.File("never/summary.json")));
  r = RunCli(dir, "merge " + shards + " --out " + dir.File("bad") +
                      " --summaries sometimes");
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(testing::Contains(r.err, "--summaries")) << r.err;
  EXPECT_FALSE(fs::exists(dir.File("bad")));
}

// `check` and `report` over a sweep written without its summaries read its
// store: the same check table and the same page as with the summaries.
TEST(CliTest, CheckAndReportReadAStoreOnlySweep) {
  TempDir dir;
  ASSERT_EQ(RunCli(dir, std::string("sweep ") + kExperiment +
                            " --grid controller.kd=100:3000:3 --set "
                            "duration=0.05 --jobs 1 --quiet --out " +
                            dir.File("r/s"))
                .code,
            0);
  const nlohmann::json summary =
      nlohmann::json::parse(ReadAll(dir.File("r/s/summary.json")));
  const std::string id = summary["variants"][1]["id"];
  const std::string thresholds =
      dir.Write("t.json", R"({"checks": [{"experiment": "s/)" + id +
                              R"(", "metric": "steady_error", "max": 1000},
                   {"experiment": "s/)" +
                              id + R"(", "status": "ok"}]})");
  auto both = [&] {
    const Cli check = RunCli(dir, "check " + thresholds + " " + dir.File("r"));
    const Cli report = RunCli(dir, "report " + dir.File("r") + " --out " +
                                       dir.File("page.md") + " --no-plots");
    EXPECT_EQ(report.code, 0) << report.err;
    return std::make_tuple(check.code, check.out, ReadAll(dir.File("page.md")));
  };
  const auto with_summaries = both();
  EXPECT_EQ(std::get<0>(with_summaries), 0) << std::get<1>(with_summaries);
  EXPECT_TRUE(
      testing::Contains(std::get<1>(with_summaries), "2 passed, 0 failed"))
      << std::get<1>(with_summaries);
  EXPECT_TRUE(testing::Contains(std::get<2>(with_summaries), "Sweep: s"))
      << std::get<2>(with_summaries);
  fs::remove(dir.File("r/s/summary.json"));
  fs::remove(dir.File("r/s/summary.csv"));
  EXPECT_EQ(both(), with_summaries);
}

TEST(CliCheckTest, ExitCodesPassFailMissingAndBadInput) {
  TempDir dir;
  ASSERT_EQ(
      RunCli(dir, std::string("run ") + kExperiment + " --out " + dir.File("r"))
          .code,
      0);
  auto check = [&](const std::string& thresholds) {
    return RunCli(
        dir, "check " + dir.Write("t.json", thresholds) + " " + dir.File("r"));
  };
  Cli pass = check(R"({"checks": [{"experiment": "spring_1dof_impedance",
                                   "metric": "steady_error", "max": 21}]})");
  EXPECT_EQ(pass.code, 0) << pass.out << pass.err;
  EXPECT_NE(pass.out.find("1 passed, 0 failed"), std::string::npos) << pass.out;
  Cli fail = check(R"({"checks": [{"experiment": "spring_1dof_impedance",
                                   "metric": "steady_error", "max": 19}]})");
  EXPECT_EQ(fail.code, 1);
  EXPECT_NE(fail.out.find("0 passed, 1 failed"), std::string::npos) << fail.out;
  Cli missing =
      check(R"({"checks": [{"experiment": "paper_a/t1_adaptive", "metric": "ah",
                                      "max": 1}]})");
  EXPECT_EQ(missing.code, 1);
  Cli bad =
      check(R"({"checks": [{"experiment": "x", "metric": "ah", "maxx": 1}]})");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("checks.0.maxx"), std::string::npos) << bad.err;
}

TEST(CliTest, TableTimingAddsEachVariantsComputeTime) {
  TempDir dir;
  const std::string file = dir.Write("s.json", std::string(R"({"base": ")") +
                                                   ORTHOLAB_TEST_SOURCE_DIR +
                                                   "/" + kExperiment + R"(",
      "sweep": {"grid": {"controller.kd": [400, 800]}},
      "pivot": {"rows": "controller.kd"}})");
  const std::string out = dir.File("s");
  Cli sweep =
      RunCli(dir, "sweep " + file +
                      " --set duration=0.2 --jobs 1 --quiet --out " + out);
  ASSERT_EQ(sweep.code, 0) << sweep.err;
  // Without --timing: the sweep's own pivot; with it, a row per variant.
  Cli pivot = RunCli(dir, "table " + out);
  ASSERT_EQ(pivot.code, 0) << pivot.err;
  EXPECT_EQ(pivot.out.find("compute_p99_us"), std::string::npos) << pivot.out;
  Cli t = RunCli(dir, "table " + out + " --timing --metric ah --format csv");
  ASSERT_EQ(t.code, 0) << t.err;
  const std::vector<std::string> lines = testing::Lines(t.out);
  ASSERT_EQ(lines.size(), 3u) << t.out;
  EXPECT_EQ(lines[0],
            "id,status,ah,compute_p50_us,compute_p99_us,compute_max_us,"
            "period_us,over_period,realtime_factor");
  for (size_t r = 1; r < lines.size(); ++r) {
    std::vector<std::string> cells;
    std::stringstream row(lines[r]);
    for (std::string c; std::getline(row, c, ',');) cells.push_back(c);
    ASSERT_EQ(cells.size(), 9u) << lines[r];
    EXPECT_EQ(cells[1], "ok");
    const double p50 = std::stod(cells[3]), p99 = std::stod(cells[4]),
                 max = std::stod(cells[5]);
    EXPECT_GT(p50, 0.0) << lines[r];
    EXPECT_LE(p50, p99) << lines[r];
    EXPECT_LE(p99, max) << lines[r];
    EXPECT_EQ(cells[6], "1000") << lines[r];  // the timestep: every step
    EXPECT_GE(std::stol(cells[7]), 0) << lines[r];
  }
  // A pivot reads summary.json, which holds no timing.
  Cli rows = RunCli(dir, "table " + out + " --timing --rows controller.kd");
  EXPECT_EQ(rows.code, 2);
  EXPECT_NE(rows.err.find("--timing"), std::string::npos) << rows.err;
}

// bench run's report (its fields and their consistency, not its speed): a
// short run, with the 10x longer one for memory.
TEST(CliBenchTest, BenchRunReportsBothRunsAgainstTheEngine) {
  TempDir dir;
  Cli r = RunCli(dir, "bench run --duration 0.5 --repeats 1 --memory-factor 2");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["experiment"], "spring_1dof_impedance");
  EXPECT_EQ(j["steps"], 500);  // 0.5 s at the MJCF's 1 ms
  EXPECT_EQ(j["large_duration_s"], 1.0);
  const std::string baseline = j["baseline"];
  EXPECT_TRUE(baseline.rfind("mujoco-testspeed", 0) == 0 ||
              baseline.rfind("bare mj_step loop", 0) == 0)
      << baseline;
  for (const char* run : {"run", "trace"}) {
    const std::string p = run;
    const double wall = j[p + "_wall_s"], rate = j[p + "_steps_per_s"];
    EXPECT_GT(wall, 0.0) << p;
    EXPECT_DOUBLE_EQ(rate, 500 / wall) << p;
    EXPECT_DOUBLE_EQ(j[p + "_ratio"].get<double>(),
                     rate / j["baseline_steps_per_s"].get<double>())
        << p;
    EXPECT_GT(j[p + "_max_rss_kb"].get<long>(), 0) << p;
    EXPECT_GT(j[p + "_minor_faults"].get<long>(), 0) << p;
  }
  EXPECT_GT(j["baseline_steps_per_s"].get<double>(), 0.0);
  EXPECT_GT(j["baseline_max_rss_kb"].get<long>(), 0);
  EXPECT_GT(j["baseline_minor_faults"].get<long>(), 0);
  EXPECT_GT(j["large_run_max_rss_kb"].get<long>(), 0);
  EXPECT_GT(j["large_run_minor_faults"].get<long>(), 0);
  EXPECT_TRUE(j.contains("versions"));
}

// bench sweep runs the axis it is given (a short experiment, 2 variants),
// and refuses an axis without a range.
TEST(CliBenchTest, BenchSweepTimesTheGivenAxis) {
  TempDir dir;
  Cli r =
      RunCli(dir,
             "bench sweep --experiment experiments/spring_1dof_impedance.json"
             " --axis controller.bd=80:120 --variants 2 --memory-factor 1");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["axis"], "controller.bd=80:120");
  EXPECT_EQ(j["variants"], 2);
  const double one = j["jobs1_wall_s"], two = j["jobs2_wall_s"];
  EXPECT_GT(one, 0.0);
  EXPECT_DOUBLE_EQ(j["speedup_2_vs_1"].get<double>(), one / two);
  EXPECT_FALSE(j.contains("large_variants"));

  // Against a baseline binary (here the same one): both ratios at once.
  Cli base = RunCli(
      dir, std::string("bench sweep --experiment "
                       "experiments/spring_1dof_impedance.json --axis "
                       "controller.bd=80:120 --variants 2 --memory-factor 1 "
                       "--repeats 2 --baseline ") +
               ORTHOLAB_BINARY);
  ASSERT_EQ(base.code, 0) << base.err;
  const auto b = nlohmann::json::parse(base.out);
  EXPECT_EQ(b["repeats"], 2);
  EXPECT_EQ(b["baseline"], ORTHOLAB_BINARY);
  EXPECT_GT(b["baseline_jobs2_wall_s"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(b["jobs2_vs_baseline"].get<double>(),
                   b["jobs2_wall_s"].get<double>() /
                       b["baseline_jobs2_wall_s"].get<double>());
  EXPECT_GT(b["speedup_2_vs_1"].get<double>(), 0.0);

  Cli bad = RunCli(dir, "bench sweep --axis controller.bd");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--axis"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("PATH=LO:HI"), std::string::npos) << bad.err;
}

// bench sweep's scale figures: the --jobs 2 sweep's output on disk (the
// store, the plan and the summary pair), its throughput and CPU beyond the
// simulation, the memory of the parent and its workers, and one shard of a
// 10^6-variant plan.
TEST(CliBenchTest, BenchSweepReportsTheScaleFigures) {
  TempDir dir;
  Cli r =
      RunCli(dir,
             "bench sweep --experiment experiments/spring_1dof_impedance.json"
             " --variants 4 --memory-factor 1 --duration 0.01 --shard-start");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["duration_s"], 0.01);
  // The store layout: the folder, sweep.json, the summary pair and the
  // store with its WAL and shared-memory files, whatever the variant count.
  EXPECT_EQ(j["jobs2_fs_entries"], 7);
  EXPECT_GT(j["jobs2_disk_bytes"].get<long>(), 4 * 1000);
  EXPECT_DOUBLE_EQ(j["jobs2_variants_per_s"].get<double>(),
                   4 / j["jobs2_wall_s"].get<double>());
  EXPECT_GT(j["simulation_ms_per_variant"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(j["jobs2_overhead_ms_per_variant"].get<double>(),
                   1e3 * (j["jobs2_cpu_s"].get<double>() / 4) -
                       j["simulation_ms_per_variant"].get<double>());
  EXPECT_GT(j["jobs2_parent_max_rss_kb"].get<long>(), 0);
  EXPECT_GT(j["jobs2_workers_max_rss_kb"].get<long>(), 0);
  EXPECT_EQ(j["shard_plan_variants"], 1000000);
  EXPECT_EQ(j["shard_variants"], 10);
  EXPECT_GT(j["shard_wall_s"].get<double>(), 0.0);
  EXPECT_GT(j["shard_parent_max_rss_kb"].get<long>(), 0);

  for (const char* axis : {"controller.bd", "controller.kd=1:2"}) {
    Cli bad = RunCli(
        dir, std::string("bench sweep --shard-start --shard-axis ") + axis);
    EXPECT_EQ(bad.code, 2) << axis;
    EXPECT_NE(bad.err.find("--shard-axis"), std::string::npos) << bad.err;
  }
}

// bench mpc's report on a few captured QPs of the 2-joint experiment (its
// fields and their consistency, not its speed): both timings of the same
// solves, the tight-solve accuracy, ALGLIB on one sample.
TEST(CliBenchTest, BenchMpcReportsTheSolvesBothWays) {
  TempDir dir;
  Cli r = RunCli(dir,
                 "bench mpc --steps 20 --repeats 1 --alglib-samples 1"
                 " --closed-loop-duration 0.01 --experiment-all \"\""
                 " --per-qp");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["problems"].size(), 1u);
  const auto& p = j["problems"][0];
  EXPECT_EQ(p["joints"], 2);
  EXPECT_EQ(p["qps"], 20);
  const auto& ric = p["riccati_ipm"];
  EXPECT_EQ(ric["solved"], 20);
  for (const auto* t : {&ric, &ric["in_place"]}) {
    const double median = (*t)["median_us"], max = (*t)["max_us"];
    EXPECT_GT(median, 0.0);
    EXPECT_GE(max, median);
  }
  // The cold first solve iterates; most later ones finish from the last
  // active set with no interior-point iteration.
  EXPECT_GT(ric["mean_iterations"].get<double>(), 0.0);
  EXPECT_GT(ric["active_set_finishes"].get<int>(), 10);
  EXPECT_LT(ric["active_set_finishes"].get<int>(), 20);
  // The polish's and finish's rounds per QP and the full sweeps they cost:
  // a round factors at most one, the first round of a solve a full one.
  const auto& rounds = ric["polish_rounds"];
  EXPECT_GT(rounds["mean"].get<double>(), 1.0);
  EXPECT_GE(rounds["max"].get<double>(), rounds["p99"].get<double>());
  EXPECT_GE(rounds["mean_factorisations"].get<double>(), 1.0);
  EXPECT_LE(rounds["mean_factorisations"].get<double>(),
            rounds["mean"].get<double>());
  // Local rounds are failed rounds: a polish's last round checks every row.
  EXPECT_GE(rounds["mean_local"].get<double>(), 0.0);
  EXPECT_LT(rounds["mean_local"].get<double>(), rounds["mean"].get<double>());
  EXPECT_LT(rounds["max_local"].get<double>(), rounds["max"].get<double>());
  // --per-qp: each QP's solve; the summaries above are of these.
  const auto& per_qp = ric["per_qp"];
  ASSERT_EQ(per_qp.size(), 20u);
  double max_us = 0.0, rounds_sum = 0.0;
  int finishes = 0;
  for (const auto& q : per_qp) {
    max_us = std::max(max_us, q["us"].get<double>());
    rounds_sum += q["rounds"].get<double>();
    finishes += q["iterations"].get<int>() == 0;
    EXPECT_LE(q["local_rounds"].get<double>(), q["rounds"].get<double>());
    EXPECT_GE(q["factored_stages"].get<double>(), 0.0);
  }
  EXPECT_EQ(max_us, ric["max_us"].get<double>());
  EXPECT_DOUBLE_EQ(rounds_sum / 20.0, rounds["mean"].get<double>());
  EXPECT_EQ(finishes, ric["active_set_finishes"].get<int>());
  // The kernels' flops are those of the stages factored and the vector
  // passes run: at least the polish's factorisations' (the interior
  // point's and the passes come on top), and each path has a rate.
  const auto& flops = ric["flops"];
  EXPECT_GT(flops["full_sweep_kflop"].get<double>(), 0.0);
  EXPECT_GT(flops["mean_kflop"].get<double>(),
            rounds["mean_factorisations"].get<double>() *
                flops["full_sweep_kflop"].get<double>());
  EXPECT_GT(flops["gflops_per_s"].get<double>(), 0.0);
  ASSERT_FALSE(ric["kernel_paths"].empty());
  for (const auto& [isa, path] : ric["kernel_paths"].items()) {
    EXPECT_GT(path["flops"]["gflops_per_s"].get<double>(), 0.0) << isa;
    // The factorisation alone: a full sweep's flops at a positive rate.
    EXPECT_EQ(path["sweep"]["kflop"], flops["full_sweep_kflop"]) << isa;
    EXPECT_GT(path["sweep"]["gflops_per_s"].get<double>(), 0.0) << isa;
  }
  EXPECT_EQ(ric["first_dtau_vs_tight_solve"]["solved"], 20);
  EXPECT_EQ(p["alglib"]["solved"], 1);
  EXPECT_LT(p["alglib"]["max_objective_rel_diff"].get<double>(), 1e-6);
  EXPECT_EQ(p["closed_loop"]["steps"], 10);
}

// A run that does not render maps neither OSMesa nor the LLVM it pulls in:
// the binary does not link them (they are dlopen'ed when rendering).
TEST(CliTest, TheBinaryDoesNotLinkTheRenderingLibraries) {
  TempDir dir;
  // The dynamic loader lists what it maps at start, without running main.
  Cli r = RunCli(dir, "", "LD_TRACE_LOADED_OBJECTS=1");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("libmujoco"), std::string::npos) << r.out;
  for (const char* lib : {"libOSMesa", "libLLVM", "libEGL", "libGL"})
    EXPECT_EQ(r.out.find(lib), std::string::npos) << lib << "\n" << r.out;
}

}  // namespace
}  // namespace ortholab
