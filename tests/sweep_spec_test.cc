#include "sweep/sweep_spec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "controllers/impedance.h"
#include "core/error.h"
#include "experiment/spec.h"
#include "sweep/sweep_runner.h"
#include "sweep_test_fixture.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::ErrorOf;

SweepSpec Parse(const std::string& text) {
  return ParseSweep(Json::parse(text), "exp.json", "sweep");
}

InputError ParseError(const std::string& text) {
  return ErrorOf([&] { Parse(text); });
}

std::vector<double> Doubles(const std::vector<Json>& values) {
  std::vector<double> out;
  for (const auto& v : values) out.push_back(v.get<double>());
  return out;
}

// --- Expansion -------------------------------------------------------------

TEST(SweepSpecTest, GridIsNestedLoopsFirstAxisSlowest) {
  SweepSpec s = Parse(R"({"grid": {
      "controller.kd": [400, 800],
      "controller.xi": {"linspace": [10, 30, 3]}}})");
  ASSERT_EQ(s.size(), 6);
  EXPECT_EQ(s.paths(),
            (std::vector<std::string>{"controller.kd", "controller.xi"}));
  const std::vector<std::vector<int>> expected = {
      {400, 10}, {400, 20}, {400, 30}, {800, 10}, {800, 20}, {800, 30}};
  for (int64_t i = 0; i < s.size(); ++i) {
    SCOPED_TRACE("index " + std::to_string(i));
    EXPECT_EQ(VariantValues(s, i),
              (std::vector<Json>{expected[i][0], expected[i][1]}));
  }
}

TEST(SweepSpecTest, JsonGridAxesComeInPathOrder) {
  // nlohmann::json sorts keys, so "a.b" is the first (slowest) axis.
  SweepSpec s = Parse(R"({"grid": {"z.b": [1, 2], "a.b": [3, 4, 5]}})");
  EXPECT_EQ(s.paths(), (std::vector<std::string>{"a.b", "z.b"}));
  EXPECT_EQ(VariantValues(s, 1), (std::vector<Json>{3, 2}));
  EXPECT_EQ(VariantValues(s, 2), (std::vector<Json>{4, 1}));
}

TEST(SweepSpecTest, ZipIsOneAxisAfterTheGrid) {
  SweepSpec s = Parse(R"({
      "grid": {"controller.kd": [400, 800]},
      "zip": {"controller.bd": [10, 20, 30],
              "controller.md": {"values": ["a", "b", "c"]}}})");
  ASSERT_EQ(s.size(), 6);
  EXPECT_EQ(s.paths(), (std::vector<std::string>{
                           "controller.kd", "controller.bd", "controller.md"}));
  EXPECT_EQ(VariantValues(s, 0), (std::vector<Json>{400, 10, "a"}));
  EXPECT_EQ(VariantValues(s, 2), (std::vector<Json>{400, 30, "c"}));
  EXPECT_EQ(VariantValues(s, 4), (std::vector<Json>{800, 20, "b"}));
}

TEST(SweepSpecTest, ZipAlone) {
  SweepSpec s = Parse(R"({"zip": {"a.x": [1, 2], "a.y": [3, 4]}})");
  ASSERT_EQ(s.size(), 2);
  EXPECT_EQ(VariantValues(s, 1), (std::vector<Json>{2, 4}));
}

TEST(SweepSpecTest, LinspaceEndpointsAndSpacing) {
  SweepSpec s = Parse(R"({"grid": {"a.x": {"linspace": [0.1, 0.7, 7]}}})");
  // Interior points read as written, not 0.30000000000000004.
  EXPECT_EQ(Doubles(s.grid[0].values),
            (std::vector<double>{0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7}));

  s = Parse(R"({"grid": {"a.x": {"linspace": [-1, 2, 4]}}})");
  EXPECT_EQ(s.grid[0].values, (std::vector<Json>{-1, 0, 1, 2}));

  s = Parse(R"({"grid": {"a.x": {"linspace": [0, 1, 4]}}})");
  ASSERT_EQ(s.grid[0].values.size(), 4u);
  EXPECT_EQ(s.grid[0].values.front().get<double>(), 0.0);
  EXPECT_EQ(s.grid[0].values.back().get<double>(), 1.0);
  EXPECT_NEAR(s.grid[0].values[1].get<double>(), 1.0 / 3, 1e-14);
  EXPECT_NEAR(s.grid[0].values[2].get<double>(), 2.0 / 3, 1e-14);

  s = Parse(R"({"grid": {"a.x": {"linspace": [5, 5, 1]}}})");
  EXPECT_EQ(s.grid[0].values, (std::vector<Json>{5}));
}

TEST(SweepSpecTest, IntegralValuesStayIntegers) {
  SweepSpec s = Parse(R"({"grid": {"a.horizon": {"linspace": [10, 50, 5]}}})");
  EXPECT_EQ(s.grid[0].values, (std::vector<Json>{10, 20, 30, 40, 50}));
  for (const auto& v : s.grid[0].values) EXPECT_TRUE(v.is_number_integer());
  EXPECT_EQ(Json(s.grid[0].values).dump(), "[10,20,30,40,50]");

  s = Parse(R"({"grid": {"a.x": {"linspace": [0.5, 1.5, 3]}}})");
  EXPECT_TRUE(s.grid[0].values[0].is_number_float());
  EXPECT_TRUE(s.grid[0].values[1].is_number_integer());
}

TEST(SweepSpecTest, LogspaceEndpointsAndSpacing) {
  SweepSpec s = Parse(R"({"grid": {"a.x": {"logspace": [1, 1000, 4]}}})");
  EXPECT_EQ(s.grid[0].values, (std::vector<Json>{1, 10, 100, 1000}));

  s = Parse(R"({"grid": {"a.x": {"logspace": [0.001, 1, 4]}}})");
  EXPECT_EQ(Doubles(s.grid[0].values),
            (std::vector<double>{0.001, 0.01, 0.1, 1}));

  s = Parse(R"({"grid": {"a.x": {"logspace": [2, 3, 5]}}})");
  std::vector<double> v = Doubles(s.grid[0].values);
  ASSERT_EQ(v.size(), 5u);
  EXPECT_EQ(v.front(), 2.0);
  EXPECT_EQ(v.back(), 3.0);  // exactly b, not 2 * 1.5^1 with rounding
  for (size_t i = 1; i < v.size(); ++i) {
    EXPECT_NEAR(v[i] / v[i - 1], std::pow(1.5, 0.25), 1e-13);
  }
}

// --- Shell forms ------------------------------------------------------------

TEST(SweepShellTest, Ranges) {
  SweepSpec s;
  AddShellAxis("controller.kd=100:500:5", "--grid", false, &s);
  AddShellAxis("controller.xi=1:100:3:log", "--grid", false, &s);
  AddShellAxis("controller.t=0.5:0.5:1", "--grid", false, &s);
  ASSERT_EQ(s.grid.size(), 3u);
  EXPECT_EQ(s.grid[0].path, "controller.kd");
  EXPECT_EQ(s.grid[0].values, (std::vector<Json>{100, 200, 300, 400, 500}));
  EXPECT_EQ(s.grid[1].values, (std::vector<Json>{1, 10, 100}));
  EXPECT_EQ(s.grid[2].values, (std::vector<Json>{0.5}));
  EXPECT_EQ(s.size(), 15);
}

TEST(SweepShellTest, ExplicitLists) {
  SweepSpec s;
  AddShellAxis("controller.type=impedance,admittance", "--grid", false, &s);
  AddShellAxis("controller.kd=400, 800.5", "--grid", false, &s);
  AddShellAxis("sensors.noise=[0.1,0.2],[0.3]", "--grid", false, &s);
  AddShellAxis("a.one=\"x,y\"", "--grid", false, &s);
  EXPECT_EQ(s.grid[0].values, (std::vector<Json>{"impedance", "admittance"}));
  EXPECT_EQ(s.grid[1].values, (std::vector<Json>{400, 800.5}));
  EXPECT_TRUE(s.grid[1].values[0].is_number_integer());
  EXPECT_EQ(s.grid[2].values, (std::vector<Json>{Json::parse("[0.1,0.2]"),
                                                 Json::parse("[0.3]")}));
  EXPECT_EQ(s.grid[3].values, (std::vector<Json>{"x,y"}));
}

TEST(SweepShellTest, KeepsCommandLineOrderAfterJsonAxes) {
  SweepSpec s = Parse(R"({"grid": {"m.m": [1, 2]}})");
  AddShellAxis("z.z=1,2", "--grid", false, &s);
  AddShellAxis("a.a=1,2,3", "--grid", false, &s);
  EXPECT_EQ(s.paths(), (std::vector<std::string>{"m.m", "z.z", "a.a"}));
  EXPECT_EQ(VariantValues(s, 1), (std::vector<Json>{1, 1, 2}));
}

TEST(SweepShellTest, ZipAxes) {
  SweepSpec s;
  AddShellAxis("a.x=1,2,3", "--zip", true, &s);
  AddShellAxis("a.y=4:6:3", "--zip", true, &s);
  EXPECT_EQ(s.size(), 3);
  EXPECT_EQ(VariantValues(s, 2), (std::vector<Json>{3, 6}));
  InputError e = ErrorOf([&] { AddShellAxis("a.z=1,2", "--zip", true, &s); });
  EXPECT_EQ(std::string(e.what()),
            "--zip: a.z: expected 3 values like a.x, got 2");
  EXPECT_EQ(s.zip.size(), 2u);
}

TEST(SweepShellTest, Errors) {
  struct Case {
    std::string text, path, message_start;
  };
  const std::vector<Case> cases = {
      {"controller.kd=5:1:3", "controller.kd", "reversed range: a = 5 > b = 1"},
      {"controller.kd=5:5:3", "controller.kd", "empty range: a = b = 5"},
      {"controller.kd=1:5:1", "controller.kd", "n = 1 needs a == b"},
      {"controller.kd=0:1:3:log", "controller.kd", "log range needs a > 0"},
      {"controller.kd=1:2", "controller.kd", "expected A:B:N"},
      {"controller.kd=1:2:0", "controller.kd",
       "expected a positive integer count N"},
      {"controller.kd=1:2:2.5", "controller.kd",
       "expected a positive integer count N"},
      {"controller.kd=x:2:3", "controller.kd", "expected a number for A"},
      {"controller.kd=1:2:3:lin", "controller.kd", "expected 'log' after"},
      {"controller.kd=", "controller.kd", "expected A:B:N"},
      {"controller.kd=1,,2", "controller.kd", "empty value at position 2"},
      {"controller..kd=1,2", "controller..kd", "expected a dotted path"},
      {"controller.kd", "", "expected PATH=A:B:N"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    SweepSpec s;
    InputError e = ErrorOf([&] { AddShellAxis(c.text, "--grid", false, &s); });
    EXPECT_EQ(e.file(), "--grid");
    EXPECT_EQ(e.path(), c.path);
    EXPECT_EQ(e.message().substr(0, c.message_start.size()), c.message_start)
        << e.message();
  }
}

TEST(SweepShellTest, RejectsAPathAlreadySwept) {
  SweepSpec s = Parse(R"({"grid": {"controller.kd": [1, 2]}})");
  InputError e =
      ErrorOf([&] { AddShellAxis("controller.kd=3,4", "--zip", true, &s); });
  EXPECT_EQ(e.path(), "controller.kd");
  EXPECT_NE(e.message().find("already swept"), std::string::npos);
}

TEST(SweepShellTest, RejectsTooManyVariants) {
  SweepSpec s;
  AddShellAxis("a.x=1:1000:1000", "--grid", false, &s);
  AddShellAxis("a.y=1:1000:1000", "--grid", false, &s);
  InputError e =
      ErrorOf([&] { AddShellAxis("a.z=1:100:100", "--grid", false, &s); });
  EXPECT_EQ(e.path(), "a.z");
  EXPECT_EQ(e.message(),
            "too many variants: 1000 x 1000 x 100 is more than the limit of "
            "10000000");
  EXPECT_EQ(s.grid.size(), 2u);  // unchanged
}

// --- Random -----------------------------------------------------------------

const char* kRandom = R"({"random": {"samples": 200, "seed": %SEED%, "params": {
    "controller.kd": {"uniform": [100, 900]},
    "controller.xi": {"loguniform": [0.01, 10]},
    "controller.horizon": {"uniform": [10, 50], "integer": true}}}})";

SweepSpec RandomSpecWithSeed(int seed) {
  std::string text = kRandom;
  text.replace(text.find("%SEED%"), 6, std::to_string(seed));
  return Parse(text);
}

TEST(SweepRandomTest, ParsesParamsInPathOrder) {
  SweepSpec s = RandomSpecWithSeed(7);
  EXPECT_EQ(s.size(), 200);
  EXPECT_EQ(s.random.seed, 7u);
  EXPECT_EQ(s.paths(),
            (std::vector<std::string>{"controller.horizon", "controller.kd",
                                      "controller.xi"}));
  EXPECT_TRUE(s.random.params[0].integer);
  EXPECT_TRUE(s.random.params[2].log);
}

TEST(SweepRandomTest, ValuesWithinBoundsAndLogUniform) {
  SweepSpec s = RandomSpecWithSeed(7);
  int below_0_1 = 0, above_1 = 0;
  for (int64_t k = 0; k < s.size(); ++k) {
    std::vector<Json> v = VariantValues(s, k);
    ASSERT_EQ(v.size(), 3u);
    ASSERT_TRUE(v[0].is_number_integer());
    EXPECT_GE(v[0].get<int64_t>(), 10);
    EXPECT_LE(v[0].get<int64_t>(), 50);
    EXPECT_GE(v[1].get<double>(), 100);
    EXPECT_LE(v[1].get<double>(), 900);
    double xi = v[2].get<double>();
    EXPECT_GE(xi, 0.01);
    EXPECT_LE(xi, 10);
    below_0_1 += xi < 0.1;
    above_1 += xi > 1;
  }
  // Each decade holds a third of a log-uniform draw (a uniform one would put
  // about 1% below 0.1).
  EXPECT_GT(below_0_1, 40);
  EXPECT_LT(below_0_1, 95);
  EXPECT_GT(above_1, 40);
  EXPECT_LT(above_1, 95);
}

TEST(SweepRandomTest, SameSeedSameValuesDifferentSeedDifferent) {
  SweepSpec a = RandomSpecWithSeed(7), b = RandomSpecWithSeed(7),
            c = RandomSpecWithSeed(8);
  int differ = 0;
  for (int64_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(VariantValues(a, k), VariantValues(b, k));
    differ += VariantValues(a, k)[1] != VariantValues(c, k)[1];
  }
  EXPECT_EQ(differ, a.size());
  // Different samples differ too.
  EXPECT_NE(VariantValues(a, 0)[1], VariantValues(a, 1)[1]);
}

TEST(SweepRandomTest, VariantDependsOnlyOnSeedAndIndex) {
  SweepSpec s = RandomSpecWithSeed(7);
  std::vector<std::vector<Json>> in_order;
  for (int64_t k = 0; k < s.size(); ++k)
    in_order.push_back(VariantValues(s, k));
  for (int64_t k = s.size() - 1; k >= 0; k -= 7) {
    SweepSpec alone = RandomSpecWithSeed(7);
    EXPECT_EQ(VariantValues(alone, k), in_order[k]) << "variant " << k;
  }
}

TEST(SweepRandomTest, PinnedDrawsAreTheSameOnEveryMachine) {
  // splitmix64 by hand (seed 7, samples 0 and 1, first param): a change of
  // generator or keying shows up here.
  SweepSpec s = Parse(R"({"random": {"samples": 2, "seed": 7, "params": {
      "controller.kd": {"uniform": [100, 900]}}}})");
  EXPECT_DOUBLE_EQ(VariantValues(s, 0)[0].get<double>(), 414.8362020168851);
  EXPECT_DOUBLE_EQ(VariantValues(s, 1)[0].get<double>(), 472.1539605027898);
}

TEST(SweepRandomTest, GridVariantsShareTheSampleDraws) {
  SweepSpec s = Parse(R"({"grid": {"a.g": [1, 2]},
      "random": {"samples": 3, "params": {"a.r": {"uniform": [0, 1]}}}})");
  ASSERT_EQ(s.size(), 6);
  EXPECT_EQ(s.random.seed, 1u);  // default
  for (int64_t k = 0; k < 3; ++k) {
    std::vector<Json> first = VariantValues(s, k),
                      second = VariantValues(s, 3 + k);
    EXPECT_EQ(first[0], 1);
    EXPECT_EQ(second[0], 2);
    EXPECT_EQ(first[1], second[1]);
  }
}

// --- Ids --------------------------------------------------------------------

TEST(SweepIdTest, StableFnv1aOfTheCompactDump) {
  Json spec = Json::parse(
      R"({"duration_s": 10, "controller": {"type": "impedance", "kd": 800}})");
  // FNV-1a 64 of {"controller":{"kd":800,"type":"impedance"},"duration_s":10},
  // computed independently.
  EXPECT_EQ(VariantId(spec), "ff972884f55e8d79");
}

TEST(SweepIdTest, EqualSpecsEqualIdsDifferentSpecsDifferentIds) {
  Json a = Json::parse(R"({"a": 1, "b": {"c": [1, 2], "d": "x"}})");
  Json b = Json::parse(R"({"b": {"d": "x", "c": [1, 2]},   "a": 1})");
  EXPECT_EQ(VariantId(a), VariantId(b));
  Json c = a;
  c["b"]["c"][1] = 3;
  EXPECT_NE(VariantId(a), VariantId(c));
  Json d = a;
  d["a"] = 1.5;
  EXPECT_NE(VariantId(a), VariantId(d));
  std::string id = VariantId(c);
  ASSERT_EQ(id.size(), 16u);
  EXPECT_EQ(id.find_first_not_of("0123456789abcdef"), std::string::npos);
}

// --- Bad specs --------------------------------------------------------------

TEST(SweepErrorsTest, NamesFileAndJsonPath) {
  struct Case {
    std::string spec, path, message_start;
  };
  const std::vector<Case> cases = {
      {R"({"grdi": {}})", "sweep.grdi", "unknown key"},
      {R"({"grid": [1]})", "sweep.grid", "expected an object"},
      {R"({"grid": {"controller.kd": 5}})", "sweep.grid.controller.kd",
       "expected a list of values or an object"},
      {R"({"grid": {"controller.kd": {}}})", "sweep.grid.controller.kd",
       "expected one of linspace, logspace, values"},
      {R"({"grid": {"controller.kd": {"linspce": [1, 2, 3]}}})",
       "sweep.grid.controller.kd.linspce", "unknown key"},
      {R"({"grid": {"controller.kd": {"linspace": [1, 2, 2], "values": [1]}}})",
       "sweep.grid.controller.kd",
       "expected exactly one of linspace, logspace, values, got linspace and "
       "values"},
      {R"({"grid": {"controller.kd": {"linspace": [1, 2]}}})",
       "sweep.grid.controller.kd.linspace", "expected [a, b, n]"},
      {R"({"grid": {"controller.kd": {"linspace": ["a", 2, 3]}}})",
       "sweep.grid.controller.kd.linspace.0", "expected a number"},
      {R"({"grid": {"controller.kd": {"logspace": [1, null, 3]}}})",
       "sweep.grid.controller.kd.logspace.1", "expected a number"},
      {R"({"grid": {"controller.kd": {"linspace": [1, 2, 0]}}})",
       "sweep.grid.controller.kd.linspace.2",
       "expected a positive integer count n"},
      {R"({"grid": {"controller.kd": {"linspace": [1, 2, 2.5]}}})",
       "sweep.grid.controller.kd.linspace.2",
       "expected a positive integer count n"},
      {R"({"grid": {"controller.kd": {"linspace": [5, 1, 3]}}})",
       "sweep.grid.controller.kd.linspace", "reversed range: a = 5 > b = 1"},
      {R"({"grid": {"controller.kd": {"linspace": [5, 5, 3]}}})",
       "sweep.grid.controller.kd.linspace",
       "empty range: a = b = 5 with n = 3"},
      {R"({"grid": {"controller.kd": {"linspace": [1, 5, 1]}}})",
       "sweep.grid.controller.kd.linspace",
       "n = 1 needs a == b, got a = 1, b = 5"},
      {R"({"grid": {"controller.kd": {"logspace": [0, 5, 3]}}})",
       "sweep.grid.controller.kd.logspace", "log range needs a > 0, got a = 0"},
      {R"({"grid": {"controller.kd": []}})", "sweep.grid.controller.kd",
       "expected a non-empty list of values"},
      {R"({"grid": {"controller.kd": {"values": []}}})",
       "sweep.grid.controller.kd.values",
       "expected a non-empty list of values"},
      {R"({"grid": {"controller..kd": [1]}})", "sweep.grid.controller..kd",
       "expected a dotted path"},
      {R"({"zip": {"controller.bd": [1, 2, 3], "controller.kd": [1, 2]}})",
       "sweep.zip.controller.kd",
       "expected 3 values like controller.bd, got 2"},
      {R"({"grid": {"controller.kd": [1]}, "zip": {"controller.kd": [1]}})",
       "sweep.zip.controller.kd",
       "controller.kd is already swept by sweep.grid.controller.kd"},
      {R"({"grid": {"controller.kd": [1]}, "random": {"samples": 2, "params":
          {"controller.kd": {"uniform": [0, 1]}}}})",
       "sweep.random.params.controller.kd",
       "controller.kd is already swept by sweep.grid.controller.kd"},
      {R"({})", "sweep", "expected at least one axis"},
      {R"({"grid": {}, "zip": {}})", "sweep", "expected at least one axis"},
      {R"({"random": {"params": {"a.x": {"uniform": [0, 1]}}}})",
       "sweep.random.samples", "missing required field"},
      {R"({"random": {"samples": 0, "params": {"a.x": {"uniform": [0, 1]}}}})",
       "sweep.random.samples", "expected a number in [1, "},
      {R"({"random": {"samples": 3}})", "sweep.random.params",
       "missing required field"},
      {R"({"random": {"samples": 3, "params": {}}})", "sweep.random.params",
       "expected at least one path to draw"},
      {R"({"random": {"samples": 3, "seed": -1,
          "params": {"a.x": {"uniform": [0, 1]}}}})",
       "sweep.random.seed", "expected an integer >= 0"},
      {R"({"random": {"samples": 3, "params": {"a.x": {"normal": [0, 1]}}}})",
       "sweep.random.params.a.x.normal", "unknown key"},
      {R"({"random": {"samples": 3, "params": {"a.x": {"integer": true}}}})",
       "sweep.random.params.a.x",
       "expected exactly one of uniform, loguniform"},
      {R"({"random": {"samples": 3, "params": {"a.x": {"uniform": [5, 1]}}}})",
       "sweep.random.params.a.x.uniform", "reversed range: min = 5 > max = 1"},
      {R"({"random": {"samples": 3, "params": {"a.x": {"uniform": [5, 5]}}}})",
       "sweep.random.params.a.x.uniform", "empty range: min = max = 5"},
      {R"({"random": {"samples": 3, "params":
          {"a.x": {"loguniform": [0, 1]}}}})",
       "sweep.random.params.a.x.loguniform", "loguniform needs min > 0"},
      {R"({"grid": {"a.a": {"linspace": [1, 1000, 1000]},
                    "a.b": {"linspace": [1, 1000, 1000]},
                    "a.c": {"linspace": [1, 100, 100]}}})",
       "sweep",
       "too many variants: 1000 x 1000 x 100 is more than the limit of "
       "10000000"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.spec);
    InputError e = ParseError(c.spec);
    EXPECT_EQ(e.file(), "exp.json");
    EXPECT_EQ(e.path(), c.path);
    EXPECT_EQ(e.message().substr(0, c.message_start.size()), c.message_start)
        << e.message();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
}

TEST(SweepErrorsTest, ZipOfUnequalLengthsIsOneLine) {
  InputError e = ParseError(
      R"({"zip": {"controller.bd": [1, 2, 3], "controller.kd": [1, 2]}})");
  EXPECT_EQ(std::string(e.what()),
            "exp.json: sweep.zip.controller.kd: expected 3 values like "
            "controller.bd, got 2");
}

// --- Paths against the resolved base
// ------------------------------------------

Json Base() {
  return Json::parse(R"({
    "controller": {"type": "impedance", "kd": 800, "enabled": true},
    "environment": {"events": [{"time_s": 6, "value": 800}]},
    "duration_s": 10
  })");
}

TEST(SweepValidateTest, AcceptsExistingPathsOfTheRightKind) {
  SweepSpec s = Parse(R"({
      "grid": {"controller.kd": {"linspace": [100, 900, 3]},
               "controller.type": ["impedance", "admittance"],
               "controller.enabled": [true, false]},
      "zip": {"environment.events.0.value": [1, 2.5]},
      "random": {"samples": 2, "params": {"duration_s": {"uniform": [1, 5]}}}})");
  EXPECT_NO_THROW(ValidateSweepPaths(s, Base(), "exp.json"));
}

TEST(SweepValidateTest, UnknownPathListsTheExistingKeys) {
  SweepSpec s = Parse(R"({"grid": {"controller.kp": [1, 2]}})");
  InputError e = ErrorOf([&] { ValidateSweepPaths(s, Base(), "exp.json"); });
  EXPECT_EQ(e.file(), "exp.json");
  EXPECT_EQ(e.path(), "controller.kp");
  EXPECT_NE(e.message().find("no such field 'controller.kp'"),
            std::string::npos)
      << e.message();
  EXPECT_NE(e.message().find("keys: enabled, kd, type"), std::string::npos)
      << e.message();

  s = Parse(R"({"zip": {"environment.events.1.value": [1]}})");
  e = ErrorOf([&] { ValidateSweepPaths(s, Base(), "exp.json"); });
  EXPECT_EQ(e.path(), "environment.events.1.value");
}

// One joint of a per-joint field, by name or index, written as one number
// or a list in the base (each variant's read checks the joint's name).
TEST(SweepValidateTest, AcceptsOneJointOfAPerJointFieldWithNumbers) {
  Json base = Base();
  base["controller"]["kp"] = 40.0;
  base["controller"]["kv"] = {1.0, 2.0};
  for (const char* path :
       {"controller.kp.j5", "controller.kp.1", "controller.kv.j2"}) {
    SweepSpec s;
    AddShellAxis(std::string(path) + "=1,2", "--grid", false, &s);
    EXPECT_NO_THROW(ValidateSweepPaths(s, base, "--grid")) << path;
    SweepSpec words;
    AddShellAxis(std::string(path) + "=a,b", "--grid", false, &words);
    EXPECT_THROW(ValidateSweepPaths(words, base, "--grid"), InputError) << path;
  }
  // A list index past its end is still an unknown path; outside the
  // controller a number has no fields.
  for (const char* path : {"controller.kv.5", "duration_s.x"}) {
    SweepSpec s;
    AddShellAxis(std::string(path) + "=1,2", "--grid", false, &s);
    EXPECT_THROW(ValidateSweepPaths(s, base, "--grid"), InputError) << path;
  }
}

TEST(SweepValidateTest, NumericFieldNeedsNumbers) {
  SweepSpec s;
  AddShellAxis("controller.kd=400,abc", "--grid", false, &s);
  InputError e = ErrorOf([&] { ValidateSweepPaths(s, Base(), "--grid"); });
  EXPECT_EQ(std::string(e.what()),
            "--grid: controller.kd: sweep value 'abc' for controller.kd: "
            "expected a number");
}

TEST(SweepValidateTest, StringAndBoolFieldsNeedTheirKind) {
  SweepSpec s = Parse(R"({"grid": {"controller.type": ["impedance", 5]}})");
  InputError e = ErrorOf([&] { ValidateSweepPaths(s, Base(), "exp.json"); });
  EXPECT_EQ(e.path(), "controller.type");
  EXPECT_EQ(e.message(),
            "sweep value '5' for controller.type: expected a string");

  s = Parse(R"({"random": {"samples": 2, "params":
      {"controller.type": {"uniform": [0, 1]}}}})");
  e = ErrorOf([&] { ValidateSweepPaths(s, Base(), "exp.json"); });
  EXPECT_EQ(e.path(), "controller.type");

  s = Parse(R"({"grid": {"controller.enabled": [1]}})");
  e = ErrorOf([&] { ValidateSweepPaths(s, Base(), "exp.json"); });
  EXPECT_EQ(e.message(),
            "sweep value '1' for controller.enabled: expected true or false");
}

// --- Hostile input -----------------------------------------------------

// Bug 3 in a grid value: 65536 levels is an error naming --grid and the
// path (the value was parsed whole and crashed when described).
TEST(SweepSpecTest, DeepShellValueIsAnInputError) {
  SweepSpec s;
  const InputError e = ErrorOf([&] {
    AddShellAxis("duration=" + std::string(65536, '[') + ",1", "--grid", false,
                 &s);
  });
  EXPECT_EQ(e.file().rfind("--grid duration=[[[", 0), 0u) << e.file();
  EXPECT_EQ(e.path().rfind("duration.0.0", 0), 0u) << e.path();
  EXPECT_NE(e.message().find("nested deeper than 100 levels"),
            std::string::npos);
  EXPECT_TRUE(s.grid.empty());
}

// Bug 5 in a grid value.
TEST(SweepSpecTest, OutOfRangeShellValueIsAnInputError) {
  SweepSpec s;
  const InputError e =
      ErrorOf([&] { AddShellAxis("duration=2,1e999", "--grid", false, &s); });
  EXPECT_EQ(std::string(e.what()),
            "--grid duration=2,1e999: duration: number out of range at line "
            "1, column 1: '1e999' is beyond the largest double (about "
            "1.8e308)");
  const InputError utf8 =
      ErrorOf([&] { AddShellAxis("name=a,\xff", "--grid", false, &s); });
  EXPECT_EQ(utf8.message(), "value 2 is not valid UTF-8 text");
}

// A value quoted in a message is cut short, whatever its size.
TEST(SweepSpecTest, LongValuesAreCutInMessages) {
  SweepSpec s;
  s.grid.push_back({"duration", {Json(std::string(1'000'000, 'v'))}});
  const InputError e = ErrorOf([&] {
    ValidateSweepPaths(s, Json{{"duration", 1.0}}, "exp.json");
  });
  EXPECT_EQ(e.message(), "sweep value '" + std::string(80, 'v') +
                             "'... (1000000 bytes) for duration: expected a "
                             "number");
  SweepSpec t;
  const InputError range = ErrorOf([&] {
    AddShellAxis("duration=1:" + std::string(100000, '9') + "x:3", "--grid",
                 false, &t);
  });
  EXPECT_LT(std::string(range.what()).size(), 300u) << range.what();
}

// A swept name must be usable as a run's name, like the spec's own.
TEST(SweepSpecTest, SweptNamesAreCheckedLikeTheSpecsName) {
  SweepSpec s;
  AddShellAxis("name=ok,a/b", "--grid", false, &s);
  const Json base = {{"name", "spring"}};
  const InputError e = ErrorOf([&] { ValidateSweepPaths(s, base, "--grid"); });
  EXPECT_EQ(std::string(e.what()),
            "--grid: name: expected a name usable as a folder (no '/'), got "
            "\"a/b\"");
  SweepSpec t;
  t.grid.push_back({"name", {Json("line\nbreak")}});
  EXPECT_NE(ErrorOf([&] { ValidateSweepPaths(t, base, "x.json"); })
                .message()
                .find("without control characters"),
            std::string::npos);
  SweepSpec fine;
  AddShellAxis("name=a,b", "--grid", false, &fine);
  EXPECT_NO_THROW(ValidateSweepPaths(fine, base, "--grid"));
}

// --- Uncertainty
// ---------------------------------------------------------------

const Json& UncertainBase() {
  static const Json base = Json::parse(R"({
    "name": "exp",
    "controller": {"type": "mpc", "kd": 800.0, "w_q": [100.0, 200.0]},
    "sensors": {"seed": 1, "noise": []}})");
  return base;
}

SweepSpec WithUncertainty(const std::string& sweep, const std::string& block) {
  SweepSpec s = sweep.empty() ? SweepSpec() : Parse(sweep);
  AddUncertainty(Json::parse(block), "u.json", UncertainBase(), &s);
  return s;
}

std::string WhatOfAdd(const std::string& sweep, const std::string& block) {
  return testing::WhatOf([&] { WithUncertainty(sweep, block); });
}

TEST(SweepUncertaintyTest, DrawsAreTheInnermostAxisCrossedWithTheGrid) {
  const std::string block = R"({"seed": 3, "draws": 4, "parameters": {
      "controller.kd": {"relative": [-0.3, 0.3]},
      "controller.w_q": {"uniform": [1, 2]}}})";
  const SweepSpec s = WithUncertainty(
      R"({"grid": {"controller.type": ["mpc", "pid"]}})", block);
  ASSERT_EQ(s.size(), 8);
  EXPECT_EQ(s.paths(),
            (std::vector<std::string>{"controller.type", "controller.kd",
                                      "controller.w_q"}));
  const UncertaintyBlock u =
      ParseUncertainty(Json::parse(block), "u.json", "uncertainty");
  for (int64_t i = 0; i < s.size(); ++i) {
    const std::vector<Json> v = VariantValues(s, i, UncertainBase());
    ASSERT_EQ(v.size(), 3u);
    EXPECT_EQ(v[0], i < 4 ? "mpc" : "pid") << i;
    // Variant i is draw i % 4 of its grid point: every point the same draws.
    const auto d = UncertaintyDraw(u, UncertainBase(), i % 4);
    EXPECT_EQ(v[1], d[0].second) << i;
    EXPECT_EQ(v[2], d[1].second) << i;
    EXPECT_EQ(v[2].size(), 2u);  // one draw per joint
  }
  EXPECT_NE(VariantValues(s, 0, UncertainBase())[1],
            VariantValues(s, 1, UncertainBase())[1]);
}

TEST(SweepUncertaintyTest, AVariantsDrawsDependOnlyOnItsIndex) {
  // So every shard and every call order builds the same variants.
  const SweepSpec s = WithUncertainty(
      R"({"zip": {"controller.kd": [100, 200, 300]}})",
      R"({"draws": 5, "parameters": {"sensors.seed": {"uniform": [1, 1e6],
                                                      "integer": true}}})");
  ASSERT_EQ(s.size(), 15);
  std::vector<std::vector<Json>> forward;
  for (int64_t i = 0; i < s.size(); ++i)
    forward.push_back(VariantValues(s, i, UncertainBase()));
  for (int64_t i = s.size() - 1; i >= 0; --i)
    EXPECT_EQ(VariantValues(s, i, UncertainBase()), forward[i]) << i;
}

TEST(SweepUncertaintyTest, RelativeDrawsScaleTheGridPointsValue) {
  // The grid sets a noise list; its entry's std is drawn around each point.
  const SweepSpec s = WithUncertainty(
      R"({"grid": {"sensors.noise": [[{"channel": "q1", "std": 1}],
                                      [{"channel": "q1", "std": 10}]]}})",
      R"({"draws": 3, "parameters": {
          "sensors.noise.0.std": {"relative": [-0.5, 0.5]}}})");
  for (int64_t k = 0; k < 3; ++k) {
    const double low = VariantValues(s, k, UncertainBase())[1].get<double>();
    const double high =
        VariantValues(s, 3 + k, UncertainBase())[1].get<double>();
    EXPECT_GE(low, 0.5);
    EXPECT_LE(low, 1.5);
    EXPECT_DOUBLE_EQ(high, 10 * low) << k;  // the same u, ten times the value
  }
}

TEST(SweepUncertaintyTest, BadBlocksAreInputErrorsNamingTheFileAndPath) {
  EXPECT_EQ(WhatOfAdd("", R"({"parameters": {"controller.kd":
                                {"uniform": [1, 2]}}})"),
            "u.json: uncertainty.draws: missing required field for a sweep "
            "(the number of draws per point of the other axes, >= 1)");
  EXPECT_EQ(
      WhatOfAdd(R"({"grid": {"controller.kd": [1, 2]}})",
                R"({"draws": 2, "parameters": {"controller.kd":
                     {"uniform": [1, 2]}}})"),
      "u.json: uncertainty.parameters.controller.kd: controller.kd is "
      "already swept on another axis (a path is either an axis or drawn)");
  EXPECT_NE(WhatOfAdd("", R"({"draws": 2, "parameters": {"controller.name":
                                {"uniform": [1, 2]}}})")
                .find("u.json: uncertainty.parameters.controller.name: "),
            std::string::npos);
  EXPECT_EQ(
      WhatOfAdd(R"({"grid": {"controller.type": {"linspace": [1, 2, 5000]}}})",
                R"({"draws": 10000, "parameters": {"controller.kd":
                           {"uniform": [1, 2]}}})"),
      "u.json: uncertainty: too many variants: 5000 x 10000 is more "
      "than the limit of 10000000");
  EXPECT_EQ(WhatOfAdd("", R"({"draws": 2, "parameters": {"controller.kd":
                                {"uniform": [2, 1]}}})"),
            "u.json: uncertainty.parameters.controller.kd.uniform: expected "
            "LO < HI, got LO = 2, HI = 1");
}

// A sweep file with an uncertainty block over a spring experiment, run
// whole and in two shards.
class SweepUncertaintyFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.Write("spring.xml", kSpringExampleMjcf);
    Json spec = testing::SpringSpec();
    spec["duration"] = 0.05;
    dir_.Write("exp.json", spec.dump());
    file_ = dir_.Write("u_sweep.json", R"({"base": "exp.json",
        "sweep": {"grid": {"controller.md": [1, 2]}},
        "uncertainty": {"seed": 5, "draws": 3, "parameters": {
            "controller.kd": {"relative": [-0.3, 0.3]},
            "controller.bd": {"normal": {"mean": 100, "sd": 10,
                                         "bounds": [80, 120]}}}}})");
  }
  std::string Summary(const std::string& out, int shards) {
    const SweepPlan plan = LoadSweepPlan(file_, {}, {}, {});
    for (int k = 0; k < shards; ++k)
      RunSweep(plan, testing::ShardOptions(dir_.File(out), k, shards));
    WriteSweepSummary(dir_.File(out));
    return testing::ReadAll(dir_.File(out + "/summary.csv"));
  }
  testing::TempDir dir_;
  std::string file_;
};

TEST_F(SweepUncertaintyFileTest, EachVariantsSpecHoldsItsDraws) {
  const SweepPlan plan = LoadSweepPlan(file_, {}, {}, {});
  ASSERT_EQ(plan.sweep.size(), 6);
  std::set<std::string> ids;
  for (int64_t i = 0; i < plan.sweep.size(); ++i) {
    const std::vector<Json> v = VariantValues(plan.sweep, i, plan.base);
    const Json resolved = ExperimentToJson(
        ParseExperiment(VariantDocument(plan, i), plan.spec_file));
    EXPECT_EQ(resolved["controller"]["md"], v[0]);
    // Paths in order: md (grid), then the block's bd, kd.
    EXPECT_EQ(resolved["controller"]["bd"], v[1]);
    EXPECT_EQ(resolved["controller"]["kd"], v[2]);
    const double bd = v[1].get<double>(), kd = v[2].get<double>();
    EXPECT_GE(kd, 800 * 0.7);
    EXPECT_LE(kd, 800 * 1.3);
    EXPECT_GE(bd, 80);
    EXPECT_LE(bd, 120);
    ids.insert(VariantId(resolved));
  }
  EXPECT_EQ(ids.size(), 6u);
  // The draws of draw k are the same at both grid points.
  EXPECT_EQ(VariantValues(plan.sweep, 1, plan.base)[2],
            VariantValues(plan.sweep, 4, plan.base)[2]);
}

TEST_F(SweepUncertaintyFileTest, ShardsRunTheSameVariantsAsOneSweep) {
  const std::string whole = Summary("whole", 1);
  EXPECT_EQ(testing::Lines(whole).size(), 7u);  // header + 6 variants
  EXPECT_NE(whole.find("controller.kd"), std::string::npos);
  EXPECT_EQ(Summary("sharded", 2), whole);
}

TEST_F(SweepUncertaintyFileTest, AnExperimentsOwnBlockIsDrawnByItsSweep) {
  Json spec = testing::SpringSpec();
  spec["duration"] = 0.05;
  spec["uncertainty"] = Json::parse(
      R"({"draws": 4, "parameters": {"controller.kd": {"uniform": [1, 2]}}})");
  const std::string file = dir_.Write("own.json", spec.dump());
  const SweepPlan plan = LoadSweepPlan(file, {}, {}, {});
  EXPECT_EQ(plan.sweep.size(), 4);
  EXPECT_EQ(plan.sweep.paths(), std::vector<std::string>{"controller.kd"});
  // A run reads the block (its errors are input errors) and ignores it.
  EXPECT_NO_THROW(ParseExperiment(spec, file));
  spec["uncertainty"]["parameters"]["controller.kd"] =
      Json::parse(R"({"uniform": [2, 1]})");
  EXPECT_INPUT_ERROR([&] { ParseExperiment(spec, file); },
                     "uncertainty.parameters.controller.kd.uniform",
                     "expected LO < HI");
}

}  // namespace
}  // namespace ortholab
