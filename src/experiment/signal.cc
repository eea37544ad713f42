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

SignalSpec ParseSignal(JsonReader& r, const std::string& spec_dir) {
  SignalSpec s;
  s.type =
      r.Choice("type", "",
               {"constant", "step", "ramp", "sine", "piecewise_linear", "csv"});
  s.kind = s.type == "constant" ? SignalKind::kConstant
           : s.type == "step"   ? SignalKind::kStep
           : s.type == "ramp"   ? SignalKind::kRamp
           : s.type == "sine"   ? SignalKind::kSine
                                : SignalKind::kTable;
  if (s.type == "constant") {
    s.value = r.RequiredNumber("value");
  } else if (s.type == "step") {
    s.initial = r.Number("initial", 0.0);
    s.final = r.RequiredNumber("final");
    s.start_s = r.Number("start_s", 0.0, Range::NonNegative());
  } else if (s.type == "ramp") {
    s.initial = r.Number("initial", 0.0);
    s.start_s = r.Number("start_s", 0.0, Range::NonNegative());
    s.slope_per_s = r.RequiredNumber("slope_per_s");
    s.end_s = r.OptionalNumber("end_s", Range::NonNegative());
    if (s.end_s && *s.end_s < s.start_s) {
      r.Fail("end_s",
             "expected end_s >= start_s (" + std::to_string(s.start_s) + ")");
    }
  } else if (s.type == "sine") {
    s.amplitude = r.RequiredNumber("amplitude");
    s.frequency_hz = r.RequiredNumber("frequency_hz", Range::NonNegative());
    s.phase_rad = r.Number("phase_rad", 0.0);
    s.offset = r.Number("offset", 0.0);
    s.start_s = r.Number("start_s", 0.0, Range::NonNegative());
  } else if (s.type == "piecewise_linear") {
    const Json& pts = r.Required("points");
    std::string path = r.PathOf("points");
    if (!pts.is_array() || pts.empty()) {
      throw InputError(
          r.file(), path,
          "expected a non-empty array of [t_s, value] pairs, got " +
              DescribeJson(pts));
    }
    for (size_t i = 0; i < pts.size(); ++i) {
      std::string p = JoinPath(path, std::to_string(i));
      if (!pts[i].is_array() || pts[i].size() != 2) {
        throw InputError(
            r.file(), p,
            "expected a [t_s, value] pair, got " + DescribeJson(pts[i]));
      }
      s.times_s.push_back(JsonReader::AsNumber(pts[i][0], r.file(), p + ".0"));
      s.values.push_back(JsonReader::AsNumber(pts[i][1], r.file(), p + ".1"));
    }
    CheckIncreasing(s.times_s, r.file(), path);
  } else {  // csv
    s.file = r.RequiredString("file");
    s.time_column = r.String("time_column", "t");
    s.column = r.RequiredString("column");
    std::string resolved = ResolveSpecPath(s.file, spec_dir);
    if (resolved.empty())
      r.Fail("file", "no such file: " + ShortForMessage(s.file));
    TraceTable table;
    try {
      table = ReadTraceCsv(resolved);
    } catch (const std::exception& e) {
      r.Fail("file", e.what());
    }
    int tc = table.Column(s.time_column), vc = table.Column(s.column);
    if (tc < 0) {
      r.Fail("time_column", "no column " + QuoteForMessage(s.time_column) +
                                " in " + ShortForMessage(s.file));
    }
    if (vc < 0) {
      r.Fail("column", "no column " + QuoteForMessage(s.column) + " in " +
                           ShortForMessage(s.file));
    }
    // A trace may hold nan/inf (a diverged run); a reference may not: the
    // run would end diverged on bad input.
    for (int c : {tc, vc}) {
      for (size_t i = 0; i < table.values[c].size(); ++i) {
        if (std::isfinite(table.values[c][i])) continue;
        r.Fail("file", resolved + ":" + std::to_string(table.row_lines[i]) +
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
        r.Fail("file", resolved + ":" + std::to_string(table.row_lines[i]) +
                           ": expected strictly increasing times in column " +
                           QuoteForMessage(s.time_column) + ", got " +
                           std::to_string(s.times_s[i - 1]) + " then " +
                           std::to_string(s.times_s[i]));
      }
    }
  }
  r.Finish();
  return s;
}

Json SignalToJson(const SignalSpec& s) {
  Json j;
  j["type"] = s.type;
  if (s.type == "constant") {
    j["value"] = s.value;
  } else if (s.type == "step") {
    j["initial"] = s.initial;
    j["final"] = s.final;
    j["start_s"] = s.start_s;
  } else if (s.type == "ramp") {
    j["initial"] = s.initial;
    j["start_s"] = s.start_s;
    j["slope_per_s"] = s.slope_per_s;
    j["end_s"] = s.end_s ? Json(*s.end_s) : Json(nullptr);
  } else if (s.type == "sine") {
    j["amplitude"] = s.amplitude;
    j["frequency_hz"] = s.frequency_hz;
    j["phase_rad"] = s.phase_rad;
    j["offset"] = s.offset;
    j["start_s"] = s.start_s;
  } else if (s.type == "piecewise_linear") {
    Json pts = Json::array();
    for (size_t i = 0; i < s.times_s.size(); ++i) {
      pts.push_back({s.times_s[i], s.values[i]});
    }
    j["points"] = pts;
  } else {
    j["file"] = s.file;
    j["time_column"] = s.time_column;
    j["column"] = s.column;
  }
  return j;
}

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
