// Hostile input end to end (issue 16): each case ran the shipped binary into
// a crash (exit 139), an internal error (exit 4), a silent misreading or an
// unbounded read. Each must now be bad input: exit 2 and one short line
// naming the file or the flag.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using testing::Cli;
using testing::ReadAll;
using testing::RunCli;
using testing::TempDir;

const char* kExperiment = "experiments/spring_1dof_impedance.json";

// The shipped spring spec, its model by absolute path so a copy runs from
// anywhere, as text with `duration` replaced by `duration_text`.
std::string SpringWith(const std::string& duration_text) {
  nlohmann::json spec = nlohmann::json::parse(ReadAll(kExperiment));
  spec["model"] = fs::absolute("mjcf/spring_1dof.xml").string();
  spec["duration"] = 987654.25;
  std::string text = spec.dump();
  text.replace(text.find("987654.25"), 9, duration_text);
  return text;
}

std::string Deep(int levels) {
  return std::string(levels, '[') + std::string(levels, ']');
}

// Exit 2 and one line on stderr, holding every one of `parts`, short
// whatever the input held; nothing written under out/.
void ExpectBadInput(const TempDir& dir, const Cli& r,
                    std::initializer_list<std::string> parts) {
  EXPECT_EQ(r.code, 2) << r.err.substr(0, 500);
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line";
  EXPECT_LT(r.err.size(), 1200u) << r.err.substr(0, 500);
  for (const auto& p : parts)
    EXPECT_NE(r.err.find(p), std::string::npos) << p << "\n" << r.err;
  EXPECT_FALSE(fs::exists(dir.File("out"))) << "bad input left output";
}

// Bug 3: 100000 levels in a spec, 65536 through --set, and in sweep grid
// values (a file's and --grid's) crashed with exit 139.
TEST(HostileInputTest, DeepNestingIsExitTwo) {
  TempDir dir;
  const std::string spec = dir.Write("deep.json", SpringWith(Deep(100000)));
  ExpectBadInput(dir, RunCli(dir, "run " + spec + " --out " + dir.File("out")),
                 {spec + ": duration.0.0.", "nested deeper than 100 levels",
                  "line 1, column"});

  const std::string ok = dir.Write("ok.json", SpringWith("0.5"));
  const std::string brackets(65536, '[');
  ExpectBadInput(dir,
                 RunCli(dir, "run " + ok + " --set 'duration=" + brackets +
                                 "' --out " + dir.File("out")),
                 {"--set duration=[[[", "nested deeper than 100 levels"});
  ExpectBadInput(dir,
                 RunCli(dir, "sweep " + ok + " --grid 'duration=" + brackets +
                                 "' --quiet --out " + dir.File("out")),
                 {"--grid duration=[[[", "nested deeper than 100 levels"});
  const std::string sweep =
      dir.Write("sweep.json", "{\"base\": \"" + ok +
                                  "\", \"sweep\": {\"grid\": {\"duration\": [" +
                                  Deep(100000) + "]}}}");
  ExpectBadInput(
      dir, RunCli(dir, "sweep " + sweep + " --quiet --out " + dir.File("out")),
      {sweep + ": sweep.grid.duration.0.0.", "nested deeper than 100 levels"});
}

// Bug 5: 1e999 exited 4 with nlohmann's raw text and no file name.
TEST(HostileInputTest, NumberOverflowIsExitTwoWithFileLineAndColumn) {
  TempDir dir;
  const std::string spec = dir.Write("big.json", SpringWith("1e999"));
  ExpectBadInput(
      dir, RunCli(dir, "run " + spec + " --out " + dir.File("out")),
      {spec + ": duration: number out of range at line 1, column ", "'1e999'"});
  const std::string ok = dir.Write("ok.json", SpringWith("0.5"));
  ExpectBadInput(dir,
                 RunCli(dir, "run " + ok + " --set duration=1e999 --out " +
                                 dir.File("out")),
                 {"--set duration=1e999: duration: number out of range"});
  const std::string sweep = dir.Write(
      "sweep.json", "{\"base\": \"" + ok +
                        "\",\n \"sweep\": {\"grid\": {\"duration\": [1, "
                        "1e999]}}}");
  ExpectBadInput(
      dir, RunCli(dir, "sweep " + sweep + " --quiet --out " + dir.File("out")),
      {sweep + ": sweep.grid.duration.1: number out of range at line 2"});
  const std::string thresholds = dir.Write(
      "thresholds.json",
      R"({"checks": [{"experiment": "x", "metric": "ah", "max": 1e999}]})");
  ExpectBadInput(dir, RunCli(dir, "check " + thresholds + " " + dir.path()),
                 {thresholds + ": checks.0.max: number out of range"});
  // A result read back by check.
  const std::string result = dir.Write(
      "res/run/result.json",
      R"({"experiment": "x", "status": "ok", "metrics": {"ah": 1e999}})");
  const std::string good = dir.Write(
      "good.json", R"({"checks": [{"experiment": "x", "status": "ok"}]})");
  ExpectBadInput(dir, RunCli(dir, "check " + good + " " + dir.File("res")),
                 {result + ": metrics.ah: number out of range at line 1"});
}

// Duplicate keys were silently last-wins.
TEST(HostileInputTest, DuplicateKeyIsExitTwo) {
  TempDir dir;
  const std::string spec =
      dir.Write("dup.json", SpringWith("0.5, \n\"duration\": 4"));
  ExpectBadInput(dir, RunCli(dir, "run " + spec + " --out " + dir.File("out")),
                 {spec + ": duration: duplicate key at line 2, column 1"});
}

// A folder, a FIFO or /dev/zero: a misleading message or a read without end.
TEST(HostileInputTest, NonRegularFilesAreNamedAndNotRead) {
  TempDir dir;
  fs::create_directories(dir.File("folder.json"));
  ExpectBadInput(dir,
                 RunCli(dir, "run " + dir.File("folder.json") + " --out " +
                                 dir.File("out")),
                 {"folder.json: is a directory, expected a file"});
  const std::string fifo = dir.File("fifo.json");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  ExpectBadInput(dir, RunCli(dir, "run " + fifo + " --out " + dir.File("out")),
                 {"fifo.json: is not a regular file (it is a FIFO)"});
  ExpectBadInput(dir, RunCli(dir, "check /dev/zero " + dir.path()),
                 {"/dev/zero: is not a regular file (it is a character "
                  "device)"});
  ExpectBadInput(dir, RunCli(dir, "metrics /dev/zero --signal y --reference 1"),
                 {"/dev/zero: is not a regular file"});
}

// A 10 MB string was echoed whole into the error line.
TEST(HostileInputTest, HugeValueIsCutInTheMessage) {
  TempDir dir;
  const std::string spec = dir.Write(
      "long.json", SpringWith("\"" + std::string(10'000'000, 'x') + "\""));
  ExpectBadInput(dir, RunCli(dir, "run " + spec + " --out " + dir.File("out")),
                 {"duration: expected a number, got string \"xxx",
                  "\"... (10000000 bytes)"});
}

// Bug 6: nan/inf in a csv reference ran and ended diverged (exit 3).
TEST(HostileInputTest, NonFiniteCsvReferenceIsExitTwoWithFileAndLine) {
  TempDir dir;
  const std::string csv = dir.Write("ref.csv", "t,y\n0,0\n1,40\n2,nan\n");
  nlohmann::json spec = nlohmann::json::parse(SpringWith("3"));
  spec["reference"] = {{"type", "csv"}, {"file", csv}, {"column", "y"}};
  const std::string file = dir.Write("csv.json", spec.dump());
  ExpectBadInput(dir, RunCli(dir, "run " + file + " --out " + dir.File("out")),
                 {file + ": reference.file: " + csv +
                  ":4: column 'y' is nan, expected a finite number"});
}

// A 300-byte name exited 4 (the folder could not be made); a newline in it
// made a folder with a newline.
TEST(HostileInputTest, NamesThatCannotBeFoldersAreExitTwo) {
  TempDir dir;
  const std::string ok = dir.Write("ok.json", SpringWith("0.5"));
  ExpectBadInput(
      dir,
      RunCli(dir, "run " + ok + " --set name=" + std::string(300, 'n') +
                      " --out " + dir.File("out")),
      {"--set name=nnn",
       ": name: expected a name of at most 200 "
       "bytes"});
  ExpectBadInput(
      dir,
      RunCli(dir, "run " + ok + " --set \"name=$(printf 'a\\nb')\"" +
                      " --out " + dir.File("out")),
      {": name: expected a name without control characters", "\"a\\nb\""});
}

// --set errors blamed the spec file; --set PATH=null silently meant the
// default.
TEST(HostileInputTest, SetErrorsNameTheFlag) {
  TempDir dir;
  const std::string ok = dir.Write("ok.json", SpringWith("0.5"));
  ExpectBadInput(
      dir,
      RunCli(dir, "run " + ok + " --set duration=abc --out " + dir.File("out")),
      {"error: --set duration=abc: duration: expected a number, "
       "got string \"abc\" (--set applied to " +
       ok + ")"});
  ExpectBadInput(dir,
                 RunCli(dir, "run " + ok + " --set controller.kd=null --out " +
                                 dir.File("out")),
                 {"--set controller.kd=null: controller.kd: expected a "
                  "number, got null"});
  // A nullable field takes null.
  Cli r = RunCli(dir, "run " + ok + " --set timestep=null --print-spec");
  EXPECT_EQ(r.code, 0) << r.err;
}

// --- Second pass (issue 28): what plugins and output folders could do.

std::string TestPlugin(const std::string& name) {
  return std::string(ORTHOLAB_TEST_PLUGIN_DIR) + "/libortholab_test_" + name +
         ".so";
}

// The spring spec (0.05 s) driven by controller `type`.
std::string SpringDrivenBy(const std::string& type) {
  nlohmann::json spec = nlohmann::json::parse(SpringWith("0.05"));
  spec["controller"] = {{"type", type}};
  return spec.dump();
}

// A plugin that changes the working directory while it loads and in its
// controller's Reset: the spec named relative to the working folder is still
// read there, and the results go where --out said.
TEST(HostileInputTest, APluginThatChangesTheWorkingFolderRedirectsNothing) {
  TempDir dir;
  dir.Write("work/spec.json", SpringDrivenBy("chdir_probe"));
  fs::create_directories(dir.File("elsewhere"));
  const std::string env = "cd " + dir.File("work") +
                          " && ORTHOLAB_TEST_CHDIR=" + dir.File("elsewhere");
  const std::string plugin = " --plugin " + TestPlugin("chdir_plugin");
  Cli run = RunCli(dir, "run spec.json --out out" + plugin, env);
  EXPECT_EQ(run.code, 0) << run.err;
  EXPECT_TRUE(
      fs::exists(dir.File("work/out/spring_1dof_impedance/result.json")));
  Cli sweep = RunCli(
      dir,
      "sweep spec.json --grid controller.type=chdir_probe --out sw --quiet" +
          plugin,
      env);
  EXPECT_EQ(sweep.code, 0) << sweep.err;
  EXPECT_TRUE(fs::exists(dir.File("work/sw/summary.csv")));
  EXPECT_TRUE(fs::is_empty(dir.File("elsewhere")));
}

// A plugin controller's exception text (terminal escapes, newlines, bytes
// that are not UTF-8, 4 kB) from its config reader, Reset and Compute
// reaches stderr and result.json as one bounded line.
TEST(HostileInputTest, APluginsExceptionTextIsOneBoundedLine) {
  TempDir dir;
  const std::string plugin = " --plugin " + TestPlugin("hostile_text_plugin");
  auto one_safe_line = [](const Cli& r, const std::string& part) {
    ASSERT_FALSE(r.err.empty());
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line";
    EXPECT_EQ(r.err.find_first_of("\x1b\x07\r"), std::string::npos);
    EXPECT_LT(r.err.size(), 2500u);  // an InputError's message: 2048 bytes
    EXPECT_NE(r.err.find(part), std::string::npos) << r.err.substr(0, 300);
  };
  for (const char* where : {"config", "reset"}) {
    const std::string spec =
        dir.Write(std::string(where) + ".json",
                  SpringDrivenBy(std::string("hostile_") + where));
    Cli r = RunCli(dir, "run " + spec + " --out " + dir.File("out") + plugin);
    EXPECT_EQ(r.code, 2) << r.err.substr(0, 300);
    one_safe_line(r, std::string(where) +
                         " failed\\n\\x1b[2J\\x1b]0;owned\\x07\\r\\xffzzz");
  }
  const std::string spec =
      dir.Write("compute.json", SpringDrivenBy("hostile_compute"));
  Cli r = RunCli(dir, "run " + spec + " --out " + dir.File("out") + plugin);
  EXPECT_EQ(r.code, 3) << r.err.substr(0, 300);
  one_safe_line(r, "compute failed\\n\\x1b[2J");
  EXPECT_LT(r.err.size(), 1300u);
  const nlohmann::json result = nlohmann::json::parse(
      ReadAll(dir.File("out/spring_1dof_impedance/result.json")));
  const std::string message = result["message"];
  EXPECT_NE(message.find("compute failed\\n\\x1b[2J"), std::string::npos)
      << message.substr(0, 200);
  EXPECT_LT(message.size(), 1100u);
}

// sweep --out DIR where DIR holds the user's own sweep.json: refused (exit
// 2, naming the file and --out), with or without --force, the file kept.
TEST(HostileInputTest, SweepIntoTheFolderOfItsOwnSweepFileIsRefused) {
  TempDir dir;
  nlohmann::json spec = nlohmann::json::parse(SpringWith("0.05"));
  spec["sweep"] = {{"grid", {{"controller.kd", {700, 800}}}}};
  const std::string file = dir.Write("mine/sweep.json", spec.dump());
  for (const char* force : {"", " --force"}) {
    Cli r = RunCli(dir, "sweep " + file + " --out " + dir.File("mine") + force);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_EQ(r.err.rfind("error: --out: " + dir.File("mine") + " holds " +
                              fs::canonical(file).string(),
                          0),
              0u)
        << r.err;
    EXPECT_EQ(ReadAll(file), spec.dump());
    EXPECT_EQ(std::distance(fs::directory_iterator(dir.File("mine")),
                            fs::directory_iterator()),
              1);
  }
}

}  // namespace
}  // namespace ortholab
