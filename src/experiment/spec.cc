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
#include "experiment/compose.h"
#include "experiment/spec_fields.h"
#include "plant/plant.h"

namespace ortholab {
namespace {

// Whether r(t) == value for every t in [t0, t1]. Each signal is piecewise
// linear (or a sine) between its breakpoints, so the ends and breakpoints
// inside decide.
bool StaysAt(const SignalSpec& sig, double value, double t0, double t1) {
  std::vector<double> times = {t0, t1};
  if (sig.kind == SignalKind::kSine || sig.kind == SignalKind::kChirp) {
    const bool moves =
        sig.amplitude != 0.0 &&
        (sig.frequency_hz > 0.0 || sig.f0_hz > 0.0 || sig.f1_hz > 0.0);
    if (moves && t1 > sig.start_s) return false;
  }
  times.push_back(sig.start_s);
  times.push_back(sig.start_s + sig.rise_s);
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
  auto event_time_s = [&](int k, const std::string& key) {
    if (k < 0 || static_cast<size_t>(k) >= events.size()) {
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
  } else if (s.joint_reference && w.reference.rfind("ref.", 0) == 0) {
    const std::optional<ReferenceChannel> c =
        JointReferenceChannel(*s.joint_reference, w.reference.substr(4));
    if (c && c->order == 0) {
      stays = StaysAt(*c->signal, w.config.baseline, t0, t1);
      what = "the reference '" + w.reference + "'";
    }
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

// The index an array path component names ("3"), or nullopt.
std::optional<size_t> ArrayIndex(const std::string& k) {
  size_t index = 0;
  const char* end = k.data() + k.size();
  auto [ptr, ec] = std::from_chars(k.data(), end, index);
  if (k.empty() || ec != std::errc() || ptr != end) return std::nullopt;
  return index;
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

const std::vector<std::string>& PrimaryMetricKeys() {
  static const std::vector<std::string> kKeys = {
      "overshoot_pct", "steady_error", "settling_time_s",
      "settled",       "ah",           "rms_error",
      "max_error",     "t0_s",         "t1_s",
      "scale",         "band_abs",     "samples",
      "signal",        "reference",    "windows",
      "peak_error",    "peak_time_s",  "step_metrics_na"};
  return kKeys;
}

std::vector<std::pair<std::string, std::string>> StatSpec::Columns() const {
  if (!aggregate) return {{signal, reference}};
  std::vector<std::pair<std::string, std::string>> out;
  for (size_t i = 0; i < signals.size(); ++i)
    out.push_back({signals[i], i < references.size() ? references[i] : ""});
  return out;
}

// Each statistic over one signal, then over several (`signals`).
std::vector<StatSpec> StatSpec::SchemaVariants() {
  std::vector<StatSpec> out;
  for (const bool over_signals : {false, true}) {
    for (const std::string& stat : StatNames()) {
      StatSpec s;
      s.stat = stat;
      s.kind = *StatKindFromName(stat);
      s.aggregate = over_signals;
      out.push_back(s);
    }
  }
  return out;
}

void MetricsSpec::Validate(JsonReader& r) const {
  for (size_t i = 0; i < windows.size(); ++i) {
    for (size_t j = 0; j < i; ++j) {
      if (windows[j].name == windows[i].name)
        r.Fail("windows." + std::to_string(i) + ".name",
               "duplicate window name '" + windows[i].name + "'");
    }
  }
  for (size_t i = 0; i < stats.size(); ++i) {
    for (size_t j = 0; j < i; ++j) {
      if (stats[j].name == stats[i].name)
        r.Fail("stats." + std::to_string(i) + ".name",
               "duplicate statistic name '" + stats[i].name + "'");
    }
  }
}

int SpecSchemaVersion(const Json& doc, const std::string& file) {
  if (!doc.is_object() || !doc.contains("schema_version")) return 1;
  const Json& v = doc["schema_version"];
  if (!v.is_number_integer() || v.get<int64_t>() < 1 ||
      v.get<int64_t>() > kSpecSchemaVersion) {
    throw InputError(file, "schema_version",
                     "expected a spec schema this ortholab reads (1 to " +
                         std::to_string(kSpecSchemaVersion) + "), got " +
                         DescribeJson(v) +
                         ": the spec was written by a newer ortholab");
  }
  return static_cast<int>(v.get<int64_t>());
}

Json MigrateSpec(Json doc, const std::string& file) {
  const int version = SpecSchemaVersion(doc, file);
  // 1 -> 2: the same fields, read the same way; only the writing changed.
  if (version == 1 && doc.is_object()) doc["schema_version"] = 2;
  return doc;
}

void LoadSpecPlugins(const Json& doc, const std::string& file) {
  if (!doc.is_object() || !doc.contains("plugins")) return;
  JsonReader r(doc, file, "");
  const std::vector<std::string> plugins = r.StringArray("plugins", {});
  const std::string dir = DirName(file);
  for (size_t i = 0; i < plugins.size(); ++i) {
    const std::string path = "plugins." + std::to_string(i);
    std::string resolved = ResolveSpecPath(plugins[i], dir);
    if (resolved.empty()) {
      throw InputError(file, path,
                       "no such plugin file " + QuoteForMessage(plugins[i]) +
                           " (looked beside the spec, in the folders above "
                           "it, and in the current folder)");
    }
    try {
      LoadPlugin(resolved);
    } catch (const InputError& e) {
      throw InputError(file, path, e.what());
    }
  }
}

void ResolveExperiment(ExperimentSpec& s) {
  const std::string& file = s.file;
  const std::string dir = DirName(file);
  s.model_path = ResolveSpecPath(s.model, dir);
  if (s.model_path.empty()) {
    throw InputError(
        file, "model",
        "no such MJCF file " + QuoteForMessage(s.model) +
            " (looked beside the spec, in the folders above it, and in the "
            "current folder)");
  }
  // The timestep a period is checked against: the spec's, else the
  // model's own (loaded only for a controller that checks its period).
  ResolveControllerSpec(s.controller, file, "controller", [&]() {
    if (s.timestep_s) return *s.timestep_s;
    try {
      return LoadModel(s.model_path)->opt.timestep;
    } catch (const InputError& e) {
      throw InputError(file, "model", s.model + ": " + e.message());
    }
  });
  for (size_t i = 0; i < s.reference.size(); ++i) {
    ResolveSignal(s.reference[i], dir, file,
                  s.reference_is_list ? "reference." + std::to_string(i)
                                      : std::string("reference"));
  }
  if (s.joint_reference)
    ResolveJointReference(*s.joint_reference, s.duration_s, dir, file);
  // The file's own order decides what an event index in a window means;
  // ResolveEnvironment then sorts the events by time.
  size_t unsorted_at = 0;
  const std::vector<ModelSetting>& events = s.environment.events;
  for (size_t i = 1; unsorted_at == 0 && i < events.size(); ++i) {
    if (events[i].time_s < events[i - 1].time_s) unsorted_at = i;
  }
  ResolveEnvironment(s.environment, dir, file, "environment");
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

ExperimentSpec ParseExperiment(const Json& doc, const std::string& file) {
  std::vector<std::string> extends_files;
  Json migrated = MigrateSpec(ComposeSpec(doc, file, &extends_files), file);
  // Plugins first: the controller's type may be one of theirs.
  LoadSpecPlugins(migrated, file);
  JsonReader r(migrated, file, "");
  ExperimentSpec s;
  ConfigReader::ReadNested(r, &s);
  s.file = file;
  s.document = std::move(migrated);
  s.extends_files = std::move(extends_files);
  ResolveExperiment(s);
  return s;
}

Json ExperimentFieldsJson(const ExperimentSpec& s) { return WriteConfig(s); }

Json ExperimentToJson(const ExperimentSpec& s) {
  Json j = WriteConfig(s);
  // The default (no lag) is not written: shipped specs keep their identity.
  if (s.actuation.lag_tau_s == 0.0) j.erase("actuation");
  EraseDefaultSensorFields(s.sensors, &j["sensors"]);
  return j;
}

Json ExperimentJsonSchema() {
  Json s = ConfigJsonSchema<ExperimentSpec>();
  Json& p = s["properties"];
  // A file may say schema 1 (MigrateSpec reads it); absent is 1 too.
  p["schema_version"]["minimum"] = 1;
  p["schema_version"].erase("default");
  p["sweep"] = {{"$ref", "#/$defs/sweep"}};
  p["uncertainty"] = {{"$ref", "#/$defs/uncertainty"}};
  const Json file = {{"type", "string"}, {"minLength", 1}};
  p["extends"] = {
      {"description",
       "spec file(s) this one extends: deep-merged in order, then this "
       "file's keys (docs/spec.md \"Composing specs\")"},
      {"anyOf", {file, Json{{"type", "array"}, {"items", file}}}}};
  // A file that extends others is a part: its keys are known ones, the
  // rest is checked once composed (the merge gives what it leaves out).
  Json keys = Json::array();
  for (auto it = p.begin(); it != p.end(); ++it) keys.push_back(it.key());
  return Json{
      {"if", {{"type", "object"}, {"required", {"extends"}}}},
      {"then", {{"type", "object"}, {"propertyNames", {{"enum", keys}}}}},
      {"else", s},
      {"$defs",
       {{"controller", ControllerJsonSchema()},
        {"sweep", {{"type", "object"}}},
        {"uncertainty", {{"type", "object"}}}}}};
}

void SetSpecAtPath(Json& doc, const std::string& path, const Json& value,
                   const std::string& origin) {
  std::vector<std::string> parts = SplitPath(path, origin);
  Json* at = &doc;
  size_t walked = 0;
  for (; walked + 1 < parts.size(); ++walked) {
    const std::string& k = parts[walked];
    if (at->is_array()) {
      // An entry that exists; else SetAtPath names the bad index.
      const std::optional<size_t> index = ArrayIndex(k);
      if (!index || *index >= at->size()) break;
      at = &(*at)[*index];
      continue;
    }
    if (!at->is_object()) break;
    // A missing object on the way: the field list knows whether it has
    // such a section (the parse that follows says so if not).
    if (!at->contains(k)) (*at)[k] = Json::object();
    at = &(*at)[k];
  }
  const std::string& key = parts.back();
  const bool reached = walked + 1 == parts.size();
  // One joint of a per-joint field written as one number, or by name in a
  // list: the field becomes its object form ({"*": 40, "joint3": 100},
  // {"*": [40, 50], "joint1": 100}),
  // which the field list reads once the joints are known (ListShape).
  if (reached && at->is_number()) {
    *at = Json{{"*", *at}, {key, value}};
    return;
  }
  if (reached && at->is_array() && !ArrayIndex(key) && !at->empty() &&
      std::all_of(at->begin(), at->end(),
                  [](const Json& x) { return x.is_number(); })) {
    *at = Json{{"*", *at}, {key, value}};
    return;
  }
  if (at->is_object() && !at->contains(key)) {
    (*at)[key] = value;
    return;
  }
  SetAtPath(doc, path, value, origin);
}

ExperimentSpec ParseWithOverrides(
    Json doc, const std::string& file,
    const std::vector<std::pair<std::string, Json>>& sets,
    const std::string& origin) {
  if (sets.empty()) return ParseExperiment(doc, file);
  // The sets apply to the composed document (a key only a base file has).
  doc = MigrateSpec(ComposeSpec(doc, file), file);
  const Json original = doc;
  for (const auto& [path, value] : sets)
    SetSpecAtPath(doc, path, value, origin);
  try {
    return ParseExperiment(doc, file);
  } catch (const InputError& e) {
    bool related = false;
    for (const auto& set : sets)
      related = related || Related(set.first, e.path());
    // An error no set names: the file's own, unless the file alone parses
    // (then the sets together caused it, as a duration below the timestep).
    if (!related) {
      try {
        ParseExperiment(original, file);
      } catch (const InputError&) {
        throw e;
      }
    }
    throw BlameOverrides(e, sets, file);
  }
}

ExperimentSpec ApplyOverrides(
    const ExperimentSpec& spec,
    const std::vector<std::pair<std::string, Json>>& sets) {
  if (sets.empty()) return spec;
  return ParseWithOverrides(spec.document, spec.file, sets);
}

ExperimentSpec ParseExperimentText(const std::string& text,
                                   const std::string& file,
                                   const std::vector<std::string>& overrides) {
  Json doc = ParseJsonText(text, file);
  std::vector<std::pair<std::string, Json>> sets;
  for (const auto& o : overrides) sets.push_back(ParseAssignment(o, "--set"));
  return ParseWithOverrides(std::move(doc), file, sets);
}

ExperimentSpec LoadExperiment(const std::string& file,
                              const std::vector<std::string>& overrides) {
  return ParseExperimentText(ReadTextFile(file, kMaxJsonBytes), file,
                             overrides);
}

}  // namespace ortholab
