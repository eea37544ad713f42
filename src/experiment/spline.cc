#include "experiment/spline.h"

#include <algorithm>

namespace ortholab {

Derivatives QuinticHermite(double p0, double v0, double a0, double p1,
                           double v1, double a1, double h_s, double u_s) {
  // x(s) = sum c_k s^k with s = u / h; c0..c2 from the start, c3..c5 from
  // the end conditions.
  const double c0 = p0, c1 = v0 * h_s, c2 = 0.5 * a0 * h_s * h_s;
  const double P = p1 - (c0 + c1 + c2);
  const double V = v1 * h_s - (c1 + 2.0 * c2);
  const double A = a1 * h_s * h_s - 2.0 * c2;
  const double c3 = 10.0 * P - 4.0 * V + 0.5 * A;
  const double c4 = -15.0 * P + 7.0 * V - A;
  const double c5 = 6.0 * P - 3.0 * V + 0.5 * A;
  const double s = u_s / h_s;
  Derivatives d;
  d.d0 = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))));
  d.d1 = (c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))) / h_s;
  d.d2 = (2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))) / (h_s * h_s);
  return d;
}

Derivatives MinJerk(double p0, double p1, double h_s, double u_s) {
  return QuinticHermite(p0, 0.0, 0.0, p1, 0.0, 0.0, h_s, u_s);
}

std::vector<double> ClampedCubicMoments(const std::vector<double>& t,
                                        const std::vector<double>& y) {
  const size_t n = t.size();
  std::vector<double> m(n, 0.0);
  if (n < 2) return m;
  // Tridiagonal system a m[i-1] + b m[i] + c m[i+1] = r (Thomas algorithm).
  std::vector<double> a(n, 0.0), b(n, 0.0), c(n, 0.0), r(n, 0.0);
  for (size_t i = 0; i < n; ++i) {
    if (i == 0) {
      const double h = t[1] - t[0];
      b[i] = 2 * h;
      c[i] = h;
      r[i] = 6 * ((y[1] - y[0]) / h);
    } else if (i == n - 1) {
      const double h = t[i] - t[i - 1];
      a[i] = h;
      b[i] = 2 * h;
      r[i] = -6 * ((y[i] - y[i - 1]) / h);
    } else {
      const double h0 = t[i] - t[i - 1], h1 = t[i + 1] - t[i];
      a[i] = h0;
      b[i] = 2 * (h0 + h1);
      c[i] = h1;
      r[i] = 6 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
    }
  }
  for (size_t i = 1; i < n; ++i) {
    const double w = a[i] / b[i - 1];
    b[i] -= w * c[i - 1];
    r[i] -= w * r[i - 1];
  }
  m[n - 1] = r[n - 1] / b[n - 1];
  for (size_t i = n - 1; i-- > 0;) m[i] = (r[i] - c[i] * m[i + 1]) / b[i];
  return m;
}

size_t SegmentOf(const std::vector<double>& t, double x) {
  return std::upper_bound(t.begin(), t.end(), x) - t.begin() - 1;
}

Derivatives CubicAt(const std::vector<double>& t, const std::vector<double>& y,
                    const std::vector<double>& m, size_t i, double x) {
  const double h = t[i + 1] - t[i], u = x - t[i], w = t[i + 1] - x;
  const double a = y[i] / h - m[i] * h / 6, b = y[i + 1] / h - m[i + 1] * h / 6;
  Derivatives d;
  d.d0 = (m[i] * w * w * w + m[i + 1] * u * u * u) / (6 * h) + a * w + b * u;
  d.d1 = (m[i + 1] * u * u - m[i] * w * w) / (2 * h) - a + b;
  d.d2 = (m[i] * w + m[i + 1] * u) / h;
  return d;
}

std::vector<double> CentralDifferences(const std::vector<double>& t,
                                       const std::vector<double>& y) {
  const size_t n = t.size();
  std::vector<double> d(n, 0.0);
  if (n < 2) return d;
  d[0] = (y[1] - y[0]) / (t[1] - t[0]);
  d[n - 1] = (y[n - 1] - y[n - 2]) / (t[n - 1] - t[n - 2]);
  for (size_t i = 1; i + 1 < n; ++i)
    d[i] = (y[i + 1] - y[i - 1]) / (t[i + 1] - t[i - 1]);
  return d;
}

}  // namespace ortholab
