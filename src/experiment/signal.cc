#include "experiment/signal.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/paths.h"
#include "core/text.h"
#include "experiment/spline.h"
#include "metrics/trace_csv.h"

namespace ortholab {
namespace {

void CheckIncreasing(const std::vector<double>& t, const std::string& file,
                     const std::string& path) {
  if (t.empty()) throw InputError(file, path, "expected at least one point");
  for (size_t i = 1; i < t.size(); ++i) {
    if (!(t[i] > t[i - 1])) {
      throw InputError(file, path,
                       "expected strictly increasing times, got " +
                           std::to_string(t[i - 1]) + " then " +
                           std::to_string(t[i]) + " at index " +
                           std::to_string(i));
    }
  }
}

double Interpolate(const std::vector<double>& t, const std::vector<double>& v,
                   double x) {
  if (x <= t.front()) return v.front();
  if (x >= t.back()) return v.back();
  size_t i = std::upper_bound(t.begin(), t.end(), x) - t.begin();
  double a = (x - t[i - 1]) / (t[i] - t[i - 1]);
  return v[i - 1] + a * (v[i] - v[i - 1]);
}

}  // namespace

const std::vector<std::string>& SignalSpec::SignalTypes() {
  static const std::vector<std::string> kTypes = {
      "constant",         "step",         "ramp",           "sine",     "chirp",
      "piecewise_linear", "cubic_spline", "quintic_spline", "min_jerk", "csv"};
  return kTypes;
}

std::vector<SignalSpec> SignalSpec::SchemaVariants() {
  std::vector<SignalSpec> out;
  for (const std::string& type : SignalTypes()) {
    SignalSpec s;
    s.type = type;
    s.kind = KindOf(type);
    out.push_back(s);
  }
  return out;
}

SignalKind SignalSpec::KindOf(const std::string& type) {
  return type == "constant"         ? SignalKind::kConstant
         : type == "step"           ? SignalKind::kStep
         : type == "ramp"           ? SignalKind::kRamp
         : type == "sine"           ? SignalKind::kSine
         : type == "chirp"          ? SignalKind::kChirp
         : type == "cubic_spline"   ? SignalKind::kCubicSpline
         : type == "quintic_spline" ? SignalKind::kQuinticSpline
         : type == "min_jerk"       ? SignalKind::kMinJerk
         : type == "csv"            ? SignalKind::kCsv
                                    : SignalKind::kTable;
}

void SignalPoints::ReadJson(const Json& pts, const std::string& file,
                            const std::string& path) {
  if (!pts.is_array() || pts.empty()) {
    throw InputError(file, path,
                     "expected a non-empty array of [t_s, value] pairs, got " +
                         DescribeJson(pts));
  }
  times_s.clear();
  values.clear();
  for (size_t i = 0; i < pts.size(); ++i) {
    std::string p = JoinPath(path, std::to_string(i));
    if (!pts[i].is_array() || pts[i].size() != 2) {
      throw InputError(
          file, p, "expected a [t_s, value] pair, got " + DescribeJson(pts[i]));
    }
    times_s.push_back(JsonReader::AsNumber(pts[i][0], file, p + ".0"));
    values.push_back(JsonReader::AsNumber(pts[i][1], file, p + ".1"));
  }
  CheckIncreasing(times_s, file, path);
}

Json SignalPoints::ToJson() const {
  Json pts = Json::array();
  for (size_t i = 0; i < times_s.size(); ++i)
    pts.push_back({times_s[i], values[i]});
  return pts;
}

void ResolveSignal(SignalSpec& s, const std::string& spec_dir,
                   const std::string& file, const std::string& path) {
  if (s.kind == SignalKind::kTable || s.kind == SignalKind::kMinJerk ||
      s.kind == SignalKind::kCubicSpline ||
      s.kind == SignalKind::kQuinticSpline) {
    s.times_s = s.points.times_s;
    s.values = s.points.values;
    if (s.kind == SignalKind::kCubicSpline ||
        s.kind == SignalKind::kQuinticSpline) {
      s.curvatures = ClampedCubicMoments(s.times_s, s.values);
    }
    if (s.kind == SignalKind::kQuinticSpline) {
      // Knot velocities of the cubic spline; zero velocity and
      // acceleration at both ends (rest to rest).
      const size_t n = s.times_s.size();
      s.rates.assign(n, 0.0);
      for (size_t i = 1; i + 1 < n; ++i) {
        s.rates[i] =
            CubicAt(s.times_s, s.values, s.curvatures, i, s.times_s[i]).d1;
      }
      if (n > 0) s.curvatures.front() = s.curvatures.back() = 0.0;
    }
    return;
  }
  if (s.kind != SignalKind::kCsv) return;
  auto fail = [&](const char* key, const std::string& message) {
    throw InputError(file, JoinPath(path, key), message);
  };
  std::string resolved = ResolveSpecPath(s.file, spec_dir);
  if (resolved.empty())
    fail("file", "no such file: " + ShortForMessage(s.file));
  TraceTable table;
  try {
    table = ReadTraceCsv(resolved);
  } catch (const std::exception& e) {
    fail("file", e.what());
  }
  int tc = table.Column(s.time_column), vc = table.Column(s.column);
  if (tc < 0) {
    fail("time_column", "no column " + QuoteForMessage(s.time_column) + " in " +
                            ShortForMessage(s.file));
  }
  if (vc < 0) {
    fail("column", "no column " + QuoteForMessage(s.column) + " in " +
                       ShortForMessage(s.file));
  }
  // A trace may hold nan/inf (a diverged run); a reference may not: the
  // run would end diverged on bad input.
  for (int c : {tc, vc}) {
    for (size_t i = 0; i < table.values[c].size(); ++i) {
      if (std::isfinite(table.values[c][i])) continue;
      fail("file", resolved + ":" + std::to_string(table.row_lines[i]) +
                       ": column " + QuoteForMessage(table.columns[c]) +
                       " is " + std::to_string(table.values[c][i]) +
                       ", expected a finite number (a reference must be "
                       "finite)");
    }
  }
  s.times_s = table.values[tc];
  s.values = table.values[vc];
  for (size_t i = 1; i < s.times_s.size(); ++i) {
    if (!(s.times_s[i] > s.times_s[i - 1])) {
      fail("file", resolved + ":" + std::to_string(table.row_lines[i]) +
                       ": expected strictly increasing times in column " +
                       QuoteForMessage(s.time_column) + ", got " +
                       std::to_string(s.times_s[i - 1]) + " then " +
                       std::to_string(s.times_s[i]));
    }
  }
  s.rates = CentralDifferences(s.times_s, s.values);
  s.curvatures = CentralDifferences(s.times_s, s.rates);
}

SignalSpec ParseSignal(JsonReader& r, const std::string& spec_dir) {
  SignalSpec s;
  ConfigReader::ReadNested(r, &s);
  ResolveSignal(s, spec_dir, r.file(), r.path());
  return s;
}

Json SignalToJson(const SignalSpec& s) { return WriteConfig(s); }

double EvaluateSignal(const SignalSpec& s, double t) {
  switch (s.kind) {
    case SignalKind::kConstant:
      return s.value;
    case SignalKind::kStep:
      if (s.rise_s > 0.0) return EvaluateSignalDerivative(s, t, 0);
      return t >= s.start_s ? s.final : s.initial;
    case SignalKind::kRamp: {
      double tt = std::max(t, s.start_s);
      if (s.end_s) tt = std::min(tt, *s.end_s);
      return s.initial + s.slope_per_s * (tt - s.start_s);
    }
    case SignalKind::kSine: {
      double tt = std::max(t, s.start_s) - s.start_s;
      return s.offset +
             s.amplitude *
                 std::sin(2.0 * M_PI * s.frequency_hz * tt + s.phase_rad);
    }
    case SignalKind::kTable:
    case SignalKind::kCsv:
      return Interpolate(s.times_s, s.values, t);
    default:
      return EvaluateSignalDerivative(s, t, 0);
  }
  return 0.0;
}

namespace {

double Pick(const Derivatives& d, int order) {
  return order == 0 ? d.d0 : order == 1 ? d.d1 : d.d2;
}

// The waypoint shapes between their knots (from the right at a knot);
// outside, the end value held.
double WaypointDerivative(const SignalSpec& s, double t, int order) {
  const std::vector<double>& ts = s.times_s;
  if (t < ts.front() || t >= ts.back())
    return order == 0 ? (t < ts.front() ? s.values.front() : s.values.back())
                      : 0.0;
  const size_t i = SegmentOf(ts, t);
  const double h = ts[i + 1] - ts[i], u = t - ts[i];
  const std::vector<double>& y = s.values;
  switch (s.kind) {
    case SignalKind::kTable:
      return order == 0   ? y[i] + u / h * (y[i + 1] - y[i])
             : order == 1 ? (y[i + 1] - y[i]) / h
                          : 0.0;
    case SignalKind::kCsv: {
      const std::vector<double>& d = order == 1 ? s.rates : s.curvatures;
      return order == 0 ? Interpolate(ts, y, t) : Interpolate(ts, d, t);
    }
    case SignalKind::kCubicSpline:
      return Pick(CubicAt(ts, y, s.curvatures, i, t), order);
    case SignalKind::kQuinticSpline:
      return Pick(QuinticHermite(y[i], s.rates[i], s.curvatures[i], y[i + 1],
                                 s.rates[i + 1], s.curvatures[i + 1], h, u),
                  order);
    default:  // kMinJerk
      return Pick(MinJerk(y[i], y[i + 1], h, u), order);
  }
}

// offset + A sin(theta(tau)): theta = phase + 2 pi (f0 tau + k tau^2 / 2)
// with k = (f1 - f0) / sweep_s during the sweep, then at f1.
double ChirpDerivative(const SignalSpec& s, double t, int order) {
  if (t < s.start_s)
    return order == 0 ? s.offset + s.amplitude * std::sin(s.phase_rad) : 0.0;
  const double tau = t - s.start_s, T = s.sweep_s;
  const double k = (s.f1_hz - s.f0_hz) / T;
  double theta, rate, accel;
  if (tau <= T) {
    theta = s.phase_rad + 2.0 * M_PI * (s.f0_hz * tau + 0.5 * k * tau * tau);
    rate = 2.0 * M_PI * (s.f0_hz + k * tau);
    accel = 2.0 * M_PI * k;
  } else {
    theta = s.phase_rad +
            2.0 * M_PI * (s.f0_hz * T + 0.5 * k * T * T + s.f1_hz * (tau - T));
    rate = 2.0 * M_PI * s.f1_hz;
    accel = 0.0;
  }
  const double a = s.amplitude;
  if (order == 0) return s.offset + a * std::sin(theta);
  if (order == 1) return a * rate * std::cos(theta);
  return a * (accel * std::cos(theta) - rate * rate * std::sin(theta));
}

}  // namespace

namespace {

double AnyDerivative(const SignalSpec& s, double t, int order) {
  if (order == 0 && s.kind != SignalKind::kStep &&
      s.kind != SignalKind::kChirp && s.kind != SignalKind::kCubicSpline &&
      s.kind != SignalKind::kQuinticSpline && s.kind != SignalKind::kMinJerk)
    return EvaluateSignal(s, t);
  switch (s.kind) {
    case SignalKind::kConstant:
      return 0.0;
    case SignalKind::kStep:
      if (s.rise_s <= 0.0)
        return order == 0 ? EvaluateSignal(s, t) : 0.0;  // a jump: no rate
      if (t <= s.start_s) return order == 0 ? s.initial : 0.0;
      if (t >= s.start_s + s.rise_s) return order == 0 ? s.final : 0.0;
      return Pick(MinJerk(s.initial, s.final, s.rise_s, t - s.start_s), order);
    case SignalKind::kRamp: {
      const bool moving = t >= s.start_s && (!s.end_s || t < *s.end_s);
      return order == 1 && moving ? s.slope_per_s : 0.0;
    }
    case SignalKind::kSine: {
      if (t < s.start_s) return 0.0;
      // The same argument as r(t), so the rate of a sine is the sine a
      // user would write for it (amplitude A 2 pi f, phase + pi/2).
      const double w = 2.0 * M_PI * s.frequency_hz, tt = t - s.start_s;
      if (order == 1)
        return s.amplitude * w *
               std::sin(2.0 * M_PI * s.frequency_hz * tt +
                        (s.phase_rad + M_PI / 2));
      return -s.amplitude * w * w *
             std::sin(2.0 * M_PI * s.frequency_hz * tt + s.phase_rad);
    }
    case SignalKind::kChirp:
      return ChirpDerivative(s, t, order);
    default:
      return WaypointDerivative(s, t, order);
  }
}

}  // namespace

double EvaluateSignalDerivative(const SignalSpec& s, double t, int order) {
  // A rate of zero is +0, never -0 (-A w sin(0)): the same trace bytes as
  // a rate written by hand, where r(t) adds its offset.
  const double d = AnyDerivative(s, t, order);
  return order == 0 ? d : d + 0.0;
}

}  // namespace ortholab
