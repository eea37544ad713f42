#include "experiment/signal.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/paths.h"
#include "core/text.h"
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
      "constant", "step", "ramp", "sine", "piecewise_linear", "csv"};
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
  return type == "constant" ? SignalKind::kConstant
         : type == "step"   ? SignalKind::kStep
         : type == "ramp"   ? SignalKind::kRamp
         : type == "sine"   ? SignalKind::kSine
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
  if (s.type == "piecewise_linear") {
    s.times_s = s.points.times_s;
    s.values = s.points.values;
    return;
  }
  if (s.type != "csv") return;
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
      return Interpolate(s.times_s, s.values, t);
  }
  return 0.0;
}

}  // namespace ortholab
