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
  w.t0_written_s = r.Number("t0_s", w.t0_written_s, Range::NonNegative());
  if (const Json* t1 = r.Optional("t1_s"); t1 != nullptr) {
    w.t1_written_s = t1->is_null() ? std::nullopt
                                   : std::optional<double>(JsonReader::AsNumber(
                                         *t1, r.file(), r.PathOf("t1_s")));
  }
  auto event_index = [&](const char* key, std::optional<size_t>& out) {
    const Json* v = r.Optional(key);
    if (v == nullptr) return;
    if (v->is_null()) {
      out.reset();
      return;
    }
    out = static_cast<size_t>(r.Int(key, 0, Range::NonNegative()));
  };
  event_index("t0_event", w.t0_event);
  event_index("t1_event", w.t1_event);
  if (!w.t0_event && !w.t1_event && w.t1_written_s &&
      *w.t1_written_s <= w.t0_written_s) {
    r.Fail("t1_s", "expected t1_s > t0_s (" + std::to_string(w.t0_written_s) +
                       "), got " + std::to_string(*w.t1_written_s));
  }
  c.from_peak = r.Bool("from_peak", c.from_peak);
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

// `primary` is null for the primary window; a named window inherits what
// it leaves out from the primary, so it writes a field the primary sets.
Json WindowToJson(const MetricsWindow& w, const MetricsWindow* primary) {
  Json j;
  if (!w.name.empty()) j["name"] = w.name;
  j["signal"] = w.signal;
  j["reference"] =
      w.reference_value ? Json(*w.reference_value) : Json(w.reference);
  j["t0_s"] = w.t0_written_s;
  j["t1_s"] = OptionalToJson(w.t1_written_s);
  // Written only when set, so specs without them keep their variant ids
  // (SetSpecAtPath adds them back with their defaults).
  auto index_json = [](const std::optional<size_t>& v) {
    return v ? Json(*v) : Json(nullptr);
  };
  if (w.t0_event || (primary && primary->t0_event))
    j["t0_event"] = index_json(w.t0_event);
  if (w.t1_event || (primary && primary->t1_event))
    j["t1_event"] = index_json(w.t1_event);
  if (w.config.from_peak || (primary && primary->config.from_peak))
    j["from_peak"] = w.config.from_peak;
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
    "scale",         "band_abs",     "samples",
    "signal",        "reference",    "windows",
    "peak_error",    "peak_time_s",  "step_metrics_na"};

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

// Window bounds tied to events become absolute times. The index counts
// environment.events in time order, which is the file's order (checked).
// `unsorted_at`: 0 when the file lists its events in time order, else the
// index of the first event that comes before its predecessor.
void ResolveWindowBounds(size_t unsorted_at, const ExperimentSpec& s,
                         MetricsWindow& w, const std::string& path) {
  const std::vector<ModelSetting>& events = s.environment.events;
  auto event_time_s = [&](size_t k, const std::string& key) {
    if (k >= events.size()) {
      throw InputError(
          s.file, path + key,
          "expected an index into environment.events (" +
              (events.empty() ? std::string("it is empty")
                              : "0 to " + std::to_string(events.size() - 1)) +
              "), got " + std::to_string(k));
    }
    if (unsorted_at > 0) {
      throw InputError(s.file, path + key,
                       "a window names an event by its index, so list "
                       "environment.events in time order (event " +
                           std::to_string(unsorted_at) +
                           " comes before event " +
                           std::to_string(unsorted_at - 1) + ")");
    }
    return events[k].time_s;
  };
  MetricsConfig& c = w.config;
  c.t0_s = w.t0_event ? event_time_s(*w.t0_event, "t0_event") + w.t0_written_s
                      : w.t0_written_s;
  if (w.t1_event) {
    c.t1_s =
        event_time_s(*w.t1_event, "t1_event") + w.t1_written_s.value_or(0.0);
  } else {
    c.t1_s = w.t1_written_s;
  }
  if (c.t1_s && *c.t1_s <= c.t0_s) {
    char buf[160];
    std::snprintf(buf, sizeof(buf),
                  "the window ends at %.6g s, not after its start at %.6g s",
                  *c.t1_s, c.t0_s);
    throw InputError(s.file, path + (w.t1_event ? "t1_event" : "t1_s"), buf);
  }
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
    // Events are sorted by time on reading; the file's own order decides
    // what an index in a window means.
    size_t unsorted_at = 0;
    if (const Json* env = r.Optional("environment");
        env != nullptr && env->is_object() && env->contains("events")) {
      const Json& raw = (*env)["events"];
      for (size_t i = 1; unsorted_at == 0 && i < raw.size(); ++i) {
        if (raw[i]["time_s"].get<double>() < raw[i - 1]["time_s"].get<double>())
          unsorted_at = i;
      }
    }
    ResolveWindowBounds(unsorted_at, s, s.metrics.primary, "metrics.");
    for (size_t i = 0; i < s.metrics.windows.size(); ++i) {
      ResolveWindowBounds(unsorted_at, s, s.metrics.windows[i],
                          "metrics.windows." + std::to_string(i) + ".");
    }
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
  Json metrics = WindowToJson(s.metrics.primary, nullptr);
  Json windows = Json::array();
  for (const auto& w : s.metrics.windows)
    windows.push_back(WindowToJson(w, &s.metrics.primary));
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

namespace {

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

// Spec fields ExperimentToJson leaves out while they have their default
// (so older specs keep their variant ids): SetSpecAtPath adds them first.
void AddOmittedSpecField(Json& doc, const std::string& path,
                         const std::string& origin) {
  std::vector<std::string> parts = SplitPath(path, origin);
  const std::string& key = parts.back();
  Json* parent = nullptr;
  if (parts.size() == 2 && parts[0] == "sensors" && key == "delay_steps") {
    if (doc.contains("sensors") && doc["sensors"].is_object())
      parent = &doc["sensors"];
  } else if (parts.size() == 3 && parts[0] == "environment" &&
             parts[1] == "hand" && key == "reaction_s") {
    if (doc.contains("environment") && doc["environment"].is_object() &&
        doc["environment"].contains("hand") &&
        doc["environment"]["hand"].is_object())
      parent = &doc["environment"]["hand"];
  } else if (key == "t0_event" || key == "t1_event" || key == "from_peak") {
    if (!doc.contains("metrics") || !doc["metrics"].is_object()) return;
    Json& metrics = doc["metrics"];
    if (parts.size() == 2 && parts[0] == "metrics") {
      parent = &metrics;
    } else if (parts.size() == 4 && parts[0] == "metrics" &&
               parts[1] == "windows" && metrics.contains("windows") &&
               metrics["windows"].is_array()) {
      size_t index = 0;
      const char* end = parts[2].data() + parts[2].size();
      auto [ptr, ec] = std::from_chars(parts[2].data(), end, index);
      if (ec == std::errc() && ptr == end && index < metrics["windows"].size())
        parent = &metrics["windows"][index];
    }
  }
  if (parent == nullptr || !parent->is_object() || parent->contains(key))
    return;
  if (key == "delay_steps") {
    (*parent)[key] = 0;
  } else if (key == "reaction_s") {
    (*parent)[key] = 0.0;
  } else if (key == "from_peak") {
    (*parent)[key] = false;
  } else {
    (*parent)[key] = nullptr;
  }
}

}  // namespace

void AddOmittedField(Json& doc, const std::string& path,
                     const std::string& origin) {
  AddOmittedSpecField(doc, path, origin);
  AddOmittedControllerField(doc, path, origin);
}

void SetSpecAtPath(Json& doc, const std::string& path, const Json& value,
                   const std::string& origin) {
  AddOmittedField(doc, path, origin);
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
