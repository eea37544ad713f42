#include "experiment/spline.h"

#include <gtest/gtest.h>

#include <vector>

namespace ortholab {
namespace {

TEST(SplineTest, QuinticHermiteMeetsItsSixEndConditions) {
  const double h = 0.8;
  const Derivatives a = QuinticHermite(1.0, -2.0, 3.0, 4.0, 0.5, -6.0, h, 0.0);
  const Derivatives b = QuinticHermite(1.0, -2.0, 3.0, 4.0, 0.5, -6.0, h, h);
  EXPECT_NEAR(a.d0, 1.0, 1e-12);
  EXPECT_NEAR(a.d1, -2.0, 1e-12);
  EXPECT_NEAR(a.d2, 3.0, 1e-12);
  EXPECT_NEAR(b.d0, 4.0, 1e-12);
  EXPECT_NEAR(b.d1, 0.5, 1e-12);
  EXPECT_NEAR(b.d2, -6.0, 1e-11);
}

TEST(SplineTest, MinJerkIsSymmetricWithItsClosedFormPeakVelocity) {
  // x = p0 + (p1 - p0)(10 s^3 - 15 s^4 + 6 s^5): peak rate 15/8 (p1-p0)/h.
  const Derivatives mid = MinJerk(2.0, 5.0, 2.0, 1.0);
  EXPECT_NEAR(mid.d0, 3.5, 1e-12);
  EXPECT_NEAR(mid.d1, 15.0 / 8.0 * 3.0 / 2.0, 1e-12);
  EXPECT_NEAR(mid.d2, 0.0, 1e-12);
  const Derivatives q = MinJerk(2.0, 5.0, 2.0, 0.5);
  const double s = 0.25;
  EXPECT_NEAR(
      q.d0,
      2.0 + 3.0 * (10 * s * s * s - 15 * s * s * s * s + 6 * s * s * s * s * s),
      1e-12);
}

TEST(SplineTest, ClampedCubicIsC2WithZeroEndSlopes) {
  const std::vector<double> t = {0.0, 1.0, 2.5, 3.0};
  const std::vector<double> y = {0.0, 2.0, -1.0, 0.5};
  const std::vector<double> m = ClampedCubicMoments(t, y);
  ASSERT_EQ(m.size(), 4u);
  EXPECT_NEAR(CubicAt(t, y, m, 0, 0.0).d1, 0.0, 1e-12);
  EXPECT_NEAR(CubicAt(t, y, m, 2, 3.0).d1, 0.0, 1e-12);
  for (size_t i = 1; i + 1 < t.size(); ++i) {
    const Derivatives left = CubicAt(t, y, m, i - 1, t[i]);
    const Derivatives right = CubicAt(t, y, m, i, t[i]);
    EXPECT_NEAR(left.d0, y[i], 1e-12);
    EXPECT_NEAR(right.d0, y[i], 1e-12);
    EXPECT_NEAR(left.d1, right.d1, 1e-12);
    EXPECT_NEAR(left.d2, right.d2, 1e-12);
  }
  EXPECT_EQ(SegmentOf(t, 1.0), 1u);
  EXPECT_EQ(SegmentOf(t, 0.99), 0u);
}

TEST(SplineTest, CentralDifferencesAreExactOnAQuadraticInside) {
  const std::vector<double> t = {0.0, 0.1, 0.3, 0.4};
  std::vector<double> y;
  for (double x : t) y.push_back(x * x);
  const std::vector<double> d = CentralDifferences(t, y);
  // (x1^2 - x0^2)/(x1 - x0) = x0 + x1: exact at the midpoint of the two.
  EXPECT_NEAR(d[1], 0.3, 1e-12);
  EXPECT_NEAR(d[2], 0.5, 1e-12);
  EXPECT_NEAR(d[0], 0.1, 1e-12);  // one-sided
  EXPECT_NEAR(d[3], 0.7, 1e-12);
  EXPECT_EQ(CentralDifferences({1.0}, {2.0}), std::vector<double>({0.0}));
}

}  // namespace
}  // namespace ortholab
