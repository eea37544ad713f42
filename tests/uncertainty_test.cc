#include "experiment/uncertainty.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/text.h"
#include "test_util.h"

namespace ortholab {
namespace {

// Draws of the moment tests; their tolerances are 4 standard errors of the
// estimate (a correct generator fails one check with probability < 1e-4;
// the draws are deterministic, so a pass is a pass on every machine).
constexpr int kDraws = 4000;
constexpr double kSe = 4.0;

// A resolved spec with a scalar, a per-joint list, an integer, a string.
const Json& Spec() {
  static const Json spec = Json::parse(R"({
    "name": "exp", "duration": 2.0,
    "controller": {"type": "mpc", "kd": 800.0, "horizon": 50,
                   "w_q": [100.0, 200.0, 400.0], "qp_solver": "riccati",
                   "output_max_m": [null, null]},
    "sensors": {"seed": 1, "delay_steps": 0}})");
  return spec;
}

UncertaintyBlock Parse(const std::string& params, uint64_t seed = 7) {
  return ParseUncertainty(
      Json::parse(R"({"seed": )" + std::to_string(seed) +
                  R"(, "draws": 8, "parameters": )" + params + "}"),
      "exp.json", "uncertainty");
}

// Draws 0..n-1 of the block's only (scalar) field.
std::vector<double> Sample(const UncertaintyBlock& b, int n = kDraws) {
  std::vector<double> out;
  for (int i = 0; i < n; ++i) {
    auto d = UncertaintyDraw(b, Spec(), i);
    EXPECT_EQ(d.size(), 1u);
    out.push_back(d.at(0).second.get<double>());
  }
  return out;
}

struct Moments {
  double mean = 0, var = 0;
};
Moments Of(const std::vector<double>& x) {
  Moments m;
  for (double v : x) m.mean += v;
  m.mean /= x.size();
  for (double v : x) m.var += (v - m.mean) * (v - m.mean);
  m.var /= x.size() - 1;
  return m;
}

// Checks the sample mean and variance against a distribution's mean, variance
// and fourth central moment m4, each within kSe standard errors.
void ExpectMoments(const std::vector<double>& x, double mean, double var,
                   double m4) {
  const Moments m = Of(x);
  const double n = x.size();
  EXPECT_NEAR(m.mean, mean, kSe * std::sqrt(var / n));
  EXPECT_NEAR(m.var, var, kSe * std::sqrt((m4 - var * var) / n));
}

double Phi(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }
double Pdf(double z) { return std::exp(-z * z / 2) / std::sqrt(2 * M_PI); }

// --- Distributions -----------------------------------------------------------

TEST(UncertaintyTest, UniformIsInRangeWithItsMeanAndSd) {
  const auto x = Sample(Parse(R"({"controller.kd": {"uniform": [2, 5]}})"));
  for (double v : x) {
    EXPECT_GE(v, 2);
    EXPECT_LE(v, 5);
  }
  const double w = 3;
  ExpectMoments(x, 3.5, w * w / 12, std::pow(w, 4) / 80);
}

TEST(UncertaintyTest, LogUniformIsInRangeWithItsMeanAndSd) {
  const double lo = 10, hi = 1000, l = std::log(hi / lo);
  const auto x =
      Sample(Parse(R"({"controller.kd": {"log_uniform": [10, 1000]}})"));
  for (double v : x) {
    EXPECT_GE(v, lo);
    EXPECT_LE(v, hi);
  }
  // Raw moments E[X^k] = (hi^k - lo^k) / (k l).
  auto raw = [&](int k) {
    return (std::pow(hi, k) - std::pow(lo, k)) / (k * l);
  };
  const double mean = raw(1), var = raw(2) - mean * mean;
  const double m4 = raw(4) - 4 * mean * raw(3) + 6 * mean * mean * raw(2) -
                    3 * std::pow(mean, 4);
  ExpectMoments(x, mean, var, m4);
}

TEST(UncertaintyTest, NormalHasItsMeanAndSd) {
  const auto x =
      Sample(Parse(R"({"controller.kd": {"normal": {"mean": 3, "sd": 0.5}}})"));
  const double var = 0.25;
  ExpectMoments(x, 3, var, 3 * var * var);
}

// Moments of N(mean, sd^2) cut to [lo, hi], from the standard formulas.
void ExpectTruncatedMoments(const std::vector<double>& x, double mean,
                            double sd, double lo, double hi) {
  const double a = (lo - mean) / sd, b = (hi - mean) / sd;
  // Above the mean, the mass from the upper tail (Phi(b) - Phi(a) would be
  // two numbers near 1).
  const double z = a > 0 ? Phi(-a) - Phi(-b) : Phi(b) - Phi(a);
  const double d1 = (Pdf(a) - Pdf(b)) / z;
  const double d2 = (a * Pdf(a) - b * Pdf(b)) / z;
  const double m = mean + sd * d1;
  const double var = sd * sd * (1 + d2 - d1 * d1);
  for (double v : x) {
    EXPECT_GE(v, lo);
    EXPECT_LE(v, hi);
  }
  const Moments s = Of(x);
  const double n = x.size();
  EXPECT_NEAR(s.mean, m, kSe * std::sqrt(var / n));
  // A truncated normal's kurtosis is below the normal's, so the normal's m4
  // (3 var^2) bounds the variance's standard error.
  EXPECT_NEAR(s.var, var, kSe * var * std::sqrt(2 / n));
}

TEST(UncertaintyTest, TruncatedNormalIsInItsBoundsWithItsMeanAndSd) {
  ExpectTruncatedMoments(
      Sample(Parse(R"({"controller.kd": {"normal": {"mean": 1, "sd": 2,
                                                   "bounds": [0, 6]}}})")),
      1, 2, 0, 6);
}

TEST(UncertaintyTest, TruncatedNormalFarInTheUpperTailKeepsItsDigits) {
  // [8, 9] sd above the mean: 1 - CDF(8) is 6e-16, which 1 - p cannot
  // represent; the mirrored interval's CDF values can.
  ExpectTruncatedMoments(
      Sample(Parse(R"({"controller.kd": {"normal": {"mean": 0, "sd": 1,
                                                   "bounds": [8, 9]}}})")),
      0, 1, 8, 9);
}

TEST(UncertaintyTest, ChoiceDrawsEachValueEquallyOften) {
  const auto x =
      Sample(Parse(R"({"controller.kd": {"choice": [100, 200, 300, 400]}})"));
  std::map<double, int> counts;
  for (double v : x) ++counts[v];
  ASSERT_EQ(counts.size(), 4u);
  const double p = 0.25, se = std::sqrt(p * (1 - p) / kDraws);
  for (const auto& [v, c] : counts) {
    EXPECT_TRUE(v == 100 || v == 200 || v == 300 || v == 400) << v;
    EXPECT_NEAR(c / double(kDraws), p, kSe * se) << v;
  }
}

TEST(UncertaintyTest, ChoiceOfStringsForAStringField) {
  const UncertaintyBlock b =
      Parse(R"({"controller.qp_solver": {"choice": ["riccati", "alglib"]}})");
  std::map<std::string, int> seen;
  for (int i = 0; i < 64; ++i)
    ++seen[UncertaintyDraw(b, Spec(), i)[0].second.get<std::string>()];
  EXPECT_EQ(seen.size(), 2u);
}

TEST(UncertaintyTest, RelativeScalesTheNominalValue) {
  const auto x =
      Sample(Parse(R"({"controller.kd": {"relative": [-0.3, 0.3]}})"));
  for (double v : x) {
    EXPECT_GE(v, 800 * 0.7 - 1e-9);
    EXPECT_LE(v, 800 * 1.3 + 1e-9);
  }
  const double w = 0.6 * 800;
  ExpectMoments(x, 800, w * w / 12, std::pow(w, 4) / 80);
}

TEST(UncertaintyTest, RelativeOnAPerJointListDrawsEachJointOnItsOwnStream) {
  const UncertaintyBlock b =
      Parse(R"({"controller.w_q": {"relative": [-0.3, 0.3]}})");
  const std::vector<double> nominal = {100, 200, 400};
  std::vector<std::vector<double>> u(3);  // each joint's relative change
  for (int i = 0; i < kDraws; ++i) {
    const auto d = UncertaintyDraw(b, Spec(), i);
    ASSERT_EQ(d.size(), 1u);
    EXPECT_EQ(d[0].first, "controller.w_q");
    ASSERT_TRUE(d[0].second.is_array());
    ASSERT_EQ(d[0].second.size(), 3u);
    for (size_t j = 0; j < 3; ++j) {
      const double v = d[0].second[j].get<double>();
      EXPECT_GE(v, nominal[j] * 0.7 - 1e-9);
      EXPECT_LE(v, nominal[j] * 1.3 + 1e-9);
      u[j].push_back(v / nominal[j] - 1);
    }
  }
  // Independent streams: each joint uniform on [-0.3, 0.3], and pairwise
  // correlations within 4 standard errors (1/sqrt(n)) of 0.
  for (size_t j = 0; j < 3; ++j)
    ExpectMoments(u[j], 0, 0.36 / 12, std::pow(0.6, 4) / 80);
  for (size_t j = 0; j < 3; ++j) {
    for (size_t k = j + 1; k < 3; ++k) {
      double c = 0;
      for (int i = 0; i < kDraws; ++i) c += u[j][i] * u[k][i];
      c /= kDraws * (0.36 / 12);
      EXPECT_NEAR(c, 0, kSe / std::sqrt(kDraws)) << j << "," << k;
    }
  }
}

TEST(UncertaintyTest, IntegerRoundsTheDraw) {
  const UncertaintyBlock b =
      Parse(R"({"sensors.seed": {"uniform": [1, 1000000], "integer": true}})");
  std::map<int64_t, int> seen;
  for (int i = 0; i < 100; ++i) {
    const Json v = UncertaintyDraw(b, Spec(), i)[0].second;
    ASSERT_TRUE(v.is_number_integer()) << v;
    ++seen[v.get<int64_t>()];
  }
  EXPECT_GT(seen.size(), 95u);
}

// --- Streams
// -------------------------------------------------------------------

TEST(UncertaintyTest, AddingAFieldLeavesTheOthersDrawsUnchanged) {
  const UncertaintyBlock one =
      Parse(R"({"controller.kd": {"uniform": [1, 2]}})");
  // Sorted before and after kd, so it shifts kd's position both ways.
  const UncertaintyBlock three = Parse(R"({
      "controller.horizon": {"choice": [10, 20]},
      "controller.kd": {"uniform": [1, 2]},
      "sensors.seed": {"uniform": [1, 9], "integer": true}})");
  for (int i = 0; i < 50; ++i) {
    const auto a = UncertaintyDraw(one, Spec(), i);
    const auto b = UncertaintyDraw(three, Spec(), i);
    ASSERT_EQ(b.size(), 3u);
    EXPECT_EQ(b[1].first, "controller.kd");
    EXPECT_EQ(a[0].second, b[1].second) << i;
  }
}

TEST(UncertaintyTest, ADrawDependsOnlyOnItsIndexNotOnTheOrderOfCalls) {
  const UncertaintyBlock b =
      Parse(R"({"controller.kd": {"normal": {"mean": 0, "sd": 1}}})");
  std::vector<Json> forward, backward(20);
  for (int i = 0; i < 20; ++i)
    forward.push_back(UncertaintyDraw(b, Spec(), i)[0].second);
  for (int i = 19; i >= 0; --i)
    backward[i] = UncertaintyDraw(b, Spec(), i)[0].second;
  EXPECT_EQ(forward, backward);
  EXPECT_EQ(UncertaintyDraw(b, Spec(), 13)[0].second, forward[13]);
  EXPECT_NE(forward[0], forward[1]);
}

TEST(UncertaintyTest, TheSeedAndThePathKeyTheStream) {
  const auto a =
      Sample(Parse(R"({"controller.kd": {"uniform": [0, 1]}})", 7), 8);
  const auto b =
      Sample(Parse(R"({"controller.kd": {"uniform": [0, 1]}})", 8), 8);
  const auto c = Sample(Parse(R"({"duration": {"uniform": [0, 1]}})", 7), 8);
  for (int i = 0; i < 8; ++i) {
    EXPECT_NE(a[i], b[i]) << i;
    EXPECT_NE(a[i], c[i]) << i;
  }
}

TEST(UncertaintyTest, DrawsArePortableIntegerArithmetic) {
  // Uniform draws use no libm: these bits are splitmix64's on any machine.
  // A change here changes every shipped uncertainty study's numbers.
  const auto x = Sample(Parse(R"({"controller.kd": {"uniform": [0, 1]}})"), 2);
  EXPECT_EQ(FormatNumber(x[0], kShortestDigits) + " " +
                FormatNumber(x[1], kShortestDigits),
            "0.7427775431927526 0.8303643391665677");
}

TEST(UncertaintyTest, NormalQuantileInvertsTheCdf) {
  EXPECT_NEAR(NormalQuantile(0.975), 1.959963984540054, 1e-14);
  EXPECT_EQ(NormalQuantile(0.5), 0.0);
  for (double p : {1e-300, 1e-20, 1e-5, 0.01, 0.3, 0.7, 0.99, 1 - 1e-12}) {
    const double x = NormalQuantile(p);
    const double back = x < 0 ? Phi(x) : 1 - Phi(-x);
    EXPECT_NEAR(back / p, 1, 1e-12) << p;
  }
}

// --- Errors
// -------------------------------------------------------------------

void ExpectParseError(const std::string& params, const std::string& path,
                      const std::string& part) {
  EXPECT_INPUT_ERROR([&] { Parse(params); }, path, part);
}

TEST(UncertaintyTest, EveryBadBlockIsAnInputErrorNamingItsPath) {
  const std::string p = "uncertainty.parameters.controller.kd";
  ExpectParseError(R"({"controller.kd": {"gamma": [1, 2]}})", p + ".gamma",
                   "unknown distribution 'gamma': expected one of uniform, "
                   "log_uniform, normal, choice, relative");
  ExpectParseError(R"({"controller.kd": {}})", p, "expected one distribution");
  ExpectParseError(
      R"({"controller.kd": {"uniform": [1, 2], "relative": [0, 1]}})", p,
      "expected exactly one distribution, got relative and uniform");
  ExpectParseError(R"({"controller.kd": {"uniform": [2, 1]}})", p + ".uniform",
                   "expected LO < HI, got LO = 2, HI = 1");
  ExpectParseError(R"({"controller.kd": {"relative": [0.1, 0.1]}})",
                   p + ".relative", "expected LO < HI, got LO = 0.1, HI = 0.1");
  ExpectParseError(R"({"controller.kd": {"uniform": [1]}})", p + ".uniform",
                   "expected [LO, HI]");
  ExpectParseError(R"({"controller.kd": {"uniform": ["a", 2]}})",
                   p + ".uniform.0", "expected a number");
  ExpectParseError(R"({"controller.kd": {"uniform": [-1e308, 1e308]}})",
                   p + ".uniform",
                   "expected a range whose width HI - LO is a "
                   "finite number, got LO = -1e+308, HI = 1e+308");
  ExpectParseError(R"({"controller.kd": {"normal": {"mean": 0, "sd": 1e307}}})",
                   p + ".normal",
                   "expected mean +- 40 sd to be finite numbers");
  ExpectParseError(R"({"controller.kd": {"log_uniform": [0, 2]}})",
                   p + ".log_uniform", "log_uniform needs LO > 0, got LO = 0");
  ExpectParseError(R"({"controller.kd": {"normal": {"mean": 1, "sd": 0}}})",
                   p + ".normal.sd", "expected a number > 0");
  ExpectParseError(R"({"controller.kd": {"normal": {"sd": 1}}})",
                   p + ".normal.mean", "missing");
  ExpectParseError(
      R"({"controller.kd": {"normal": {"mean": 0, "sd": 1, "bounds": [3, 3]}}})",
      p + ".normal.bounds", "expected LO < HI");
  ExpectParseError(
      R"({"controller.kd": {"normal": {"mean": 0, "sd": 1, "bounds": [40, 41]}}})",
      p + ".normal.bounds", "expected bounds that hold probability mass");
  ExpectParseError(
      R"({"controller.kd": {"normal": {"mean": 0, "sd": 1, "bound": [0, 1]}}})",
      p + ".normal.bound", "unknown");
  ExpectParseError(R"({"controller.kd": {"choice": []}})", p + ".choice",
                   "expected a non-empty list of values");
  ExpectParseError(R"({"controller.kd": {"choice": [1], "integer": true}})",
                   p + ".integer", "expected no \"integer\" with choice");
  ExpectParseError(R"({"controller..kd": {"uniform": [1, 2]}})",
                   "uncertainty.parameters.controller..kd",
                   "expected a dotted path");
  ExpectParseError(R"({})", "uncertainty.parameters",
                   "expected at least one path to draw");
}

TEST(UncertaintyTest, BadBlockFieldsAreInputErrors) {
  auto parse = [](const std::string& text) {
    return [text] {
      ParseUncertainty(Json::parse(text), "exp.json", "uncertainty");
    };
  };
  EXPECT_INPUT_ERROR(parse(R"({"draws": 2})"), "uncertainty.parameters",
                     "missing required field");
  EXPECT_INPUT_ERROR(parse(R"({"draws": 0, "parameters": {}})"),
                     "uncertainty.draws", "expected a number in [1, ");
  EXPECT_INPUT_ERROR(parse(R"({"seed": -1, "parameters": {}})"),
                     "uncertainty.seed", "expected an integer >= 0");
  EXPECT_INPUT_ERROR(
      parse(R"({"sead": 1, "parameters": {"a": {"uniform": [0, 1]}}})"),
      "uncertainty.sead", "unknown");
  EXPECT_INPUT_ERROR(parse(R"([1])"), "uncertainty", "expected an object");
  const UncertaintyBlock b = ParseUncertainty(
      Json::parse(R"({"parameters": {"a": {"uniform": [0, 1]}}})"), "exp.json",
      "uncertainty");
  EXPECT_EQ(b.seed, 1u);
  EXPECT_EQ(b.draws, 0);
}

TEST(UncertaintyTest, APathThatIsNoNumericFieldOfTheSpecIsAnInputError) {
  const std::string p = "uncertainty.parameters.";
  auto check = [](const std::string& params) {
    return [params] { CheckUncertaintyPaths(Parse(params), Spec()); };
  };
  EXPECT_INPUT_ERROR(check(R"({"controller.kdd": {"uniform": [1, 2]}})"),
                     p + "controller.kdd", "kd");  // lists the keys there
  EXPECT_INPUT_ERROR(
      check(R"({"controller.qp_solver": {"relative": [-0.1, 0.1]}})"),
      p + "controller.qp_solver",
      "controller.qp_solver is not a numeric field of the spec");
  EXPECT_INPUT_ERROR(
      check(R"({"controller.output_max_m": {"uniform": [0, 1]}})"),
      p + "controller.output_max_m", "is not a numeric field");
  EXPECT_INPUT_ERROR(check(R"({"controller.kd": {"choice": [1, "x"]}})"),
                     p + "controller.kd.choice.1",
                     "expected a number like the spec's controller.kd, got "
                     "string \"x\"");
  // The draw checks too (a spec whose grid point lacks the path).
  EXPECT_INPUT_ERROR(
      [] {
        UncertaintyDraw(Parse(R"({"controller.kp": {"uniform": [1, 2]}})"),
                        Spec(), 0);
      },
      p + "controller.kp", "");
  // A draw that is no finite number.
  const Json huge = Json::parse(R"({"controller": {"kd": 1e308}})");
  EXPECT_INPUT_ERROR(
      [&] {
        UncertaintyDraw(Parse(R"({"controller.kd": {"relative": [1, 2]}})"),
                        huge, 0);
      },
      p + "controller.kd",
      "the draw of controller.kd is inf, not a finite number");
  EXPECT_NO_THROW(
      CheckUncertaintyPaths(Parse(R"({"controller.w_q": {"uniform": [1, 2]},
                "controller.w_q.1": {"normal": {"mean": 1, "sd": 2}},
                "controller.kd": {"choice": [1, 2.5]}})"),
                            Spec()));
}

}  // namespace
}  // namespace ortholab
