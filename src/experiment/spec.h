// The experiment spec: what one run is. Parsed from JSON with defaults
// filled, unknown keys rejected and every error naming file and JSON path;
// written back fully resolved into result.json.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "controllers/registry.h"
#include "core/json_reader.h"
#include "experiment/environment.h"
#include "experiment/observation.h"
#include "experiment/signal.h"
#include "metrics/metrics.h"
#include "metrics/stats.h"

namespace ortholab {

// One scored (signal, reference, window) triple.
struct MetricsWindow {
  std::string name;                       // "" for the primary entry
  std::string signal;                     // trace column scored
  std::string reference;                  // trace column ("ref", "ref_0") ...
  std::optional<double> reference_value;  // ... or a constant
  // The window as scored: t0_s/t1_s are absolute times here, resolved from
  // the events below when those are set.
  MetricsConfig config;
  // A window bound tied to an environment event: the bound is that event's
  // time_s plus the written t0_s (t1_s; null = +0), so the window follows
  // the event when it is moved (--set environment.events.0.time_s=4).
  std::optional<size_t> t0_event;
  std::optional<size_t> t1_event;
  // The bounds as written (offsets from the events when those are set).
  double t0_written_s = 0.0;
  std::optional<double> t1_written_s;
};

// One named statistic (metrics.stats): a result key of its own, such as
// mean_interaction_force_N = mean of hand_force over the drag.
struct StatSpec {
  std::string name;
  std::string stat;  // StatNames()
  StatKind kind = StatKind::kMean;
  std::string signal;
  std::string reference;                  // a trace column ...
  std::optional<double> reference_value;  // ... or a constant (a limit)
  double t0_s = 0.0;
  std::optional<double> t1_s;
};

struct MetricsSpec {
  MetricsWindow primary;
  std::vector<MetricsWindow> windows;  // named, scored like the primary
  std::vector<StatSpec> stats;         // top-level result keys by name
};

struct SignalLimit {
  std::string signal;  // trace column
  std::optional<double> min;
  std::optional<double> max;
  std::optional<double> max_abs;
};

struct SafetySpec {
  std::vector<SignalLimit> limits;
};

struct LoggingSpec {
  std::optional<double> period_s;  // unset: every step
};

struct ExperimentSpec {
  std::string name;
  std::string model;  // as written in the spec
  // Controller plugins to load (as written; relative to the spec file).
  std::vector<std::string> plugins;
  double duration_s = 0.0;
  std::optional<double> timestep_s;  // unset: the model's own
  ControllerSpec controller;
  std::vector<SignalSpec> reference;
  bool reference_is_list = false;  // written back in the shape it came
  EnvironmentSpec environment;
  SensorsSpec sensors;
  MetricsSpec metrics;
  SafetySpec safety;
  LoggingSpec logging;

  // Not part of the JSON: where it came from and what the model path
  // resolved to.
  std::string file;
  std::string model_path;
};

// The longest `name` (bytes): it names a folder (NAME_MAX is 255), with
// room left for the suffixes of temporary files.
inline constexpr size_t kMaxRunNameBytes = 200;

// Throws InputError(file, path, ...) unless `name` can name a run folder:
// at most kMaxRunNameBytes, no control characters, no '/' or '\', not "."
// or "..".
void CheckRunName(const std::string& name, const std::string& file,
                  const std::string& path);

// Parses a spec document. `file` names it in errors and anchors relative
// paths. Checks that the model file exists (loading it is the Plant's job).
ExperimentSpec ParseExperiment(const Json& doc, const std::string& file);

// The resolved spec as JSON (every default present, so any field can be
// --set or swept).
Json ExperimentToJson(const ExperimentSpec& spec);

// SetAtPath on a resolved spec document that may also reach a controller
// field the resolved spec leaves out while it has its default (a field with
// FieldMeta::omit_when_empty, such as `controller.model`): the field is
// added with its default first, so --set, sweeps and tune reach it.
void SetSpecAtPath(Json& doc, const std::string& path, const Json& value,
                   const std::string& origin);
// The first half of SetSpecAtPath: adds the omitted field `path` names, if
// it is one (a controller field, sensors.delay_steps, a window's t0_event,
// t1_event or from_peak), with its default.
void AddOmittedField(Json& doc, const std::string& path,
                     const std::string& origin);

// Reads `file`, applies `overrides` ("PATH=VALUE" on the resolved spec; the
// path must exist) and parses the result.
ExperimentSpec LoadExperiment(const std::string& file,
                              const std::vector<std::string>& overrides = {});

// LoadExperiment with the file's content given as `text` (`file` still
// names it and anchors relative paths). Throws only InputError for bad
// input, whatever `text` and `overrides` hold.
ExperimentSpec ParseExperimentText(
    const std::string& text, const std::string& file,
    const std::vector<std::string>& overrides = {});

// Applies overrides to a resolved spec JSON and parses it again. An error
// the overrides cause names the --set behind it ("--set duration=abc"), the
// JSON path, and the spec file the set was applied to.
ExperimentSpec ApplyOverrides(
    const ExperimentSpec& spec,
    const std::vector<std::pair<std::string, Json>>& sets);

}  // namespace ortholab
