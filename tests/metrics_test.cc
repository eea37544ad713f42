#include "metrics/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <vector>

namespace ortholab {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Trace {
  std::vector<double> t_s, y, r;
};

// Samples f on t = i * dt_s for i = 0..n-1 (products, not sums, so the
// grid has no accumulated rounding).
Trace Sample(double dt_s, int n, const std::function<double(double)>& f,
             double reference) {
  Trace tr;
  for (int i = 0; i < n; ++i) {
    const double t = i * dt_s;
    tr.t_s.push_back(t);
    tr.y.push_back(f(t));
    tr.r.push_back(reference);
  }
  return tr;
}

Metrics Compute(const Trace& tr, const MetricsConfig& c = {}) {
  return ComputeMetrics(tr.t_s, tr.y, tr.r, c);
}

// Unit step response of w^2 / (s^2 + 2 z w s + w^2).
double SecondOrderStep(double z, double w, double t) {
  const double wd = w * std::sqrt(1.0 - z * z);
  return 1.0 -
         std::exp(-z * w * t) *
             (std::cos(wd * t) + z / std::sqrt(1.0 - z * z) * std::sin(wd * t));
}

// Last time |y(t) - 1| = band, found independently of the metric: start at
// the envelope bound (after which |y - 1| < band), scan back finely to the
// first point outside the band, then bisect the crossing.
double ExactSettlingTime(double z, double w, double band) {
  const double t_env =
      -std::log(band * std::sqrt(1.0 - z * z)) / (z * w);  // envelope = band
  auto outside = [&](double t) {
    return std::fabs(SecondOrderStep(z, w, t) - 1.0) > band;
  };
  const double h = 1e-6;
  double hi = t_env;
  while (!outside(hi - h)) hi -= h;
  double lo = hi - h;  // outside
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (outside(mid) ? lo : hi) = mid;
  }
  return hi;
}

class SecondOrderTest : public ::testing::TestWithParam<double> {};

TEST_P(SecondOrderTest, OvershootAndSettlingMatchClosedForm) {
  const double z = GetParam();
  const double w = 10.0;  // rad/s
  const double dt_s = 1e-4;
  const int n = 80001;  // 8 s: every zeta here settles well before the end
  const Trace tr = Sample(
      dt_s, n, [&](double t) { return SecondOrderStep(z, w, t); }, 1.0);

  const Metrics m = Compute(tr);
  EXPECT_EQ(m.samples, n);
  EXPECT_DOUBLE_EQ(m.scale, 1.0);
  EXPECT_DOUBLE_EQ(m.band_abs, 0.02);

  // The nearest sample is within dt of the peak and y' = 0 there, so the
  // sampled peak is low by at most |y''|max dt^2 / 2 with
  // |y''| <= w^2 / sqrt(1 - z^2).
  const double mp_pct = 100.0 * std::exp(-z * kPi / std::sqrt(1.0 - z * z));
  const double tol_pct =
      100.0 * 0.5 * w * w / std::sqrt(1.0 - z * z) * dt_s * dt_s + 1e-9;
  EXPECT_NEAR(m.overshoot_pct, mp_pct, tol_pct) << "zeta " << z;
  EXPECT_LE(m.overshoot_pct, mp_pct + 1e-9);  // sampling can only miss peak

  ASSERT_TRUE(m.settling_time_s.has_value());
  const double ts_exact = ExactSettlingTime(z, w, 0.02);
  // The reported time is the first sample at or after the last crossing.
  EXPECT_GE(*m.settling_time_s, ts_exact - 1e-9) << "zeta " << z;
  EXPECT_LE(*m.settling_time_s, ts_exact + dt_s) << "zeta " << z;
}

INSTANTIATE_TEST_SUITE_P(Zetas, SecondOrderTest,
                         ::testing::Values(0.2, 0.5, 0.7));

TEST(MetricsTest, FirstOrderHasNoOvershootAndSettlesAtTauLn50) {
  const double tau_s = 0.5;
  const double dt_s = 1e-4;
  const Trace tr = Sample(
      dt_s, 50001, [&](double t) { return 1.0 - std::exp(-t / tau_s); }, 1.0);
  const Metrics m = Compute(tr);
  EXPECT_EQ(m.overshoot_pct, 0.0);
  ASSERT_TRUE(m.settling_time_s.has_value());
  const double ts_exact = -tau_s * std::log(0.02);
  EXPECT_GE(*m.settling_time_s, ts_exact - 1e-9);
  EXPECT_LE(*m.settling_time_s, ts_exact + dt_s);
}

TEST(MetricsTest, BandFractionChangesSettlingTime) {
  const double tau_s = 0.5;
  const double dt_s = 1e-4;
  const Trace tr = Sample(
      dt_s, 50001, [&](double t) { return 1.0 - std::exp(-t / tau_s); }, 1.0);
  MetricsConfig c;
  c.band_fraction = 0.05;
  const Metrics m = Compute(tr, c);
  EXPECT_DOUBLE_EQ(m.band_abs, 0.05);
  ASSERT_TRUE(m.settling_time_s.has_value());
  EXPECT_NEAR(*m.settling_time_s, -tau_s * std::log(0.05), dt_s);
}

TEST(MetricsTest, ConstantOffsetGivesSteadyErrorEqualToOffset) {
  const Trace tr = Sample(
      0.01, 1001, [](double) { return 2.0 + 0.3; }, 2.0);
  const Metrics m = Compute(tr);
  EXPECT_NEAR(m.steady_error, 0.3, 1e-12);
  EXPECT_NEAR(m.rms_error, 0.3, 1e-12);
  EXPECT_NEAR(m.max_error, 0.3, 1e-12);
  // The offset is in the step direction, so it is overshoot too.
  EXPECT_NEAR(m.overshoot_pct, 15.0, 1e-9);
}

TEST(MetricsTest, SteadyErrorIsMeanAbsoluteOverLastTenPercent) {
  // Error 5 before t = 8.5 s; |e| = |t - 9| after, whose mean over the last
  // 10 % ([9, 10] s) is 0.5 but over the last 5 % or 20 % is not.
  const Trace tr = Sample(
      0.01, 1001, [](double t) { return t < 8.5 ? 5.0 : (9.0 - t); }, 0.0);
  MetricsConfig c;
  c.scale = 1.0;
  const Metrics m = Compute(tr, c);
  EXPECT_NEAR(m.steady_error, 0.5, 0.006);
}

TEST(MetricsTest, SteadyWindowSecondsOverridesDefault) {
  const Trace tr = Sample(
      0.01, 1001, [](double t) { return t < 8.5 ? 5.0 : (9.0 - t); }, 0.0);
  MetricsConfig c;
  c.scale = 1.0;
  c.steady_window_s = 0.5;  // [9.5, 10] s: mean |t - 9| = 0.75
  EXPECT_NEAR(Compute(tr, c).steady_error, 0.75, 0.006);
  c.steady_window_s = 0.0;  // just the last sample
  EXPECT_NEAR(Compute(tr, c).steady_error, 1.0, 1e-12);
}

TEST(MetricsTest, SteadyErrorUsesAbsoluteValue) {
  // Alternating +-0.2 would average to 0 without the absolute value.
  Trace tr;
  for (int i = 0; i <= 100; ++i) {
    tr.t_s.push_back(i * 0.1);
    tr.r.push_back(1.0);
    tr.y.push_back(1.0 + (i % 2 == 0 ? 0.2 : -0.2));
  }
  EXPECT_NEAR(Compute(tr).steady_error, 0.2, 1e-12);
}

TEST(MetricsTest, RmsAndMaxOfKnownError) {
  const Trace tr{{0, 1, 2, 3}, {4, -3, 1, 1}, {1, 1, 1, 1}};  // e = 3,-4,0,0
  const Metrics m = Compute(tr);
  EXPECT_DOUBLE_EQ(m.rms_error, 2.5);  // sqrt((9 + 16) / 4)
  EXPECT_DOUBLE_EQ(m.max_error, 4.0);
  EXPECT_DOUBLE_EQ(m.overshoot_pct, 300.0);  // max s*e = 3 over R = 1
}

TEST(MetricsTest, WindowSelectsSamplesInclusive) {
  Trace tr;
  for (int i = 0; i <= 10; ++i) {
    tr.t_s.push_back(i);
    tr.r.push_back(1.0);
    // Large errors outside [2, 5] must not leak into the result.
    tr.y.push_back(i >= 2 && i <= 5 ? 1.0 + 0.1 * i : 100.0);
  }
  MetricsConfig c;
  c.t0_s = 2.0;
  c.t1_s = 5.0;
  Metrics m = Compute(tr, c);
  EXPECT_EQ(m.samples, 4);
  EXPECT_DOUBLE_EQ(m.t0_s, 2.0);
  EXPECT_DOUBLE_EQ(m.t1_s, 5.0);
  EXPECT_DOUBLE_EQ(m.max_error, 0.5);

  // Bounds between samples snap inward to the samples actually used.
  c.t0_s = 2.5;
  c.t1_s = 4.5;
  m = Compute(tr, c);
  EXPECT_EQ(m.samples, 2);
  EXPECT_DOUBLE_EQ(m.t0_s, 3.0);
  EXPECT_DOUBLE_EQ(m.t1_s, 4.0);
  EXPECT_DOUBLE_EQ(m.max_error, 0.4);

  // Unset t1 runs to the end of the trace.
  c.t0_s = 6.0;
  c.t1_s.reset();
  m = Compute(tr, c);
  EXPECT_EQ(m.samples, 5);
  EXPECT_DOUBLE_EQ(m.t1_s, 10.0);
}

TEST(MetricsTest, SettlingTimeIsMeasuredFromWindowStart) {
  Trace tr;
  for (int i = 0; i <= 10; ++i) {
    tr.t_s.push_back(i);
    tr.r.push_back(1.0);
    tr.y.push_back(i < 6 ? 0.0 : 1.0);  // in band from t = 6 s
  }
  MetricsConfig c;
  c.t0_s = 2.0;
  const Metrics m = Compute(tr, c);
  ASSERT_TRUE(m.settling_time_s.has_value());
  EXPECT_DOUBLE_EQ(*m.settling_time_s, 4.0);
}

TEST(MetricsTest, AllInBandSettlesAtZero) {
  const Trace tr = Sample(
      0.1, 11, [](double) { return 1.01; }, 1.0);
  const Metrics m = Compute(tr);
  ASSERT_TRUE(m.settling_time_s.has_value());
  EXPECT_EQ(*m.settling_time_s, 0.0);
}

TEST(MetricsTest, ReentryIntoBandRestartsSettling) {
  // In band at t = 2, out again at t = 5, back in from t = 6.
  const Trace tr{{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10},
                 {0, 0.5, 1, 1, 1, 1.1, 1, 1, 1, 1, 1},
                 std::vector<double>(11, 1.0)};
  const Metrics m = Compute(tr);
  ASSERT_TRUE(m.settling_time_s.has_value());
  EXPECT_DOUBLE_EQ(*m.settling_time_s, 6.0);
}

TEST(MetricsTest, AhIsWeightedSumOfKnownParts) {
  // Overshoot 20 %, in band (|e| = 0.01 <= 0.02) from t = 4 s, steady
  // error 0.01 over [9, 10] s.
  const Trace tr{{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10},
                 {0, 0.5, 1.2, 0.9, 1.01, 1.01, 1.01, 1.01, 1.01, 1.01, 1.01},
                 std::vector<double>(11, 1.0)};
  Metrics m = Compute(tr);
  EXPECT_NEAR(m.overshoot_pct, 20.0, 1e-9);
  EXPECT_NEAR(m.steady_error, 0.01, 1e-12);
  ASSERT_TRUE(m.settling_time_s.has_value());
  EXPECT_DOUBLE_EQ(*m.settling_time_s, 4.0);
  ASSERT_TRUE(m.ah.has_value());
  EXPECT_NEAR(*m.ah, 0.3 * 20.0 + 0.5 * 0.01 + 0.2 * 4.0, 1e-9);

  MetricsConfig c;
  c.weights = {1.0, 100.0, 10.0};
  m = Compute(tr, c);
  ASSERT_TRUE(m.ah.has_value());
  EXPECT_NEAR(*m.ah, 20.0 + 1.0 + 40.0, 1e-9);
}

TEST(MetricsTest, DownwardStepOvershootIsBelowReference) {
  // Mirror of the AH case: r = -1, y dips to -1.2.
  const Trace tr{{0, 1, 2, 3, 4, 5, 6},
                 {0, -0.5, -1.2, -0.9, -1, -1, -1},
                 std::vector<double>(7, -1.0)};
  const Metrics m = Compute(tr);
  EXPECT_NEAR(m.overshoot_pct, 20.0, 1e-9);
  // Undershoot (y above r) is not overshoot for a downward step.
  EXPECT_DOUBLE_EQ(m.max_error, 1.0);
}

TEST(MetricsTest, ScaleIsMeasuredFromBaseline) {
  // Rest at 1 N, target 3 N: the move is 2 N, so 3.4 N peak is 20 %.
  const Trace tr{{0, 1, 2, 3, 4}, {1, 2.5, 3.4, 3, 3}, {3, 3, 3, 3, 3}};
  MetricsConfig c;
  c.baseline = 1.0;
  const Metrics m = Compute(tr, c);
  EXPECT_DOUBLE_EQ(m.scale, 2.0);
  EXPECT_DOUBLE_EQ(m.band_abs, 0.04);
  EXPECT_NEAR(m.overshoot_pct, 20.0, 1e-9);

  c.scale = 4.0;  // explicit scale wins
  EXPECT_NEAR(Compute(tr, c).overshoot_pct, 10.0, 1e-9);
}

TEST(MetricsTest, NeverSettledGivesNullSettlingAndCensoredAh) {
  const Trace tr{{0, 1, 2, 3}, {0, 1, 1, 1.5}, {1, 1, 1, 1}};
  const Metrics m = Compute(tr);
  EXPECT_FALSE(m.settling_time_s.has_value());
  EXPECT_FALSE(m.settled);
  // AH counts the whole 3 s window as the settling time.
  ASSERT_TRUE(m.ah.has_value());
  EXPECT_NEAR(*m.ah, 0.3 * m.overshoot_pct + 0.5 * m.steady_error + 0.2 * 3.0,
              1e-12);
  const nlohmann::json j = MetricsToJson(m);
  ASSERT_TRUE(j.contains("settling_time_s"));
  EXPECT_TRUE(j["settling_time_s"].is_null());
  EXPECT_EQ(j["settled"], false);
  EXPECT_DOUBLE_EQ(j["ah"].get<double>(), *m.ah);
  EXPECT_DOUBLE_EQ(j["overshoot_pct"].get<double>(), 50.0);
}

TEST(MetricsTest, JsonHasEveryFieldWithValues) {
  const Trace tr{{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10},
                 {0, 0.5, 1.2, 0.9, 1.01, 1.01, 1.01, 1.01, 1.01, 1.01, 1.01},
                 std::vector<double>(11, 1.0)};
  const Metrics m = Compute(tr);
  const nlohmann::json j = MetricsToJson(m);
  EXPECT_EQ(j.size(), 12u);
  EXPECT_EQ(j.at("settled"), true);
  EXPECT_DOUBLE_EQ(j.at("overshoot_pct").get<double>(), m.overshoot_pct);
  EXPECT_DOUBLE_EQ(j.at("steady_error").get<double>(), m.steady_error);
  EXPECT_DOUBLE_EQ(j.at("settling_time_s").get<double>(), 4.0);
  EXPECT_DOUBLE_EQ(j.at("ah").get<double>(), *m.ah);
  EXPECT_DOUBLE_EQ(j.at("rms_error").get<double>(), m.rms_error);
  EXPECT_DOUBLE_EQ(j.at("max_error").get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(j.at("t0_s").get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(j.at("t1_s").get<double>(), 10.0);
  EXPECT_DOUBLE_EQ(j.at("scale").get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(j.at("band_abs").get<double>(), 0.02);
  EXPECT_EQ(j.at("samples").get<int>(), 11);
}

TEST(MetricsTest, InvalidInputsThrow) {
  const std::vector<double> t{0, 1, 2, 3};
  const std::vector<double> y{0, 1, 1, 1};
  const std::vector<double> r{1, 1, 1, 1};
  const MetricsConfig ok;
  EXPECT_NO_THROW(ComputeMetrics(t, y, r, ok));

  // Sizes differ.
  EXPECT_THROW(ComputeMetrics(t, {0, 1, 1}, r, ok), std::invalid_argument);
  EXPECT_THROW(ComputeMetrics(t, y, {1, 1}, ok), std::invalid_argument);
  // Time not strictly increasing, or not finite.
  EXPECT_THROW(ComputeMetrics({0, 1, 1, 3}, y, r, ok), std::invalid_argument);
  EXPECT_THROW(ComputeMetrics({0, 2, 1, 3}, y, r, ok), std::invalid_argument);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(ComputeMetrics({0, 1, nan, 3}, y, r, ok), std::invalid_argument);
  // Fewer than two samples in the window, or an empty window.
  MetricsConfig c;
  c.t0_s = 3.0;
  EXPECT_THROW(ComputeMetrics(t, y, r, c), std::invalid_argument);
  c.t0_s = 1.2;
  c.t1_s = 1.8;
  EXPECT_THROW(ComputeMetrics(t, y, r, c), std::invalid_argument);
  c.t0_s = 3.0;
  c.t1_s = 1.0;  // t1 before t0
  EXPECT_THROW(ComputeMetrics(t, y, r, c), std::invalid_argument);
  EXPECT_THROW(ComputeMetrics({}, {}, {}, ok), std::invalid_argument);
  // Non-finite signal or reference inside the window...
  EXPECT_THROW(ComputeMetrics(t, {0, nan, 1, 1}, r, ok), std::invalid_argument);
  EXPECT_THROW(ComputeMetrics(t, y, {1, 1, inf, 1}, ok), std::invalid_argument);
  // ...but not outside it.
  c = MetricsConfig();
  c.t0_s = 2.0;
  EXPECT_NO_THROW(ComputeMetrics(t, {nan, 1, 1, 1}, r, c));
  // Zero scale: reference equals the baseline; or a bad explicit scale.
  EXPECT_THROW(ComputeMetrics(t, y, {0, 0, 0, 0}, ok), std::invalid_argument);
  c = MetricsConfig();
  c.baseline = 1.0;
  EXPECT_THROW(ComputeMetrics(t, y, r, c), std::invalid_argument);
  c = MetricsConfig();
  c.scale = 0.0;
  EXPECT_THROW(ComputeMetrics(t, y, r, c), std::invalid_argument);
  c.scale = -1.0;
  EXPECT_THROW(ComputeMetrics(t, y, r, c), std::invalid_argument);
  // Band fraction must be positive.
  c = MetricsConfig();
  c.band_fraction = 0.0;
  EXPECT_THROW(ComputeMetrics(t, y, r, c), std::invalid_argument);
  c.band_fraction = -0.02;
  EXPECT_THROW(ComputeMetrics(t, y, r, c), std::invalid_argument);
  c = MetricsConfig();
  c.steady_window_s = -1.0;
  EXPECT_THROW(ComputeMetrics(t, y, r, c), std::invalid_argument);
}

TEST(MetricsTest, ZeroScaleMessageNamesTheSetting) {
  try {
    ComputeMetrics({0, 1}, {0, 0}, {0, 0}, MetricsConfig());
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("metrics.scale"), std::string::npos)
        << e.what();
  }
}

// A disturbance at t = 1 s: e jumps to +35, falls linearly to -10 at 1.5 s
// (the crossing), back to 0 at 2 s. Before it, a dip to -20 at 0.5 s that
// the recovery must not count.
Trace Disturbance(double dt_s) {
  Trace tr;
  const int n = static_cast<int>(std::lround(3.0 / dt_s)) + 1;
  for (int i = 0; i < n; ++i) {
    const double t = i * dt_s;
    double e = 0.0;
    if (t > 0.25 && t < 0.75) e = -20.0 * (1.0 - std::fabs(t - 0.5) / 0.25);
    if (t >= 1.0 && t <= 1.5) e = 35.0 - 90.0 * (t - 1.0);
    if (t > 1.5 && t < 2.0) e = -10.0 + 20.0 * (t - 1.5);
    tr.t_s.push_back(t);
    tr.y.push_back(40.0 + e);
    tr.r.push_back(40.0);
  }
  return tr;
}

TEST(MetricsTest, FromPeakScoresTheRecoveryFromTheLargestError) {
  const double dt_s = 0.001;
  Trace tr = Disturbance(dt_s);
  MetricsConfig c;
  c.from_peak = true;
  Metrics m = Compute(tr, c);
  ASSERT_TRUE(m.peak_error && m.peak_time_s);
  EXPECT_NEAR(*m.peak_error, 35.0, 1e-9);
  EXPECT_NEAR(*m.peak_time_s, 1.0, 1e-12);
  // The crossing after the peak, as a percentage of R = 40 N; the -20 dip
  // before the peak is not part of the recovery.
  EXPECT_NEAR(m.overshoot_pct, 100.0 * 10.0 / 40.0, 1e-9);
  // Inside the 0.8 N band from e = -0.8 on the way back: t = 1.5 + 9.2 / 20.
  ASSERT_TRUE(m.settling_time_s);
  EXPECT_NEAR(*m.settling_time_s, 0.5 + 9.2 / 20.0, dt_s + 1e-9);
  EXPECT_NEAR(
      *m.ah,
      0.3 * m.overshoot_pct + 0.5 * m.steady_error + 0.2 * *m.settling_time_s,
      1e-12);
  // The same window without from_peak: overshoot is the peak itself and
  // settling counts from the window's start; no peak keys.
  Metrics plain = Compute(tr);
  EXPECT_NEAR(plain.overshoot_pct, 100.0 * 35.0 / 40.0, 1e-9);
  EXPECT_NEAR(*plain.settling_time_s, 1.96, dt_s + 1e-9);
  EXPECT_FALSE(plain.peak_error);
  EXPECT_FALSE(MetricsToJson(plain).contains("peak_error"));
  EXPECT_DOUBLE_EQ(MetricsToJson(m)["peak_time_s"].get<double>(), 1.0);
}

TEST(MetricsTest, FromPeakUnsettledCountsTheRestOfTheWindow) {
  Trace tr = Disturbance(0.001);
  MetricsConfig c;
  c.from_peak = true;
  c.t1_s = 1.7;  // ends before the error is back inside the band
  Metrics m = Compute(tr, c);
  EXPECT_FALSE(m.settled);
  EXPECT_NEAR(
      *m.ah,
      0.3 * m.overshoot_pct + 0.5 * m.steady_error + 0.2 * (m.t1_s - 1.0),
      1e-9);
  // A downward disturbance: the peak is negative and the crossing positive.
  for (double& y : tr.y) y = 80.0 - y;
  MetricsConfig whole;
  whole.from_peak = true;
  Metrics down = Compute(tr, whole);
  EXPECT_NEAR(*down.peak_error, -35.0, 1e-9);
  EXPECT_NEAR(down.overshoot_pct, 25.0, 1e-9);
}

// Step-response metrics fit a reference that leaves the baseline to one
// side; they are null, with the reason, for one at rest or one that crosses.
TEST(MetricsTest, StepMetricsOnlyForAReferenceThatMovesToOneSide) {
  const std::vector<double> t{0, 1, 2, 3, 4};
  MetricsConfig c;
  c.scale = 1.0;
  // At rest: a regulation to 0 (paper B's hand force).
  Metrics rest = ComputeMetrics(t, {0.5, 2, 1, 0.2, 0.1}, {0, 0, 0, 0, 0}, c);
  EXPECT_NE(rest.step_na_reason.find("stays at the baseline"),
            std::string::npos);
  nlohmann::json j = MetricsToJson(rest);
  for (const char* k : {"overshoot_pct", "settling_time_s", "settled", "ah"})
    EXPECT_TRUE(j.at(k).is_null()) << k;
  EXPECT_EQ(j.at("step_metrics_na"), rest.step_na_reason);
  EXPECT_DOUBLE_EQ(j.at("max_error").get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j.at("rms_error").get<double>(), rest.rms_error);

  // Crossing: a two-sided sine.
  Metrics cross = ComputeMetrics(t, {0, 0.9, 0, -0.9, 0}, {0, 1, 0, -1, 0}, c);
  EXPECT_NE(cross.step_na_reason.find("crosses the baseline"),
            std::string::npos);
  EXPECT_TRUE(MetricsToJson(cross).at("ah").is_null());

  // One-sided moves keep them: a step, and a ramp or sine from rest (paper
  // A's T2 and T3, whose AH the paper defines).
  for (const std::vector<double>& r :
       {std::vector<double>{1, 1, 1, 1, 1}, std::vector<double>{0, 1, 2, 2, 2},
        std::vector<double>{0, 1, 2, 1, 0}}) {
    Metrics m = ComputeMetrics(t, {0, 1, 1, 1, 1}, r, c);
    EXPECT_TRUE(m.step_na_reason.empty());
    j = MetricsToJson(m);
    EXPECT_TRUE(j.at("ah").is_number());
    EXPECT_FALSE(j.contains("step_metrics_na"));
  }

  // A recovery from a peak is scored on the error, whatever the reference.
  c.from_peak = true;
  EXPECT_TRUE(ComputeMetrics(t, {0.5, 2, 1, 0.2, 0.1}, {0, 0, 0, 0, 0}, c)
                  .step_na_reason.empty());
}

}  // namespace
}  // namespace ortholab
