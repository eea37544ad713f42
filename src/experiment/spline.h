// Piecewise polynomials through waypoints, with their first and second
// derivatives: the clamped cubic spline, the quintic Hermite segment (which
// also gives minimum-jerk rest-to-rest moves) and central differences of a
// sampled table. Pure functions; the reference signals build on them.
#pragma once

#include <cstddef>
#include <vector>

namespace ortholab {

// The value and its first two time derivatives at one time.
struct Derivatives {
  double d0 = 0.0, d1 = 0.0, d2 = 0.0;
};

// One quintic on [0, h_s] from (p0, v0, a0) to (p1, v1, a1), at u_s in it.
Derivatives QuinticHermite(double p0, double v0, double a0, double p1,
                           double v1, double a1, double h_s, double u_s);

// The minimum-jerk move from p0 to p1 over [0, h_s] (rest to rest: zero
// velocity and acceleration at both ends), at u_s in it.
Derivatives MinJerk(double p0, double p1, double h_s, double u_s);

// Second derivatives at the knots of the C2 cubic spline through (t, y)
// with zero slope at both ends (clamped). t strictly increasing.
std::vector<double> ClampedCubicMoments(const std::vector<double>& t,
                                        const std::vector<double>& y);

// Index i of the segment [t[i], t[i+1]) holding x; t.front() < x < t.back().
size_t SegmentOf(const std::vector<double>& t, double x);

// The cubic spline with knot moments m on segment i at x.
Derivatives CubicAt(const std::vector<double>& t, const std::vector<double>& y,
                    const std::vector<double>& m, size_t i, double x);

// Central differences of y(t): (y[i+1] - y[i-1]) / (t[i+1] - t[i-1]) inside,
// one-sided at both ends; zeros for a single sample.
std::vector<double> CentralDifferences(const std::vector<double>& t,
                                       const std::vector<double>& y);

}  // namespace ortholab
