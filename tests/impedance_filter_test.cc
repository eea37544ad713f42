// SecondOrderFilter from controllers/impedance.h against the closed-form
// solution of m y'' + b y' + k y = u for a constant u.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "controllers/impedance.h"
#include "core/error.h"

namespace ortholab {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Params {
  double m, b, k;
};

struct State {
  double y, ydot;
};

// Exact y(t), y'(t) of m y'' + b y' + k y = u, y(0) = y0, y'(0) = v0.
State Exact(const Params& p, double u, double y0, double v0, double t) {
  const double disc = p.b * p.b - 4.0 * p.m * p.k;
  if (p.k == 0.0) {
    // m y'' + b y' = u: velocity relaxes to u / b (b > 0 here).
    const double v_inf = u / p.b, tau = p.m / p.b;
    const double e = std::exp(-t / tau);
    return {y0 + v_inf * t + (v0 - v_inf) * tau * (1.0 - e),
            v_inf + (v0 - v_inf) * e};
  }
  const double y_ss = u / p.k, d = y0 - y_ss;
  if (disc < 0) {
    const double sigma = p.b / (2.0 * p.m);
    const double wd = std::sqrt(-disc) / (2.0 * p.m);
    const double c2 = (v0 + sigma * d) / wd;
    const double e = std::exp(-sigma * t);
    const double c = std::cos(wd * t), s = std::sin(wd * t);
    return {y_ss + e * (d * c + c2 * s),
            e * ((-sigma * d + wd * c2) * c + (-sigma * c2 - wd * d) * s)};
  }
  // Overdamped: both roots negative; r1 in the cancellation-free form.
  const double sq = std::sqrt(disc);
  const double r1 = -2.0 * p.k / (p.b + sq);
  const double r2 = -(p.b + sq) / (2.0 * p.m);
  const double a = (v0 - r2 * d) / (r1 - r2), bb = d - a;
  const double e1 = std::exp(r1 * t), e2 = std::exp(r2 * t);
  return {y_ss + a * e1 + bb * e2, r1 * a * e1 + r2 * bb * e2};
}

// Steps the filter with `dts` (cycled) until `duration_s` and compares y and
// y' with the closed form at every sample, to `rel` of the largest |y| and
// |y'| along the exact trajectory.
void ExpectMatchesClosedForm(const Params& p, double u, double y0, double v0,
                             const std::vector<double>& dts, double duration_s,
                             double rel = 1e-9) {
  SecondOrderFilter f(p.m, p.b, p.k);
  f.Reset(y0, v0);
  std::vector<double> t_s = {0.0};
  for (size_t i = 0; t_s.back() < duration_s; ++i) {
    t_s.push_back(t_s.back() + dts[i % dts.size()]);
  }
  double y_scale = 0.0, v_scale = 0.0;
  for (double t : t_s) {
    const State e = Exact(p, u, y0, v0, t);
    y_scale = std::max(y_scale, std::fabs(e.y));
    v_scale = std::max(v_scale, std::fabs(e.ydot));
  }
  ASSERT_GT(y_scale, 0.0);
  ASSERT_GT(v_scale, 0.0);
  double worst_y = 0.0, worst_v = 0.0;
  for (size_t i = 1; i < t_s.size(); ++i) {
    f.Step(u, t_s[i] - t_s[i - 1]);
    const State e = Exact(p, u, y0, v0, t_s[i]);
    worst_y = std::max(worst_y, std::fabs(f.y() - e.y) / y_scale);
    worst_v = std::max(worst_v, std::fabs(f.ydot() - e.ydot) / v_scale);
    ASSERT_LE(std::fabs(f.y() - e.y), rel * y_scale)
        << "y at t = " << t_s[i] << " (step " << i << ")";
    ASSERT_LE(std::fabs(f.ydot() - e.ydot), rel * v_scale)
        << "ydot at t = " << t_s[i] << " (step " << i << ")";
  }
  char worst[64];
  std::snprintf(worst, sizeof(worst), "y %.2e, ydot %.2e", worst_y, worst_v);
  ::testing::Test::RecordProperty("worst_relative_error", worst);
}

// wn = 28.3 rad/s, zeta = b / (2 sqrt(m k)) = 0.18: rings for ~2 s. m != 1
// so that a filter forgetting to divide the input by m is caught.
constexpr Params kUnderdamped = {2.0, 20.0, 1600.0};
// The paper's defaults md = 1, bd = 100, kd = 800: zeta = 1.77.
constexpr Params kOverdamped = {1.0, 100.0, 800.0};

TEST(SecondOrderFilterTest, ClosedFormSanity) {
  // The reference solution itself: initial values and the static limit.
  for (const Params& p : {kUnderdamped, kOverdamped}) {
    const State s0 = Exact(p, 3.0, 0.2, -1.0, 0.0);
    EXPECT_NEAR(s0.y, 0.2, 1e-15);
    EXPECT_NEAR(s0.ydot, -1.0, 1e-13);
    const State inf = Exact(p, 3.0, 0.2, -1.0, 100.0);
    EXPECT_NEAR(inf.y, 3.0 / p.k, 1e-15);
    // Residual of the ODE by central differences.
    const double t = 0.137, h = 1e-5;
    const State a = Exact(p, 3.0, 0.2, -1.0, t - h);
    const State b = Exact(p, 3.0, 0.2, -1.0, t + h);
    const State c = Exact(p, 3.0, 0.2, -1.0, t);
    const double yddot = (b.ydot - a.ydot) / (2 * h);
    EXPECT_NEAR((b.y - a.y) / (2 * h), c.ydot, 1e-6);
    EXPECT_NEAR(p.m * yddot + p.b * c.ydot + p.k * c.y, 3.0, 1e-3);
  }
}

TEST(SecondOrderFilterTest, UnderdampedStepDt1ms) {
  ExpectMatchesClosedForm(kUnderdamped, 2.5, 0.0, 0.0, {1e-3}, 2.0);
}

TEST(SecondOrderFilterTest, UnderdampedStepDt7ms) {
  ExpectMatchesClosedForm(kUnderdamped, 2.5, 0.0, 0.0, {7e-3}, 2.0);
}

TEST(SecondOrderFilterTest, OverdampedStepDt1ms) {
  ExpectMatchesClosedForm(kOverdamped, -40.0, 0.0, 0.0, {1e-3}, 2.0);
}

TEST(SecondOrderFilterTest, OverdampedStepDt7ms) {
  ExpectMatchesClosedForm(kOverdamped, -40.0, 0.0, 0.0, {7e-3}, 2.0);
}

TEST(SecondOrderFilterTest, StepResponseFromRestOvershootsWhenUnderdamped) {
  // Independent of the closed form: zeta = 0.177 overshoots by
  // exp(-pi zeta / sqrt(1 - zeta^2)) = 57%; zeta > 1 never overshoots.
  SecondOrderFilter under(kUnderdamped.m, kUnderdamped.b, kUnderdamped.k);
  SecondOrderFilter over(kOverdamped.m, kOverdamped.b, kOverdamped.k);
  double peak_under = 0.0, peak_over = 0.0;
  for (int i = 0; i < 3000; ++i) {
    under.Step(kUnderdamped.k, 1e-3);  // static gain 1
    over.Step(kOverdamped.k, 1e-3);
    peak_under = std::max(peak_under, under.y());
    peak_over = std::max(peak_over, over.y());
  }
  const double zeta =
      kUnderdamped.b / (2.0 * std::sqrt(kUnderdamped.m * kUnderdamped.k));
  EXPECT_NEAR(peak_under,
              1.0 + std::exp(-kPi * zeta / std::sqrt(1.0 - zeta * zeta)), 2e-4);
  EXPECT_LE(peak_over, 1.0);
  EXPECT_NEAR(over.y(), 1.0, 1e-6);
  EXPECT_NEAR(under.y(), 1.0, 1e-6);
}

TEST(SecondOrderFilterTest, NonZeroInitialStateAndInput) {
  for (double dt : {1e-3, 7e-3}) {
    SCOPED_TRACE(dt);
    ExpectMatchesClosedForm(kUnderdamped, 5.0, 0.02, -0.3, {dt}, 2.0);
    ExpectMatchesClosedForm(kOverdamped, 5.0, 0.02, -0.3, {dt}, 2.0);
  }
}

TEST(SecondOrderFilterTest, ZeroStiffnessIsADampedMass) {
  // kd = 0 is a valid impedance (Range::NonNegative): y grows like u t / b.
  for (double dt : {1e-3, 7e-3}) {
    SCOPED_TRACE(dt);
    ExpectMatchesClosedForm({2.0, 50.0, 0.0}, 3.0, 0.0, 0.0, {dt}, 2.0);
  }
}

TEST(SecondOrderFilterTest, ChangingDtMidRunStaysExact) {
  // The discretisation is cached per dt; a changing period must re-derive it.
  ExpectMatchesClosedForm(kUnderdamped, 2.5, 0.0, 0.0,
                          {1e-3, 7e-3, 7e-3, 2.5e-3, 1e-3}, 2.0);
  ExpectMatchesClosedForm(kOverdamped, -40.0, 0.01, 0.0, {7e-3, 1e-3, 4e-3},
                          2.0);
}

TEST(SecondOrderFilterTest, CoarseAndFineStepsAgreeAtCommonTimes) {
  // 7 steps of 1 ms land on the same state as 1 step of 7 ms.
  SecondOrderFilter fine(kUnderdamped.m, kUnderdamped.b, kUnderdamped.k);
  SecondOrderFilter coarse(kUnderdamped.m, kUnderdamped.b, kUnderdamped.k);
  for (int n = 1; n <= 200; ++n) {
    for (int i = 0; i < 7; ++i) fine.Step(1.0, 1e-3);
    coarse.Step(1.0, 7e-3);
    // Scales: twice the static deflection 1 / k, and its speed scale.
    ASSERT_NEAR(fine.y(), coarse.y(), 1e-9 * (2.0 / 1600.0)) << "n = " << n;
    ASSERT_NEAR(fine.ydot(), coarse.ydot(), 1e-9 * 0.05) << "n = " << n;
  }
}

TEST(SecondOrderFilterTest, NonPositiveDtLeavesStateUnchanged) {
  SecondOrderFilter f(kUnderdamped.m, kUnderdamped.b, kUnderdamped.k);
  f.Reset(0.5, -0.2);
  f.Step(100.0, 0.0);
  EXPECT_EQ(f.y(), 0.5);
  EXPECT_EQ(f.ydot(), -0.2);
  f.Step(100.0, -1e-3);
  EXPECT_EQ(f.y(), 0.5);
  EXPECT_EQ(f.ydot(), -0.2);
  // And the next real step is still the exact one.
  f.Step(100.0, 7e-3);
  const State e = Exact(kUnderdamped, 100.0, 0.5, -0.2, 7e-3);
  EXPECT_NEAR(f.y(), e.y, 1e-12);
  EXPECT_NEAR(f.ydot(), e.ydot, 1e-10);
}

TEST(SecondOrderFilterTest, ResetSetsAndClearsState) {
  SecondOrderFilter f(kOverdamped.m, kOverdamped.b, kOverdamped.k);
  EXPECT_EQ(f.y(), 0.0);
  EXPECT_EQ(f.ydot(), 0.0);
  for (int i = 0; i < 100; ++i) f.Step(10.0, 1e-3);
  EXPECT_NE(f.y(), 0.0);
  f.Reset();
  EXPECT_EQ(f.y(), 0.0);
  EXPECT_EQ(f.ydot(), 0.0);
  f.Reset(1.5, 2.5);
  EXPECT_EQ(f.y(), 1.5);
  EXPECT_EQ(f.ydot(), 2.5);
}

// A broken invariant throws (a run turns it into status `error`), naming
// the check's file and line.
TEST(SecondOrderFilterTest, NonPositiveMassIsAnInternalError) {
  try {
    SecondOrderFilter(0.0, 1.0, 1.0);
    FAIL() << "no InternalError";
  } catch (const InternalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("filter mass must be > 0"), std::string::npos) << what;
    EXPECT_NE(what.find("impedance.cc:"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace ortholab
