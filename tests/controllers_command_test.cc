// `ortholab controllers [TYPE] [--json] [--check] [--plugin PATH]` through
// the binary: the listing, one type's fields, the contract, exit codes.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::ReadAll;
using testing::TempDir;

using testing::Cli;
using testing::RunCli;

int Lines(const std::string& s) {
  return static_cast<int>(std::count(s.begin(), s.end(), '\n'));
}

TEST(ControllersCommandTest, ListsEveryTypeWithItsSource) {
  TempDir dir;
  Cli r = RunCli(dir, "controllers");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("type ", 0), 0u) << r.out;
  for (const char* type :
       {"impedance ", "adaptive_impedance ", "pid3 ", "admittance ", "mpc "}) {
    EXPECT_NE(r.out.find(std::string("\n") + type), std::string::npos) << type;
  }
  EXPECT_NE(r.out.find("built-in  fixed position-based impedance"),
            std::string::npos)
      << r.out;
  r = RunCli(dir, "controllers --json");
  ASSERT_EQ(r.code, 0) << r.err;
  json list = json::parse(r.out);
  ASSERT_GE(list.size(), 5u);
  EXPECT_EQ(list[0]["type"], "impedance");
  EXPECT_EQ(list[0]["source"], "built-in");
}

TEST(ControllersCommandTest, OneTypesFieldsAsTextAndJson) {
  TempDir dir;
  Cli r = RunCli(dir, "controllers impedance");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("impedance: fixed position-based impedance", 0), 0u);
  EXPECT_NE(r.out.find("source: built-in\n"), std::string::npos);
  EXPECT_NE(r.out.find("\nfield "), std::string::npos) << r.out;
  // name, type, default, unit, range, doc.
  EXPECT_NE(r.out.find("\nkd "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" 800.0 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("target stiffness k_d"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\nperiod_s "), std::string::npos) << r.out;

  r = RunCli(dir, "controllers impedance --json");
  ASSERT_EQ(r.code, 0) << r.err;
  // Keys in a fixed order, the same on every run.
  EXPECT_EQ(r.out.find("\"type\""), r.out.find('"'));
  EXPECT_LT(r.out.find("\"summary\""), r.out.find("\"source\""));
  EXPECT_LT(r.out.find("\"source\""), r.out.find("\"fields\""));
  json doc = json::parse(r.out);
  EXPECT_EQ(doc["type"], "impedance");
  EXPECT_EQ(doc["source"], "built-in");
  bool found = false;
  for (const auto& f : doc["fields"]) {
    if (f["name"] != "kd") continue;
    found = true;
    EXPECT_EQ(f["type"], "number");
    EXPECT_EQ(f["default"], 800.0);
    EXPECT_EQ(f["unit"], "N/m");
    EXPECT_EQ(f["range"], ">= 0");
    EXPECT_FALSE(f["doc"].get<std::string>().empty());
  }
  EXPECT_TRUE(found) << r.out;
  EXPECT_EQ(RunCli(dir, "controllers impedance --json").out, r.out);
}

TEST(ControllersCommandTest, UnknownTypeExitsTwoListingTheKnownOnes) {
  TempDir dir;
  Cli r = RunCli(dir, "controllers pidd");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(Lines(r.err), 1) << r.err;
  EXPECT_EQ(r.err.rfind("error: unknown controller type 'pidd'", 0), 0u)
      << r.err;
  EXPECT_NE(r.err.find("pid3"), std::string::npos) << r.err;
  EXPECT_EQ(RunCli(dir, "controllers pidd --check").code, 2);
}

TEST(ControllersCommandTest, CheckRunsTheContractOnTheExample) {
  TempDir dir;
  Cli r = RunCli(dir, "controllers pid3 --check");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_EQ(r.out.rfind("pid3 (built-in)\n", 0), 0u) << r.out;
  EXPECT_NE(r.out.find("  ok      finite output\n"), std::string::npos);
  EXPECT_NE(r.out.find("  ok      no writes past the actuator count\n"),
            std::string::npos);
  EXPECT_EQ(r.out.find("FAILED"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("pid3: 10 of 10 checks passed"), std::string::npos);

  r = RunCli(dir, "controllers impedance --check --json");
  ASSERT_EQ(r.code, 0) << r.err;
  json doc = json::parse(r.out);
  ASSERT_EQ(doc.size(), 1u);
  EXPECT_EQ(doc[0]["ok"], true);
  EXPECT_EQ(doc[0]["checks"].size(), 10u);
}

TEST(ControllersCommandTest, BadPluginIsOneLineExitTwo) {
  TempDir dir;
  dir.Write("fake.so", "not a library\n");
  for (const std::string& args :
       {"controllers --plugin " + dir.File("missing.so"),
        "controllers --plugin " + dir.File("fake.so"),
        "inspect mjcf/spring_1dof.xml --plugin " + dir.File("fake.so")}) {
    Cli r = RunCli(dir, args);
    EXPECT_EQ(r.code, 2) << args;
    EXPECT_EQ(Lines(r.err), 1) << args << ": " << r.err;
    EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
}

#ifdef ORTHOLAB_TEST_PLUGIN_DIR
TEST(ControllersCommandTest, PluginTypesAreListedDocumentedAndChecked) {
  TempDir dir;
  const std::string plugin = std::string(ORTHOLAB_TEST_PLUGIN_DIR) +
                             "/libortholab_test_good_plugin.so";
  ASSERT_TRUE(fs::exists(plugin)) << plugin;
  // Relative to the current folder, and loaded once when named twice.
  const std::string relative = fs::relative(plugin).string();
  Cli r = RunCli(dir, "controllers --plugin " + relative + " --plugin " +
                          plugin + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  json list = json::parse(r.out);
  int gain = 0;
  for (const auto& e : list) {
    if (e["type"] != "test_gain") continue;
    ++gain;
    EXPECT_EQ(e["source"], fs::canonical(plugin).string());
  }
  EXPECT_EQ(gain, 1) << r.out;
  r = RunCli(dir, "controllers test_gain --plugin " + plugin);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("gain_mpNs"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("m/(N s)"), std::string::npos) << r.out;
  r = RunCli(dir, "controllers test_gain --check --plugin " + plugin);
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  // Without the plugin the type is unknown.
  EXPECT_EQ(RunCli(dir, "controllers test_gain").code, 2);
}
#endif

}  // namespace
}  // namespace ortholab
