// The registry and controller plugins: the test plugins in tests/plugins/
// are loaded into this process (loading is once per process and cannot be
// undone, so each test only loads what it needs and asserts what loading
// adds), and end to end through the binary.
#include "controllers/registry.h"

#include <gtest/gtest.h>
#include <ortholab/version.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "controllers/impedance.h"
#include "controllers/plugins.h"
#include "core/error.h"
#include "core/text.h"
#include "experiment/contract.h"
#include "experiment/runner.h"
#include "experiment/spec.h"
#include "plant/plant.h"
#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using testing::ReadAll;
using testing::TempDir;

std::string PluginPath(const std::string& name) {
  return std::string(ORTHOLAB_TEST_PLUGIN_DIR) + "/libortholab_test_" + name +
         ".so";
}

// The message of the InputError LoadPlugin throws, or "" when none.
std::string LoadError(const std::string& path) {
  try {
    LoadPlugin(path);
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    return e.message();
  }
  return "";
}

bool HasType(const std::string& type) {
  return FindController(type) != nullptr;
}

TEST(RegistryTest, BuiltinsComeFirstAndSayTheirSource) {
  std::vector<ControllerEntry> entries = ControllerRegistry();
  ASSERT_GE(entries.size(), 5u);
  std::vector<std::string> first;
  for (size_t i = 0; i < 5; ++i) {
    first.push_back(entries[i].type);
    EXPECT_EQ(entries[i].source, "built-in");
    EXPECT_FALSE(entries[i].fields.empty()) << entries[i].type;
  }
  EXPECT_EQ(first, (std::vector<std::string>{"impedance", "adaptive_impedance",
                                             "pid3", "admittance", "mpc"}));
}

TEST(RegistryTest, NestErrorPathPrefixesRelativePathsOnly) {
  EXPECT_EQ(NestErrorPath("inner", "joints.1"), "inner.joints.1");
  EXPECT_EQ(NestErrorPath("inner", ""), "inner");
  // One convention: every path is relative to the caller's config.
  EXPECT_EQ(NestErrorPath("inner", "timestep"), "inner.timestep");
}

// A controller whose Reset throws an InputError at a given path (or, with
// `runtime`, a std::runtime_error) with `message`.
class ThrowingReset : public Controller {
 public:
  explicit ThrowingReset(std::string path, std::string message = "cannot bind",
                         bool runtime = false)
      : path_(std::move(path)),
        message_(std::move(message)),
        runtime_(runtime) {}
  void Reset(const PlantView&) override {
    if (runtime_) throw std::runtime_error(message_);
    throw InputError("", path_, message_);
  }
  void Compute(const Observation&, const std::vector<double>&, double,
               double*) override {}
  int reference_size() const override { return 0; }

 private:
  std::string path_, message_;
  bool runtime_;
};

TEST(RegistryTest, ResetControllerPutsTheControllersPathsUnderItsSpec) {
  ModelPtr model = LoadModelFromString("<mujoco/>");
  Plant plant(model.get());
  auto error_of = [&](const std::string& thrown) {
    ThrowingReset c(thrown);
    return testing::ErrorOf([&] { ResetController(c, plant, "spec.json"); });
  };
  InputError e = error_of("joints.1");
  EXPECT_EQ(e.file(), "spec.json");
  EXPECT_EQ(e.path(), "controller.joints.1");
  EXPECT_EQ(e.message(), "cannot bind");
  EXPECT_EQ(error_of("").path(), "controller");
  // No other convention: a path is always the controller's own.
  EXPECT_EQ(error_of("gain").path(), "controller.gain");
  // The spec file is kept when none is given.
  ThrowingReset c("x");
  EXPECT_EQ(testing::ErrorOf([&] { ResetController(c, plant, ""); }).path(),
            "controller.x");
}

TEST(RegistryTest, ResetControllerBoundsTheControllersText) {
  // Any exception text of a controller's (a plugin's) Reset reaches stderr
  // and result.json as one bounded line: control characters and bytes that
  // are not UTF-8 escaped (an InputError bounds its parts itself).
  ModelPtr model = LoadModelFromString("<mujoco/>");
  Plant plant(model.get());
  const std::string hostile =
      "bad\n\x1b]0;title\x07\xfe" + std::string(3000, 'y');
  ThrowingReset runtime("", hostile, true);
  try {
    ResetController(runtime, plant, "spec.json");
    ADD_FAILURE() << "no error";
  } catch (const InputError&) {
    ADD_FAILURE() << "not bad input";
  } catch (const std::runtime_error& r) {
    const std::string what = r.what();
    EXPECT_EQ(what.substr(0, 29), "bad\\n\\x1b]0;title\\x07\\xfeyyyy");
    EXPECT_EQ(what.find_first_of("\n\x1b\x07"), std::string::npos);
    // The first kForeignMessageBytes bytes escaped, then the size.
    EXPECT_LE(what.size(), kForeignMessageBytes + 40);
    EXPECT_NE(what.find("yyy... (3015 bytes)"), std::string::npos);
  }
  // A clean message is rethrown as it was, its type kept.
  ThrowingReset clean("", "calibration missing", true);
  try {
    ResetController(clean, plant, "spec.json");
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& r) {
    EXPECT_STREQ(r.what(), "calibration missing");
  }
  const InputError e = testing::ErrorOf([&] {
    ThrowingReset input("gain", hostile);
    ResetController(input, plant, "spec.json");
  });
  EXPECT_EQ(std::string(e.what()).find_first_of("\n\x1b\x07"),
            std::string::npos);
}

TEST(RegistryTest, FieldDocsComeFromTheFieldList) {
  const ControllerEntry* e = FindController("impedance");
  ASSERT_TRUE(e);
  const FieldDoc* kd = nullptr;
  for (const auto& f : e->fields) {
    if (f.name == "kd") kd = &f;
  }
  ASSERT_NE(kd, nullptr);
  EXPECT_EQ(kd->unit, "N/m");
  EXPECT_EQ(kd->type, "number");
  EXPECT_EQ(kd->range, ">= 0");
  EXPECT_EQ(kd->default_value, Json(800.0));
  EXPECT_FALSE(kd->doc.empty());
}

TEST(PluginTest, LoadsEveryTypeOfAPluginOnce) {
  const std::string path = PluginPath("good_plugin");
  ASSERT_TRUE(fs::exists(path)) << path;
  const size_t before = ControllerRegistry().size();
  LoadPlugin(path);
  const size_t after = ControllerRegistry().size();
  // A second load (even through another spelling of the path) adds nothing.
  LoadPlugin(fs::path(ORTHOLAB_TEST_PLUGIN_DIR) / "." /
             "libortholab_test_good_plugin.so");
  EXPECT_EQ(ControllerRegistry().size(), after);
  if (before < after) EXPECT_EQ(after - before, 2u);
  const ControllerEntry* gain = FindController("test_gain");
  ASSERT_TRUE(gain);
  EXPECT_EQ(gain->source, fs::canonical(path).string());
  ASSERT_TRUE(HasType("test_hold"));
  const auto& loaded = LoadedPlugins();
  EXPECT_EQ(std::count(loaded.begin(), loaded.end(), fs::canonical(path)), 1);

  // Parsed like a built-in: defaults filled in, unknown keys refused, ranges
  // checked with the field's path.
  ControllerSpec spec = ParseControllerSpec(
      Json{{"type", "test_gain"}, {"gain_mpNs", 5e-3}}, "x.json", "controller");
  EXPECT_EQ(spec.ConfigJson(), (Json{{"gain_mpNs", 5e-3},
                                     {"force_signal", "force"},
                                     {"actuator", "drive"}}));
  try {
    ParseControllerSpec(Json{{"type", "test_gain"}, {"gain_mpNs", -1}},
                        "x.json", "controller");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "controller.gain_mpNs");
  }
  EXPECT_THROW(ParseControllerSpec(Json{{"type", "test_gain"}, {"gian", 1}},
                                   "x.json", "controller"),
               InputError);
}

// The executable and the tests link ortholab statically; a plugin calls
// the shared libortholab.so. An InputError that code throws for the
// plugin (BindChannel in its Reset) is still caught as an InputError here,
// with its path nested under the controller's spec.
TEST(PluginTest, APluginsInputErrorIsCaughtAsOneAcrossTheBoundary) {
  LoadPlugin(PluginPath("good_plugin"));
  std::unique_ptr<Controller> c = MakeController(
      ParseControllerSpec(Json{{"type", "test_gain"}}, "x.json", "controller"),
      ControllerContext{}, "x.json", "controller");
  ModelPtr empty = LoadModelFromString("<mujoco><worldbody/></mujoco>");
  Plant plant(empty.get());
  try {
    ResetController(*c, plant, "x.json");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "x.json");
    EXPECT_EQ(e.path(), "controller.force_signal");
    EXPECT_NE(e.message().find("no sensor channel 'force'"), std::string::npos)
        << e.what();
  }
}

// The contract test the suite runs over the built-ins, over every type a
// plugin registers.
TEST(PluginTest, PluginControllersPassTheContract) {
  const std::string path = PluginPath("good_plugin");
  LoadPlugin(path);
  int checked = 0;
  for (const ControllerEntry& e : ControllerRegistry()) {
    if (e.source != fs::canonical(path).string()) continue;
    ++checked;
    for (const ContractResult& r : RunControllerContract(e)) {
      EXPECT_TRUE(r.ok) << e.type << ": " << r.check << ": " << r.detail;
    }
  }
  EXPECT_EQ(checked, 2);
}

TEST(PluginTest, MissingFileIsAnInputError) {
  EXPECT_EQ(LoadError(PluginPath("no_such_plugin")), "no such plugin file");
}

TEST(PluginTest, AFileThatIsNoLibraryIsAnInputError) {
  std::string msg = LoadError(PluginPath("text"));
  EXPECT_EQ(msg.rfind("cannot load the plugin: ", 0), 0u) << msg;
}

TEST(PluginTest, ALibraryWithoutThePluginSymbolsIsRefused) {
  std::string msg = LoadError(PluginPath("not_a_plugin"));
  EXPECT_EQ(msg.rfind("not an ortholab plugin", 0), 0u) << msg;
}

TEST(PluginTest, AnAbiMismatchIsRefused) {
  std::string msg = LoadError(PluginPath("abi_mismatch_plugin"));
  EXPECT_NE(msg.find("plugin ABI version " +
                     std::to_string(ORTHOLAB_PLUGIN_ABI_VERSION + 1000)),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("rebuild the plugin"), std::string::npos) << msg;
}

// The handshake: each mismatched plugin is refused naming each difference,
// and its registration never runs.
TEST(PluginTest, AnotherNlohmannJsonIsRefusedNamingBothVersions) {
  std::string msg = LoadError(PluginPath("handshake_json_plugin"));
  const std::string ours = std::to_string(NLOHMANN_JSON_VERSION_MAJOR) + "." +
                           std::to_string(NLOHMANN_JSON_VERSION_MINOR) + "." +
                           std::to_string(NLOHMANN_JSON_VERSION_PATCH);
  EXPECT_EQ(msg,
            "refused: plugin built with nlohmann-json 3.10.5, this "
            "ortholab " +
                ours + ": rebuild the plugin against this ortholab");
  EXPECT_FALSE(HasType("handshake_json"));
}

TEST(PluginTest, AnotherLibstdcxxIsRefusedNamingEachDifference) {
  std::string msg = LoadError(PluginPath("handshake_stdlib_plugin"));
  EXPECT_NE(msg.find("plugin built with the libstdc++ ABI "
                     "_GLIBCXX_USE_CXX11_ABI=0, this ortholab "
                     "_GLIBCXX_USE_CXX11_ABI=" +
                     std::to_string(_GLIBCXX_USE_CXX11_ABI)),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("; plugin built with libstdc++ __GLIBCXX__ 20200808, "
                     "this ortholab __GLIBCXX__ " +
                     std::to_string(__GLIBCXX__)),
            std::string::npos)
      << msg;
  EXPECT_EQ(msg.find("nlohmann"), std::string::npos) << msg;
  EXPECT_FALSE(HasType("handshake_stdlib"));
}

TEST(PluginTest, AnotherOrtholabIsRefusedNamingItsAbiAndVersion) {
  std::string msg = LoadError(PluginPath("handshake_ortholab_plugin"));
  const int abi = ORTHOLAB_PLUGIN_ABI_VERSION;
  const std::string major = std::to_string(ORTHOLAB_VERSION_MAJOR) + ".";
  EXPECT_EQ(msg, "refused: plugin built with ABI version " +
                     std::to_string(abi + 1) + ", this ortholab " +
                     std::to_string(abi) + "; plugin built with ortholab " +
                     major + std::to_string(ORTHOLAB_VERSION_MINOR + 1) +
                     ", this ortholab " + major +
                     std::to_string(ORTHOLAB_VERSION_MINOR) +
                     ": rebuild the plugin against this ortholab");
  EXPECT_FALSE(HasType("handshake_ortholab"));
}

TEST(PluginTest, AShortHandshakeRecordIsRefusedWithoutReadingPastIt) {
  std::string msg = LoadError(PluginPath("handshake_short_record_plugin"));
  EXPECT_EQ(msg.find("ABI version"), std::string::npos) << msg;
  EXPECT_NE(msg.find("plugin built with ortholab (not in its handshake), "
                     "this ortholab "),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("plugin built with nlohmann-json (not in its handshake)"),
            std::string::npos)
      << msg;
  EXPECT_FALSE(HasType("handshake_short_record"));
}

TEST(PluginTest, ATypeClashAddsNoneOfThePluginsTypes) {
  std::string msg = LoadError(PluginPath("clash_plugin"));
  EXPECT_EQ(msg,
            "controller type 'impedance' is already registered by built-in");
  EXPECT_FALSE(HasType("clash_fresh_type"));
  EXPECT_EQ(FindController("impedance")->source, "built-in");
}

TEST(PluginTest, APluginThatThrowsInRegistrationAddsNothing) {
  std::string msg = LoadError(PluginPath("throwing_plugin"));
  EXPECT_EQ(msg, "the plugin failed to register: calibration table missing");
  EXPECT_FALSE(HasType("throwing_first"));
}

// The spec's "plugins" field, relative to the spec file, end to end.
const char kPluginSpec[] = R"({
  "name": "plugin_run",
  "model": "model.xml",
  "plugins": ["PLUGIN"],
  "duration": 3.0,
  "controller": {"type": "test_gain", "gain_mpNs": 2e-3},
  "reference": {"type": "step", "initial": 0.0, "final": 10.0, "start_s": 0.0},
  "metrics": {"signal": "force", "reference": "ref"}
})";

std::string WriteSpec(const TempDir& dir, const std::string& plugin) {
  dir.Write("exp/model.xml", kSpringExampleMjcf);
  std::string spec = kPluginSpec;
  spec.replace(spec.find("PLUGIN"), 6, plugin);
  return dir.Write("exp/spec.json", spec);
}

using testing::Cli;
using testing::RunCli;

TEST(PluginTest, SpecPluginsAreRelativeToTheSpecFile) {
  TempDir dir;
  fs::create_directories(dir.File("exp/lib"));
  fs::copy_file(PluginPath("good_plugin"), dir.File("exp/lib/libgain.so"));
  std::string spec = WriteSpec(dir, "lib/libgain.so");
  Cli r = RunCli(dir, "run " + spec + " --trace --out " + dir.File("out"));
  ASSERT_EQ(r.code, 0) << r.err;
  auto result =
      nlohmann::json::parse(ReadAll(dir.File("out/plugin_run/result.json")));
  EXPECT_EQ(result["status"], "ok");
  EXPECT_EQ(result["spec"]["plugins"], Json::array({"lib/libgain.so"}));
  EXPECT_EQ(result["spec"]["controller"]["type"], "test_gain");
  // The integral controller brings the force to the 10 N step (time
  // constant 1 / (800 N/m * 2e-3 m/(N s)) = 0.6 s: 99.3 % after 3 s).
  std::string trace = ReadAll(dir.File("out/plugin_run/trace.csv"));
  std::string header = trace.substr(0, trace.find('\n'));
  EXPECT_NE(header.find(",test_gain.x_c"), std::string::npos) << header;
  EXPECT_EQ(header.rfind("t,ref,force,", 0), 0u) << header;
  std::string last = trace.substr(trace.rfind('\n', trace.size() - 2) + 1);
  double force_N =
      std::stod(last.substr(last.find(',', last.find(',') + 1) + 1));
  EXPECT_NEAR(force_N, 10.0, 0.3) << last;
}

TEST(PluginTest, EachPluginFailureIsOneLineAndExitTwo) {
  TempDir dir;
  for (const std::string name :
       {"no_such_plugin", "text", "not_a_plugin", "abi_mismatch_plugin",
        "handshake_json_plugin", "handshake_stdlib_plugin",
        "handshake_ortholab_plugin", "clash_plugin", "throwing_plugin"}) {
    std::string spec = WriteSpec(dir, PluginPath(name));
    Cli r = RunCli(dir, "run " + spec + " --out " + dir.File("out"));
    EXPECT_EQ(r.code, 2) << name << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1)
        << name << ": " << r.err;
    EXPECT_NE(r.err.find("spec.json: plugins.0: "), std::string::npos)
        << name << ": " << r.err;
    EXPECT_FALSE(fs::exists(dir.File("out/plugin_run"))) << name;
  }
}

}  // namespace
}  // namespace ortholab
