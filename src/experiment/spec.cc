#include "experiment/spec.h"

#include <algorithm>
#include <charconv>
#include <cstdio>

#include "controllers/plugins.h"
#include "core/error.h"
#include "core/files.h"
#include "core/input.h"
#include "core/json_path.h"
#include "core/paths.h"
#include "core/text.h"

namespace ortholab {
namespace {

Json OptionalToJson(const std::optional<double>& v) {
  return v ? Json(*v) : Json(nullptr);
}

MetricsWindow ParseWindow(JsonReader& r, const MetricsWindow* defaults) {
  MetricsWindow w;
  if (defaults != nullptr) {
    w = *defaults;
    w.name = r.RequiredString("name");
    w.signal = r.String("signal", defaults->signal);
  } else {
    w.signal = r.RequiredString("signal");
  }
  const Json* ref = r.Optional("reference");
  if (ref != nullptr) {
    if (ref->is_string()) {
      w.reference = ref->get<std::string>();
      w.reference_value.reset();
    } else if (ref->is_number()) {
      w.reference_value =
          JsonReader::AsNumber(*ref, r.file(), r.PathOf("reference"));
      w.reference.clear();
    } else {
      r.Fail("reference", "expected a trace column name or a number, got " +
                              DescribeJson(*ref));
    }
  } else if (defaults == nullptr) {
    w.reference = "ref";
  }
  MetricsConfig& c = w.config;
  c.t0_s = r.Number("t0_s", c.t0_s, Range::NonNegative());
  if (const Json* t1 = r.Optional("t1_s"); t1 != nullptr) {
    c.t1_s = t1->is_null() ? std::nullopt
                           : std::optional<double>(JsonReader::AsNumber(
                                 *t1, r.file(), r.PathOf("t1_s")));
  }
  if (c.t1_s && *c.t1_s <= c.t0_s) {
    r.Fail("t1_s", "expected t1_s > t0_s (" + std::to_string(c.t0_s) +
                       "), got " + std::to_string(*c.t1_s));
  }
  c.band_fraction = r.Number("band", c.band_fraction, {0.0, 1.0, true});
  if (const Json* v = r.Optional("steady_window_s");
      v != nullptr && !v->is_null()) {
    c.steady_window_s =
        JsonReader::AsNumber(*v, r.file(), r.PathOf("steady_window_s"));
    JsonReader::CheckRange(*c.steady_window_s, Range::Positive(), r.file(),
                           r.PathOf("steady_window_s"));
  }
  c.baseline = r.Number("baseline", c.baseline);
  if (const Json* v = r.Optional("scale"); v != nullptr && !v->is_null()) {
    c.scale = JsonReader::AsNumber(*v, r.file(), r.PathOf("scale"));
    JsonReader::CheckRange(*c.scale, Range::Positive(), r.file(),
                           r.PathOf("scale"));
  }
  std::vector<double> wts(c.weights.begin(), c.weights.end());
  wts = r.NumberArray("weights", wts, 3, Range::NonNegative());
  std::copy(wts.begin(), wts.end(), c.weights.begin());
  return w;
}

Json WindowToJson(const MetricsWindow& w) {
  Json j;
  if (!w.name.empty()) j["name"] = w.name;
  j["signal"] = w.signal;
  j["reference"] =
      w.reference_value ? Json(*w.reference_value) : Json(w.reference);
  j["t0_s"] = w.config.t0_s;
  j["t1_s"] = OptionalToJson(w.config.t1_s);
  j["band"] = w.config.band_fraction;
  j["steady_window_s"] = OptionalToJson(w.config.steady_window_s);
  j["baseline"] = w.config.baseline;
  j["scale"] = OptionalToJson(w.config.scale);
  j["weights"] = w.config.weights;
  return j;
}

// Keys a primary window writes into result.metrics: a statistic may not
// take one of these names.
const char* const kMetricKeys[] = {
    "overshoot_pct", "steady_error", "settling_time_s",
    "settled",       "ah",           "rms_error",
    "max_error",     "t0_s",         "t1_s",
    "scale",         "band",         "samples",
    "signal",        "reference",    "windows"};

StatSpec ParseStat(JsonReader& r, const MetricsSpec& m) {
  StatSpec s;
  s.name = r.RequiredString("name");
  for (const char* key : kMetricKeys) {
    if (s.name == key)
      r.Fail("name", "'" + s.name + "' is a key of the primary metrics");
  }
  for (const auto& other : m.stats) {
    if (other.name == s.name)
      r.Fail("name", "duplicate statistic name '" + s.name + "'");
  }
  s.stat = r.Choice("stat", "", StatNames());
  s.kind = *StatKindFromName(s.stat);
  s.signal = r.RequiredString("signal");
  const Json* ref = r.Optional("reference");
  if (StatNeedsReference(s.kind)) {
    if (ref == nullptr) {
      r.Fail("reference", "'" + s.stat +
                              "' needs a reference: a trace column or a "
                              "number");
    }
    if (ref->is_string()) {
      s.reference = ref->get<std::string>();
    } else if (ref->is_number()) {
      s.reference_value =
          JsonReader::AsNumber(*ref, r.file(), r.PathOf("reference"));
    } else {
      r.Fail("reference", "expected a trace column name or a number, got " +
                              DescribeJson(*ref));
    }
  } else if (ref != nullptr && !ref->is_null()) {
    r.Fail("reference", "'" + s.stat + "' takes no reference");
  }
  s.t0_s = r.Number("t0_s", s.t0_s, Range::NonNegative());
  if (const Json* t1 = r.Optional("t1_s"); t1 != nullptr && !t1->is_null()) {
    s.t1_s = JsonReader::AsNumber(*t1, r.file(), r.PathOf("t1_s"));
    if (*s.t1_s <= s.t0_s) r.Fail("t1_s", "expected t1_s > t0_s");
  }
  r.Finish();
  return s;
}

Json StatToJson(const StatSpec& s) {
  Json j = {{"name", s.name}, {"stat", s.stat}, {"signal", s.signal}};
  if (StatNeedsReference(s.kind)) {
    j["reference"] =
        s.reference_value ? Json(*s.reference_value) : Json(s.reference);
  }
  j["t0_s"] = s.t0_s;
  j["t1_s"] = OptionalToJson(s.t1_s);
  return j;
}

MetricsSpec ParseMetrics(JsonReader& r) {
  MetricsSpec m;
  m.primary = ParseWindow(r, nullptr);
  const Json* windows = r.Optional("windows");
  if (windows != nullptr) {
    if (!windows->is_array())
      r.Fail("windows", "expected an array, got " + DescribeJson(*windows));
    for (size_t i = 0; i < windows->size(); ++i) {
      JsonReader wr((*windows)[i], r.file(),
                    JoinPath(r.PathOf("windows"), std::to_string(i)));
      MetricsWindow w = ParseWindow(wr, &m.primary);
      wr.Finish();
      for (const auto& other : m.windows) {
        if (other.name == w.name)
          wr.Fail("name", "duplicate window name '" + w.name + "'");
      }
      m.windows.push_back(w);
    }
  }
  if (const Json* stats = r.Optional("stats"); stats != nullptr) {
    if (!stats->is_array())
      r.Fail("stats", "expected an array, got " + DescribeJson(*stats));
    for (size_t i = 0; i < stats->size(); ++i) {
      JsonReader sr((*stats)[i], r.file(),
                    JoinPath(r.PathOf("stats"), std::to_string(i)));
      m.stats.push_back(ParseStat(sr, m));
    }
  }
  r.Finish();
  return m;
}

SafetySpec ParseSafety(JsonReader& r) {
  SafetySpec s;
  const Json* limits = r.Optional("limits");
  if (limits != nullptr) {
    if (!limits->is_array())
      r.Fail("limits", "expected an array, got " + DescribeJson(*limits));
    for (size_t i = 0; i < limits->size(); ++i) {
      JsonReader lr((*limits)[i], r.file(),
                    JoinPath(r.PathOf("limits"), std::to_string(i)));
      SignalLimit l;
      l.signal = lr.RequiredString("signal");
      l.min = lr.OptionalNumber("min");
      l.max = lr.OptionalNumber("max");
      l.max_abs = lr.OptionalNumber("max_abs", Range::Positive());
      if (!l.min && !l.max && !l.max_abs) {
        lr.Fail("max_abs", "expected at least one of min, max, max_abs");
      }
      lr.Finish();
      s.limits.push_back(l);
    }
  }
  r.Finish();
  return s;
}

// Whether r(t) == value for every t in [t0, t1]. Each signal is piecewise
// linear (or a sine) between its breakpoints, so the ends and breakpoints
// inside decide.
bool StaysAt(const SignalSpec& sig, double value, double t0, double t1) {
  std::vector<double> times = {t0, t1};
  if (sig.kind == SignalKind::kSine) {
    const bool moves = sig.amplitude != 0.0 && sig.frequency_hz > 0.0;
    if (moves && t1 > sig.start_s) return false;
  }
  times.push_back(sig.start_s);
  if (sig.end_s) times.push_back(*sig.end_s);
  for (double t : sig.times_s) times.push_back(t);
  for (double t : times) {
    if (t >= t0 && t <= t1 && EvaluateSignal(sig, t) != value) return false;
  }
  return true;
}

// A scored window whose reference never leaves the baseline has scale
// R = 0 (docs/metrics.md): overshoot, band and settling are undefined and
// the run would end with status error. Found here, it is bad input naming
// the window's reference. A set `scale` defines R, so it is fine.
void CheckReferenceMoves(const ExperimentSpec& s, const MetricsWindow& w,
                         const std::string& path) {
  if (w.config.scale) return;
  const double t0 = w.config.t0_s;
  const double t1 =
      std::min(w.config.t1_s.value_or(s.duration_s), s.duration_s);
  if (t1 < t0) return;  // an empty window is reported by the run
  bool stays = false;
  std::string what;
  if (w.reference_value) {
    stays = *w.reference_value == w.config.baseline;
    what = "the constant reference";
  } else {
    const size_t n = s.reference.size();
    for (size_t i = 0; i < n && !stays; ++i) {
      const std::string column = n == 1 ? "ref" : "ref_" + std::to_string(i);
      if (w.reference != column) continue;
      stays = StaysAt(s.reference[i], w.config.baseline, t0, t1);
      what = "the reference '" + column + "'";
    }
  }
  if (!stays) return;
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "%s stays at the baseline %.6g from t = %.6g to %.6g s, so the "
                "scale, overshoot and settling time are undefined: give a "
                "reference that moves, set %sbaseline to the signal's rest "
                "value, or set %sscale",
                what.c_str(), w.config.baseline, t0, t1, path.c_str(),
                path.c_str());
  throw InputError(s.file, path + "reference", buf);
}

// Whether override `set_path` can be behind an error at `error_path`: one
// is the other or lies inside it.
bool Related(const std::string& set_path, const std::string& error_path) {
  auto inside = [](const std::string& a, const std::string& b) {
    return a.size() > b.size() && a.compare(0, b.size(), b) == 0 &&
           a[b.size()] == '.';
  };
  return set_path == error_path || inside(error_path, set_path) ||
         inside(set_path, error_path);
}

// An error of the spec with `sets` applied, named after the --set behind it
// (the last one whose path is related to the error's, else all of them),
// since the spec file alone parsed.
InputError BlameOverrides(const InputError& e,
                          const std::vector<std::pair<std::string, Json>>& sets,
                          const std::string& file) {
  std::string flags;
  for (size_t i = sets.size(); i-- > 0;) {
    if (Related(sets[i].first, e.path())) {
      flags = AssignmentName("--set", sets[i].first, sets[i].second);
      break;
    }
  }
  if (flags.empty()) {
    for (const auto& [path, value] : sets)
      flags +=
          (flags.empty() ? "" : " ") + AssignmentName("--set", path, value);
  }
  return InputError(flags, e.path(),
                    e.message() + " (--set applied to " + file + ")");
}

}  // namespace

void CheckRunName(const std::string& name, const std::string& file,
                  const std::string& path) {
  if (name.size() > kMaxRunNameBytes) {
    throw InputError(
        file, path,
        "expected a name of at most " + std::to_string(kMaxRunNameBytes) +
            " bytes (it names a folder), got " + QuoteForMessage(name, '"'));
  }
  for (unsigned char c : name) {
    if (c < 0x20 || c == 0x7f) {
      throw InputError(file, path,
                       "expected a name without control characters (it names "
                       "a folder), got " +
                           QuoteForMessage(name, '"'));
    }
  }
  if (name.find_first_of("/\\") != std::string::npos || name == "." ||
      name == "..") {
    throw InputError(file, path,
                     "expected a name usable as a folder (no '/'), got " +
                         QuoteForMessage(name, '"'));
  }
}

ExperimentSpec ParseExperiment(const Json& doc, const std::string& file) {
  JsonReader r(doc, file, "");
  ExperimentSpec s;
  s.file = file;
  std::string dir = DirName(file);
  s.name = r.RequiredString("name");
  r.Optional("sweep");  // read by `ortholab sweep`; a run ignores it
  CheckRunName(s.name, file, "name");
  s.model = r.RequiredString("model");
  s.model_path = ResolveSpecPath(s.model, dir);
  if (s.model_path.empty()) {
    r.Fail("model",
           "no such MJCF file " + QuoteForMessage(s.model) +
               " (looked beside the spec, in the folders above it, and in the "
               "current folder)");
  }
  // Plugins first: the controller's type may be one of theirs.
  s.plugins = r.StringArray("plugins", {});
  for (size_t i = 0; i < s.plugins.size(); ++i) {
    const std::string path = r.PathOf("plugins." + std::to_string(i));
    std::string resolved = ResolveSpecPath(s.plugins[i], dir);
    if (resolved.empty()) {
      throw InputError(file, path,
                       "no such plugin file " + QuoteForMessage(s.plugins[i]) +
                           " (looked beside the spec, in the folders above "
                           "it, and in the current folder)");
    }
    try {
      LoadPlugin(resolved);
    } catch (const InputError& e) {
      throw InputError(file, path, e.what());
    }
  }
  s.duration_s = r.RequiredNumber("duration", Range::Positive());
  if (const Json* ts = r.Optional("timestep");
      ts != nullptr && !ts->is_null()) {
    s.timestep_s = JsonReader::AsNumber(*ts, file, "timestep");
    JsonReader::CheckRange(*s.timestep_s, Range::Positive(), file, "timestep");
    if (*s.timestep_s > s.duration_s)
      r.Fail("timestep", "expected timestep <= duration");
  }
  s.controller =
      ParseControllerSpec(r.Required("controller"), file, "controller");

  // No reference (or []) is for controllers driven by something else, such
  // as paper B's admittance loop driven by the hand.
  static const Json kNoReference = Json::array();
  const Json* ref_ptr = r.Optional("reference");
  const Json& ref = ref_ptr != nullptr ? *ref_ptr : kNoReference;
  if (ref.is_array()) {
    s.reference_is_list = true;
    for (size_t i = 0; i < ref.size(); ++i) {
      JsonReader sr(ref[i], file, "reference." + std::to_string(i));
      s.reference.push_back(ParseSignal(sr, dir));
    }
  } else {
    JsonReader sr(ref, file, "reference");
    s.reference.push_back(ParseSignal(sr, dir));
  }

  if (const Json* env = r.Optional("environment"); env != nullptr) {
    JsonReader er(*env, file, "environment");
    s.environment = ParseEnvironment(er, dir);
  }
  if (const Json* sensors = r.Optional("sensors"); sensors != nullptr) {
    JsonReader sr(*sensors, file, "sensors");
    s.sensors = ParseSensors(sr);
  }
  {
    JsonReader mr(r.Required("metrics"), file, "metrics");
    s.metrics = ParseMetrics(mr);
    CheckReferenceMoves(s, s.metrics.primary, "metrics.");
    for (size_t i = 0; i < s.metrics.windows.size(); ++i) {
      CheckReferenceMoves(s, s.metrics.windows[i],
                          "metrics.windows." + std::to_string(i) + ".");
    }
  }
  if (const Json* safety = r.Optional("safety"); safety != nullptr) {
    JsonReader sr(*safety, file, "safety");
    s.safety = ParseSafety(sr);
  }
  if (const Json* log = r.Optional("logging"); log != nullptr) {
    JsonReader lr(*log, file, "logging");
    if (const Json* p = lr.Optional("period_s");
        p != nullptr && !p->is_null()) {
      s.logging.period_s = JsonReader::AsNumber(*p, file, "logging.period_s");
      JsonReader::CheckRange(*s.logging.period_s, Range::Positive(), file,
                             "logging.period_s");
    }
    lr.Finish();
  }
  r.Finish();
  return s;
}

Json ExperimentToJson(const ExperimentSpec& s) {
  Json j;
  j["name"] = s.name;
  j["model"] = s.model;
  // Absent when empty, so specs without plugins keep their hash.
  if (!s.plugins.empty()) j["plugins"] = s.plugins;
  j["duration"] = s.duration_s;
  j["timestep"] = OptionalToJson(s.timestep_s);
  j["controller"] = ControllerSpecToJson(s.controller);
  if (s.reference_is_list) {
    Json list = Json::array();
    for (const auto& r : s.reference) list.push_back(SignalToJson(r));
    j["reference"] = list;
  } else {
    j["reference"] = SignalToJson(s.reference.front());
  }
  j["environment"] = EnvironmentToJson(s.environment);
  j["sensors"] = SensorsToJson(s.sensors);
  Json metrics = WindowToJson(s.metrics.primary);
  Json windows = Json::array();
  for (const auto& w : s.metrics.windows) windows.push_back(WindowToJson(w));
  metrics["windows"] = windows;
  Json stats = Json::array();
  for (const auto& st : s.metrics.stats) stats.push_back(StatToJson(st));
  metrics["stats"] = stats;
  j["metrics"] = metrics;
  Json limits = Json::array();
  for (const auto& l : s.safety.limits) {
    limits.push_back({{"signal", l.signal},
                      {"min", OptionalToJson(l.min)},
                      {"max", OptionalToJson(l.max)},
                      {"max_abs", OptionalToJson(l.max_abs)}});
  }
  j["safety"] = {{"limits", limits}};
  j["logging"] = {{"period_s", OptionalToJson(s.logging.period_s)}};
  return j;
}

void AddOmittedControllerField(Json& doc, const std::string& path,
                               const std::string& origin) {
  std::vector<std::string> parts = SplitPath(path, origin);
  Json* parent = &doc;
  for (size_t i = 0; i + 1 < parts.size() && parent != nullptr; ++i) {
    const std::string& k = parts[i];
    size_t index = 0;
    const char* end = k.data() + k.size();
    // from_chars, not stoul: a 30-digit index is "no such entry", not a
    // std::out_of_range.
    auto [ptr, ec] = std::from_chars(k.data(), end, index);
    if (parent->is_object() && parent->contains(k)) {
      parent = &(*parent)[k];
    } else if (parent->is_array() && ec == std::errc() && ptr == end &&
               index < parent->size()) {
      parent = &(*parent)[index];
    } else {
      parent = nullptr;
    }
  }
  const std::string& key = parts.back();
  if (parent != nullptr && parent->is_object() && !parent->contains(key) &&
      parent->contains("type") && (*parent)["type"].is_string()) {
    if (auto entry = FindController((*parent)["type"].get<std::string>())) {
      for (const auto& f : entry->fields) {
        if (f.name == key) (*parent)[key] = f.default_value;
      }
    }
  }
}

void SetSpecAtPath(Json& doc, const std::string& path, const Json& value,
                   const std::string& origin) {
  AddOmittedControllerField(doc, path, origin);
  SetAtPath(doc, path, value, origin);
}

ExperimentSpec ApplyOverrides(
    const ExperimentSpec& spec,
    const std::vector<std::pair<std::string, Json>>& sets) {
  if (sets.empty()) return spec;
  Json doc = ExperimentToJson(spec);
  for (const auto& [path, value] : sets)
    SetSpecAtPath(doc, path, value, "--set");
  try {
    return ParseExperiment(doc, spec.file);
  } catch (const InputError& e) {
    throw BlameOverrides(e, sets, spec.file);
  }
}

ExperimentSpec ParseExperimentText(const std::string& text,
                                   const std::string& file,
                                   const std::vector<std::string>& overrides) {
  ExperimentSpec spec = ParseExperiment(ParseJsonText(text, file), file);
  std::vector<std::pair<std::string, Json>> sets;
  for (const auto& o : overrides) sets.push_back(ParseAssignment(o, "--set"));
  return ApplyOverrides(spec, sets);
}

ExperimentSpec LoadExperiment(const std::string& file,
                              const std::vector<std::string>& overrides) {
  return ParseExperimentText(ReadTextFile(file, kMaxJsonBytes), file,
                             overrides);
}

}  // namespace ortholab
