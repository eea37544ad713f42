#include "metrics/stats.h"

#include <gtest/gtest.h>

#include <cmath>

namespace ortholab {
namespace {

std::vector<double> Times(double dt, int n) {
  std::vector<double> t(n);
  for (int i = 0; i < n; ++i) t[i] = i * dt;
  return t;
}

TEST(Stats, ClosedFormsOnARamp) {
  // y = t on [0, 1] sampled at 0.01: mean 0.5, rms sqrt(1/3 + h/2 + h^2/6)
  // for the discrete sum with h = 0.01 (sum k^2 h^2 / (n)).
  std::vector<double> t = Times(0.01, 101), y = t, none;
  EXPECT_NEAR(ComputeStat(StatKind::kMean, t, y, none, 0, {}), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(ComputeStat(StatKind::kMax, t, y, none, 0, {}), 1.0);
  EXPECT_DOUBLE_EQ(ComputeStat(StatKind::kMin, t, y, none, 0.25, {}), 0.25);
  double sum_sq = 0;
  for (double v : y) sum_sq += v * v;
  EXPECT_NEAR(ComputeStat(StatKind::kRms, t, y, none, 0, {}),
              std::sqrt(sum_sq / 101), 1e-12);
  // Window [0.2, 0.4] holds 21 samples with mean 0.3.
  EXPECT_NEAR(ComputeStat(StatKind::kMean, t, y, none, 0.2, 0.4), 0.3, 1e-12);
}

TEST(Stats, AbsoluteValuesAndErrors) {
  std::vector<double> t = {0, 1, 2, 3}, y = {-2, 1, -1, 0.5},
                      r = {0, 0.5, 0, 0};
  EXPECT_DOUBLE_EQ(ComputeStat(StatKind::kMeanAbs, t, y, {}, 0, {}), 1.125);
  EXPECT_DOUBLE_EQ(ComputeStat(StatKind::kMaxAbs, t, y, {}, 0, {}), 2.0);
  EXPECT_DOUBLE_EQ(ComputeStat(StatKind::kMaxAbsError, t, y, r, 0, {}), 2.0);
  EXPECT_DOUBLE_EQ(ComputeStat(StatKind::kRmsError, t, y, r, 1, {}),
                   std::sqrt((0.25 + 1 + 0.25) / 3));
}

TEST(Stats, ExcursionsPastALimit) {
  std::vector<double> t = {0, 1, 2, 3}, y = {0.46, 0.449, 0.4475, 0.5};
  std::vector<double> limit(4, 0.45);
  EXPECT_NEAR(ComputeStat(StatKind::kExcursionBelow, t, y, limit, 0, {}),
              0.0025, 1e-15);
  EXPECT_NEAR(ComputeStat(StatKind::kExcursionAbove, t, y, limit, 0, {}), 0.05,
              1e-15);
  // Never past it: zero, not a negative margin.
  std::vector<double> inside = {0.5, 0.6, 0.7, 0.8};
  EXPECT_EQ(ComputeStat(StatKind::kExcursionBelow, t, inside, limit, 0, {}),
            0.0);
}

TEST(Stats, ExcursionTravelCountsEveryCrossingOfTheBound) {
  // A lower bound at 0.45: one clean excursion to 2 mm, then a trajectory
  // that fluctuates at the bound (1, 0.5, 1 mm deep, back inside between).
  std::vector<double> limit(9, 0.45);
  std::vector<double> t = Times(1.0, 9);
  std::vector<double> once = {0.46, 0.448, 0.46, 0.46, 0.46,
                              0.46, 0.46,  0.46, 0.46};
  std::vector<double> fluctuating = {0.46,  0.449, 0.45, 0.4495, 0.451,
                                     0.449, 0.46,  0.46, 0.46};
  EXPECT_NEAR(
      ComputeStat(StatKind::kExcursionTravelBelow, t, once, limit, 0, {}),
      0.002, 1e-15);
  // Three excursions, 1 + 0.5 + 1 mm, though none is deeper than 1 mm.
  EXPECT_NEAR(ComputeStat(StatKind::kExcursionTravelBelow, t, fluctuating,
                          limit, 0, {}),
              0.0025, 1e-15);
  EXPECT_NEAR(
      ComputeStat(StatKind::kExcursionBelow, t, fluctuating, limit, 0, {}),
      0.001, 1e-15);
  // A window that starts past the bound counts that depth once.
  EXPECT_NEAR(
      ComputeStat(StatKind::kExcursionTravelBelow, t, once, limit, 1.0, 1.0),
      0.002, 1e-15);
  // Above an upper bound (the mirror image), and never past it: zero.
  std::vector<double> mirror(9);
  for (int i = 0; i < 9; ++i) mirror[i] = 0.9 - fluctuating[i];
  EXPECT_NEAR(
      ComputeStat(StatKind::kExcursionTravelAbove, t, mirror, limit, 0, {}),
      0.0025, 1e-12);
  std::vector<double> inside(9, 0.5);
  EXPECT_EQ(
      ComputeStat(StatKind::kExcursionTravelBelow, t, inside, limit, 0, {}),
      0.0);
  EXPECT_EQ(StatKindFromName("excursion_travel_below"),
            StatKind::kExcursionTravelBelow);
  EXPECT_TRUE(StatNeedsReference(StatKind::kExcursionTravelAbove));
}

TEST(Stats, ReversalLagOfADelayedSine) {
  // r = sin(2 pi t / 5), y = r delayed by 40 ms: every turning point of y is
  // 40 ms after r's, to the 1 ms sampling.
  const double dt = 0.001, delay = 0.040, w = 2 * M_PI / 5;
  std::vector<double> t = Times(dt, 12001), r(t.size()), y(t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    r[i] = std::sin(w * t[i]);
    y[i] = std::sin(w * (t[i] - delay));
  }
  std::vector<double> turns = TurningPoints(t, r, 0, {});
  ASSERT_EQ(turns.size(), 5u);  // 1.25, 3.75, 6.25, 8.75, 11.25 s
  EXPECT_NEAR(turns[0], 1.25, dt);
  EXPECT_NEAR(turns[4], 11.25, dt);
  // The linearised least-squares delay is exact to O(delay^3 w^2) = 1e-4.
  EXPECT_NEAR(ComputeStat(StatKind::kReversalLag, t, y, r, 0, {}), delay, 2e-4);
  // An amplitude error alone is no lag.
  std::vector<double> small(t.size());
  for (size_t i = 0; i < t.size(); ++i) small[i] = 0.9 * r[i];
  EXPECT_NEAR(ComputeStat(StatKind::kReversalLag, t, small, r, 0, {}), 0.0,
              1e-9);
  // A signal ahead of the reference has a negative lag.
  EXPECT_NEAR(ComputeStat(StatKind::kReversalLag, t, r, y, 0, {}), -delay,
              2e-4);
}

TEST(Stats, ReversalLagReadsNothingOutsideItsWindow) {
  // A triangle whose first turning point (t = 15) is exactly `half` = 40/4
  // samples after the window's start (t = 5): the central difference at the
  // stretch's first sample needs the sample before the window, so that
  // turning point is skipped and samples outside the window change nothing.
  std::vector<double> t = Times(1, 130), r(130), y(130);
  for (size_t i = 0; i < r.size(); ++i) {
    const double s = std::fmod(i + 65.0, 80.0);  // turns at 15, 55, 95
    r[i] = s < 40 ? s : 80 - s;
    y[i] = r[i] + 0.1 * std::sin(0.7 * i);
  }
  std::vector<double> turns = TurningPoints(t, r, 5, {});
  ASSERT_EQ(turns, (std::vector<double>{15, 55, 95}));
  const double lag = ComputeStat(StatKind::kReversalLag, t, y, r, 5, {});
  for (size_t i = 0; i < 5; ++i) r[i] = y[i] = 1e6 * (i + 1);
  EXPECT_EQ(ComputeStat(StatKind::kReversalLag, t, y, r, 5, {}), lag);
  // At the start of the trace the same stretch would read before it.
  std::vector<double> t2(t.begin() + 5, t.end()), r2(r.begin() + 5, r.end()),
      y2(y.begin() + 5, y.end());
  EXPECT_EQ(ComputeStat(StatKind::kReversalLag, t2, y2, r2, 5, {}), lag);
}

TEST(Stats, FlatTopsCountOnceAtTheirMiddle) {
  std::vector<double> t = Times(1, 9), r = {0, 1, 2, 2, 2, 1, 0, 0, 1};
  std::vector<double> turns = TurningPoints(t, r, 0, {});
  ASSERT_EQ(turns.size(), 2u);
  EXPECT_DOUBLE_EQ(turns[0], 3);  // the plateau 2..4
  EXPECT_DOUBLE_EQ(turns[1], 6);  // the floor 6..7, rounded down
}

TEST(Stats, BadInputThrows) {
  std::vector<double> t = {0, 1, 2}, y = {1, 2, 3}, r = {1, 2};
  EXPECT_THROW(ComputeStat(StatKind::kMaxAbsError, t, y, r, 0, {}),
               std::invalid_argument);
  EXPECT_THROW(ComputeStat(StatKind::kMean, t, y, {}, 5, {}),
               std::invalid_argument);
  std::vector<double> mono = {0, 1, 2};
  EXPECT_THROW(ComputeStat(StatKind::kReversalLag, t, y, mono, 0, {}),
               std::invalid_argument);
  EXPECT_FALSE(StatKindFromName("median").has_value());
  EXPECT_EQ(StatKindFromName("reversal_lag"), StatKind::kReversalLag);
}

TEST(Stats, RmsIncrementIsTheRmsOfTheChangeBetweenRows) {
  // Increments 1, -2, 0.5 over the 4 samples of the window [1, 4].
  std::vector<double> t = {0, 1, 2, 3, 4}, y = {9, 1, 2, 0, 0.5}, none;
  EXPECT_DOUBLE_EQ(ComputeStat(StatKind::kRmsIncrement, t, y, none, 1, {}),
                   std::sqrt((1.0 + 4.0 + 0.25) / 3));
  // A constant torque does not change.
  std::vector<double> flat(5, 3.0);
  EXPECT_EQ(ComputeStat(StatKind::kRmsIncrement, t, flat, none, 0, {}), 0.0);
  EXPECT_THROW(ComputeStat(StatKind::kRmsIncrement, t, y, none, 4, {}),
               std::invalid_argument);
}

TEST(Stats, MeanAbsSecondDifferenceMeasuresChatter) {
  // Window [1, 5]: y = 1, 2, 4, 4, 3; second differences 1, -2, -1.
  std::vector<double> t = {0, 1, 2, 3, 4, 5}, y = {9, 1, 2, 4, 4, 3}, none;
  EXPECT_DOUBLE_EQ(
      ComputeStat(StatKind::kMeanAbsSecondDifference, t, y, none, 1, {}),
      (1.0 + 2.0 + 1.0) / 3);
  // A torque that alternates by d every step has |second difference| 2 d;
  // a ramp (a constant increment) has none.
  std::vector<double> alt = {0, 0.5, 0, 0.5, 0, 0.5}, ramp = {0, 1, 2, 3, 4, 5};
  EXPECT_DOUBLE_EQ(
      ComputeStat(StatKind::kMeanAbsSecondDifference, t, alt, none, 0, {}),
      1.0);
  EXPECT_EQ(
      ComputeStat(StatKind::kMeanAbsSecondDifference, t, ramp, none, 0, {}),
      0.0);
  EXPECT_THROW(
      ComputeStat(StatKind::kMeanAbsSecondDifference, t, y, none, 4, {}),
      std::invalid_argument);
  EXPECT_EQ(StatKindFromName("mean_abs_second_difference"),
            StatKind::kMeanAbsSecondDifference);
}

TEST(Stats, EnergyIntegratesTheAbsolutePower) {
  // tau = 2 N m, qd = sin(2 pi t) over one period: the work is 0, the
  // energy spent 2 * 2 / pi (integral of |sin| over a period is 2 / pi).
  const int n = 2001;
  std::vector<double> t = Times(1.0 / (n - 1), n), tau(n, 2.0), qd(n);
  for (int i = 0; i < n; ++i) qd[i] = std::sin(2 * M_PI * t[i]);
  // The trapezoids err by O(h^2) on |sin|'s kinks and curvature: ~1e-6.
  EXPECT_NEAR(ComputeStat(StatKind::kEnergy, t, tau, qd, 0, {}), 4.0 / M_PI,
              5e-6);
  // Trapezoids on a coarse grid: |y r| = 0, 2, 6 at t = 0, 1, 3.
  std::vector<double> tc = {0, 1, 3}, y = {1, -2, 3}, r = {0, 1, 2};
  EXPECT_DOUBLE_EQ(ComputeStat(StatKind::kEnergy, tc, y, r, 0, {}),
                   0.5 * (0 + 2) * 1 + 0.5 * (2 + 6) * 2);
  EXPECT_TRUE(StatNeedsReference(StatKind::kEnergy));
  EXPECT_EQ(StatKindFromName("energy"), StatKind::kEnergy);
  EXPECT_EQ(StatKindFromName("rms_increment"), StatKind::kRmsIncrement);
}

TEST(Stats, BandCrossingsCountPassesFromOneSideOfTheBandToTheOther) {
  // r = 10: the band is 0.2. Errors -10, -5, 0.1 (inside), +0.5 (past: 1),
  // -0.1 (inside), -0.3 (2), +0.3 (3), +0.1, 0.
  std::vector<double> t = Times(1, 9), r(9, 10.0);
  std::vector<double> y = {0, 5, 10.1, 10.5, 9.9, 9.7, 10.3, 10.1, 10};
  EXPECT_EQ(ComputeStat(StatKind::kBandCrossings, t, y, r, 0, {}), 3.0);
  // The window [4, 8] starts inside the band: its first side is -0.3's.
  EXPECT_EQ(ComputeStat(StatKind::kBandCrossings, t, y, r, 4, {}), 1.0);
  // Wandering inside the band is no crossing; an approach from below that
  // never passes the band, none either.
  std::vector<double> inside = {0, 9.9, 10.19, 9.81, 10.19, 9.81, 10, 10, 10};
  EXPECT_EQ(ComputeStat(StatKind::kBandCrossings, t, inside, r, 0, {}), 0.0);
  // The band is 2 % of max |r| so far: +0.05 at r = 1 is past its band
  // (0.02), -0.1 at r = 10 inside (0.2), -0.3 past it.
  std::vector<double> t4 = Times(1, 4), r4 = {1, 10, 10, 10};
  std::vector<double> y4 = {1.05, 9.9, 9.7, 9.7};
  EXPECT_EQ(ComputeStat(StatKind::kBandCrossings, t4, y4, r4, 0, {}), 1.0);
  EXPECT_EQ(StatKindFromName("band_crossings"), StatKind::kBandCrossings);
  EXPECT_TRUE(StatNeedsReference(StatKind::kBandCrossings));
}

TEST(Stats, BandCrossingsOfADampedStepResponse) {
  // y = 1 - exp(-t) cos(2 pi t) on r = 1: the error's k-th extremum, at
  // t_k = (k pi - atan(1 / 2 pi)) / 2 pi, is exp(-t_k) 2 pi / sqrt(1 +
  // 4 pi^2) with the sign of (-1)^(k+1): 0.614, 0.373, ... 0.0306 (k = 7),
  // 0.0186 (k = 8, inside the 0.02 band). Starting below the band (e = -1),
  // the first 7 each pass to the other side.
  const double dt = 1e-4;
  const int n = 60001;
  std::vector<double> t = Times(dt, n), y(n), r(n, 1.0);
  for (int i = 0; i < n; ++i)
    y[i] = 1.0 - std::exp(-t[i]) * std::cos(2.0 * M_PI * t[i]);
  EXPECT_EQ(ComputeStat(StatKind::kBandCrossings, t, y, r, 0, {}), 7.0);
  // Critically damped (y = 1 - (1 + 5 t) exp(-5 t)): no crossing.
  for (int i = 0; i < n; ++i)
    y[i] = 1.0 - (1.0 + 5.0 * t[i]) * std::exp(-5.0 * t[i]);
  EXPECT_EQ(ComputeStat(StatKind::kBandCrossings, t, y, r, 0, {}), 0.0);
}

TEST(Stats, AggregatesCombineInOrder) {
  const std::vector<double> v = {0.5, 3.0, -1.0};
  EXPECT_DOUBLE_EQ(CombineStats(AggregateKind::kMean, v), 2.5 / 3);
  EXPECT_DOUBLE_EQ(CombineStats(AggregateKind::kMax, v), 3.0);
  EXPECT_DOUBLE_EQ(CombineStats(AggregateKind::kSum, v), 2.5);
  EXPECT_EQ(CombineStats(AggregateKind::kMax, {-2.0, -3.0}), -2.0);
  EXPECT_EQ(AggregateKindFromName("sum"), AggregateKind::kSum);
  EXPECT_FALSE(AggregateKindFromName("median"));
  EXPECT_THROW(CombineStats(AggregateKind::kSum, {}), std::invalid_argument);
}

}  // namespace
}  // namespace ortholab
