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
#include "experiment/joint_reference.h"
#include "experiment/observation.h"
#include "experiment/signal.h"
#include "experiment/uncertainty.h"
#include "metrics/metrics.h"
#include "metrics/stats.h"

namespace ortholab {

// The resolved spec's schema: written as "schema_version"; a file without
// it is schema 1 (MigrateSpec).
inline constexpr int kSpecSchemaVersion = 2;

// One scored (signal, reference, window) triple.
struct MetricsWindow {
  std::string name;                       // "" for the primary entry
  std::string signal;                     // trace column scored
  std::string reference = "ref";          // trace column ("ref", "ref_0") ...
  std::optional<double> reference_value;  // ... or a constant
  // The window as scored: t0_s/t1_s are absolute times here, resolved from
  // the events below by ResolveExperiment when those are set.
  MetricsConfig config;
  // A window bound tied to an environment event: the bound is that event's
  // time_s plus the written t0_s (t1_s; null = +0), so the window follows
  // the event when it is moved (--set environment.events.0.time_s=4).
  std::optional<int> t0_event;
  std::optional<int> t1_event;
  // The bounds as written (offsets from the events when those are set).
  double t0_written_s = 0.0;
  std::optional<double> t1_written_s;
  // Not a field: a named window (metrics.windows), which has a `name` and
  // inherits what it leaves out from the primary.
  bool named = false;

  template <class Archive>
  void Serialize(Archive* a) {
    if (named)
      a->Visit(ORTHOLAB_NVP(name), FieldMeta{"", "its name"}.Require());
    FieldMeta signal_meta{"", "the trace column scored"};
    if (!named) signal_meta.required = true;
    a->Visit(ORTHOLAB_NVP(signal), signal_meta);
    a->VisitStringOrNumber("reference", &reference, &reference_value,
                           {"", "a trace column or a constant"});
    a->Visit(
        "t0_s", &t0_written_s,
        {"s", "window start (after t0_event when set)", Range::NonNegative()});
    a->Visit("t1_s", &t1_written_s,
             {"s", "window end (null: the end; after t1_event when set)"});
    const FieldMeta event{"", "index into environment.events (null: none)",
                          Range::NonNegative()};
    a->Visit(ORTHOLAB_NVP(t0_event), event);
    a->Visit(ORTHOLAB_NVP(t1_event), event);
    a->OnRead([this](JsonReader& r) {
      if (!t0_event && !t1_event && t1_written_s &&
          *t1_written_s <= t0_written_s) {
        r.Fail("t1_s", "expected t1_s > t0_s (" + std::to_string(t0_written_s) +
                           "), got " + std::to_string(*t1_written_s));
      }
    });
    a->Visit("from_peak", &config.from_peak,
             {"", "score the recovery from the largest error"});
    a->Visit("band", &config.band_fraction,
             {"", "settling band, fraction of the scale", {0.0, 1.0, true}});
    a->Visit("steady_window_s", &config.steady_window_s,
             {"s", "steady-error window (null: last 10 %)", Range::Positive()});
    a->Visit("baseline", &config.baseline, {"", "rest value of the signal"});
    a->Visit(
        "scale", &config.scale,
        {"", "size of the reference move (null: measured)", Range::Positive()});
    a->Visit("weights", &config.weights,
             {"", "AH weights on overshoot, steady error, settling",
              Range::NonNegative()});
  }
};

// One named statistic (metrics.stats): a result key of its own, such as
// mean_interaction_force_N = mean of hand_force over the drag.
struct StatSpec {
  std::string name;
  std::string stat;                 // StatNames()
  StatKind kind = StatKind::kMean;  // not a field: from stat
  std::string signal;
  std::string reference;                  // a trace column ...
  std::optional<double> reference_value;  // ... or a constant (a limit)
  // An aggregate (the entry has `signals`): the statistic of each signal
  // (against references[i] when it needs one), combined by `over`.
  bool aggregate = false;  // not a field: whether `signals` is given
  std::vector<std::string> signals;
  std::vector<std::string> references;
  std::string over;                                // AggregateNames()
  AggregateKind over_kind = AggregateKind::kMean;  // not a field: from over
  double t0_s = 0.0;
  std::optional<double> t1_s;

  // (signal, reference column or "") of each statistic the entry scores.
  std::vector<std::pair<std::string, std::string>> Columns() const;

  template <class Archive>
  void Serialize(Archive* a);
  // One statistic of each kind, for its JSON Schema (ConfigSchema).
  static std::vector<StatSpec> SchemaVariants();

 private:
  template <class Archive>
  void SerializeAggregate(Archive* a);
};

struct MetricsSpec {
  MetricsWindow primary;
  std::vector<MetricsWindow> windows;  // named, scored like the primary
  std::vector<StatSpec> stats;         // top-level result keys by name

  template <class Archive>
  void Serialize(Archive* a) {
    a->Inline(&primary);
    MetricsWindow inherited = primary;
    inherited.named = true;
    inherited.name.clear();
    a->Visit(ORTHOLAB_NVP(windows), {"", "named windows scored the same way"},
             &inherited);
    a->Visit(ORTHOLAB_NVP(stats), {"", "named statistics"});
  }
  // Window and statistic names are unique.
  void Validate(JsonReader& r) const;
};

struct SignalLimit {
  std::string signal;  // trace column
  std::optional<double> min;
  std::optional<double> max;
  std::optional<double> max_abs;

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(signal), FieldMeta{"", "trace column"}.Require());
    a->Visit(ORTHOLAB_NVP(min), {"", "lowest allowed value (null: none)"});
    a->Visit(ORTHOLAB_NVP(max), {"", "highest allowed value (null: none)"});
    a->Visit(ORTHOLAB_NVP(max_abs),
             {"", "largest allowed |value| (null: none)", Range::Positive()});
  }
  void Validate(JsonReader& r) const {
    if (!min && !max && !max_abs)
      r.Fail("max_abs", "expected at least one of min, max, max_abs");
  }
};

struct SafetySpec {
  std::vector<SignalLimit> limits;

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(limits), {"", "limits that end the run"});
  }
};

struct LoggingSpec {
  std::optional<double> period_s;  // unset: every step

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(period_s),
             {"s", "trace row period (null: every step)", Range::Positive()});
  }
};

// Where the run starts: a keyframe of the model (its qpos, qvel, act, ctrl
// and mocap poses; not its time), before environment.initial applies.
struct StartSpec {
  std::string keyframe;

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(keyframe),
             FieldMeta{"", "the MJCF keyframe's name"}.Require());
  }
};

// How the controller's command reaches the actuators. lag_tau_s > 0: each
// actuator's input follows the command through a first-order lag,
// u' = (u_cmd - u) / tau, integrated exactly over each timestep
// (u += (1 - exp(-dt/tau)) (u_cmd - u)); a slow push-rod drive. 0: none.
struct ActuationSpec {
  double lag_tau_s = 0.0;

  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(lag_tau_s),
             {"s", "first-order actuator lag time constant (0: none)",
              Range::NonNegative()});
  }
};

struct ExperimentSpec {
  int schema_version = kSpecSchemaVersion;
  std::string name;
  std::string model;  // as written in the spec
  // Controller plugins to load (as written; relative to the spec file).
  std::vector<std::string> plugins;
  double duration_s = 0.0;
  std::optional<double> timestep_s;  // unset: the model's own
  ControllerSpec controller;
  std::vector<SignalSpec> reference;
  bool reference_is_list = true;  // written back in the shape it came
  // References by joint name (instead of `reference`), derivatives derived.
  std::optional<JointReferenceSpec> joint_reference;
  std::optional<StartSpec> start;  // null: the model's qpos0
  EnvironmentSpec environment;
  SensorsSpec sensors;
  MetricsSpec metrics;
  SafetySpec safety;
  LoggingSpec logging;
  // Written only when set (lag_tau_s > 0), so specs without a lag keep their
  // resolved form and identity.
  ActuationSpec actuation;

  // Not fields: where it came from, the document it was read from (migrated,
  // --set applied: what sweeps and tune set their values in), and what
  // ResolveExperiment resolved the model path to.
  std::string file;
  Json document;
  std::string model_path;
  // The files "extends" merged in (ComposeSpec), for the run's identity.
  std::vector<std::string> extends_files;

  template <class Archive>
  void Serialize(Archive* a);
};

// The longest `name` (bytes): it names a folder (NAME_MAX is 255), with
// room left for the suffixes of temporary files.
inline constexpr size_t kMaxRunNameBytes = 200;

// Throws InputError(file, path, ...) unless `name` can name a run folder:
// at most kMaxRunNameBytes, no control characters, no '/' or '\', not "."
// or "..".
void CheckRunName(const std::string& name, const std::string& file,
                  const std::string& path);

// The spec's schema_version (1 when absent), or InputError naming it when
// it is not a version this ortholab reads.
int SpecSchemaVersion(const Json& doc, const std::string& file);

// `doc` in the current schema (kSpecSchemaVersion). Schema 1 is a file
// without "schema_version": its fields are read as schema 2's (schema 2
// changed only how the resolved spec is written: every default present),
// so migrating adds the version. A newer or unknown version is InputError.
Json MigrateSpec(Json doc, const std::string& file);

// Loads the plugins `doc` lists (resolved beside the spec file), so their
// controller types can be read. InputError names plugins.<i>.
void LoadSpecPlugins(const Json& doc, const std::string& file);

// The resolve step, after reading: finds the model file and the csv files
// of the signals, sorts the events, turns window bounds tied to events into
// times, checks that each scored reference moves, and resolves the
// controller (its model files, its period against the timestep). Besides
// ComposeSpec (which reads the extended spec files before the read), the
// only place a spec touches the file system.
void ResolveExperiment(ExperimentSpec& spec);

// Parses a spec document: ComposeSpec (the files "extends" names),
// MigrateSpec, LoadSpecPlugins, one read through the field list
// (ExperimentSpec::Serialize), ResolveExperiment. `file`
// names it in errors and anchors relative paths.
ExperimentSpec ParseExperiment(const Json& doc, const std::string& file);

// The resolved spec as JSON: every field present (defaults too) and
// "schema_version", so any field can be --set or swept.
Json ExperimentToJson(const ExperimentSpec& spec);

// Sets `path` in a spec document: missing objects on the way are created
// and a missing last key is added, so a field the file leaves at its
// default can be set; the parse that follows rejects a path that names no
// field, listing the allowed keys.
void SetSpecAtPath(Json& doc, const std::string& path, const Json& value,
                   const std::string& origin);

// Reads `file`, applies `overrides` ("PATH=VALUE") to its document and
// parses the result once.
ExperimentSpec LoadExperiment(const std::string& file,
                              const std::vector<std::string>& overrides = {});

// LoadExperiment with the file's content given as `text` (`file` still
// names it and anchors relative paths). Throws only InputError for bad
// input, whatever `text` and `overrides` hold.
ExperimentSpec ParseExperimentText(
    const std::string& text, const std::string& file,
    const std::vector<std::string>& overrides = {});

// Applies `sets` to the document `spec` was read from and parses it once.
// An error the sets cause names the --set behind it ("--set duration=abc"),
// the JSON path, and the spec file the set was applied to.
ExperimentSpec ApplyOverrides(
    const ExperimentSpec& spec,
    const std::vector<std::pair<std::string, Json>>& sets);
// The same on a document: `doc` with `sets` applied, parsed once.
ExperimentSpec ParseWithOverrides(
    Json doc, const std::string& file,
    const std::vector<std::pair<std::string, Json>>& sets,
    const std::string& origin = "--set");

// The JSON Schema (draft 2020-12) of a spec file, from the field lists
// (ConfigSchema): `controller` is $defs/controller (ControllerJsonSchema),
// `sweep` is $defs/sweep and `uncertainty` $defs/uncertainty, left open here
// (the sweep layer fills it in: app/schemas.cc). The field lists' schema is the
// `else` of an if/then: a file with "extends" is a part, whose top-level keys
// are known ones.
Json ExperimentJsonSchema();

// Keys the primary window writes into result.metrics: a statistic may not
// take one of these names.
const std::vector<std::string>& PrimaryMetricKeys();

template <class Archive>
void StatSpec::Serialize(Archive* a) {
  a->Visit(ORTHOLAB_NVP(name), FieldMeta{"", "its result key"}.Require());
  a->OnRead([this](JsonReader& r) {
    for (const auto& key : PrimaryMetricKeys()) {
      if (name == key)
        r.Fail("name", "'" + name + "' is a key of the primary metrics");
    }
  });
  a->Visit(ORTHOLAB_NVP(stat),
           FieldMeta{"", "the statistic"}.Choices(StatNames()).Require());
  a->OnRead([this](JsonReader&) { kind = *StatKindFromName(stat); });
  a->OnRead([this](JsonReader& r) { aggregate = r.Has("signals"); });
  if (aggregate) {
    SerializeAggregate(a);
  } else if (kind == StatKind::kEnergy) {
    a->Visit(ORTHOLAB_NVP(signal), FieldMeta{"", "torque column"}.Require());
    a->Visit(
        "velocity", &reference,
        FieldMeta{"", "the velocity column the torque works on"}.Require());
  } else {
    a->Visit(ORTHOLAB_NVP(signal), FieldMeta{"", "trace column"}.Require());
  }
  if (aggregate || kind == StatKind::kEnergy) {
    // Read above.
  } else if (StatNeedsReference(kind)) {
    a->OnRead([this](JsonReader& r) {
      if (!r.Has("reference"))
        r.Fail("reference", "'" + stat +
                                "' needs a reference: a trace column or a "
                                "number");
    });
    a->VisitStringOrNumber("reference", &reference, &reference_value,
                           {"", "a trace column or a constant"});
  } else {
    a->OnRead([this](JsonReader& r) {
      const Json* ref = r.Optional("reference");
      if (ref != nullptr && !ref->is_null())
        r.Fail("reference", "'" + stat + "' takes no reference");
    });
  }
  a->Visit(ORTHOLAB_NVP(t0_s), {"s", "window start", Range::NonNegative()});
  a->Visit(ORTHOLAB_NVP(t1_s), {"s", "window end (null: the end)"});
  a->OnRead([this](JsonReader& r) {
    if (t1_s && *t1_s <= t0_s) r.Fail("t1_s", "expected t1_s > t0_s");
  });
}

template <class Archive>
void StatSpec::SerializeAggregate(Archive* a) {
  FieldMeta signals_meta{"", "trace columns, one statistic each"};
  signals_meta.nonempty = true;
  a->Visit(ORTHOLAB_NVP(signals), signals_meta.Require());
  a->Visit(ORTHOLAB_NVP(over), FieldMeta{"", "how the signals' values combine"}
                                   .Choices(AggregateNames())
                                   .Require());
  a->OnRead([this](JsonReader&) { over_kind = *AggregateKindFromName(over); });
  const char* key = kind == StatKind::kEnergy ? "velocities" : "references";
  if (StatNeedsReference(kind)) {
    a->Visit(key, &references,
             FieldMeta{"", kind == StatKind::kEnergy
                               ? "velocity column of each torque"
                               : "reference column of each signal"}
                 .Require());
    a->OnRead([this, key](JsonReader& r) {
      if (references.size() != signals.size())
        r.Fail(key, "expected " + std::to_string(signals.size()) +
                        " columns (one per signal), got " +
                        std::to_string(references.size()));
    });
  } else {
    a->OnRead([this](JsonReader& r) {
      if (r.Has("references"))
        r.Fail("references", "'" + stat + "' takes no reference");
    });
  }
}

template <class Archive>
void ExperimentSpec::Serialize(Archive* a) {
  a->Visit(ORTHOLAB_NVP(schema_version),
           {"", "the spec's schema (absent: 1, migrated)",
            Range::Closed(kSpecSchemaVersion, kSpecSchemaVersion)});
  a->Visit(ORTHOLAB_NVP(name),
           FieldMeta{"", "the run's name (its folder)"}.Require());
  a->OnRead([this](JsonReader& r) { CheckRunName(name, r.file(), "name"); });
  a->Visit(ORTHOLAB_NVP(model), FieldMeta{"", "the MJCF file"}.Require());
  a->Visit(ORTHOLAB_NVP(plugins), {"", "controller plugins to load"});
  a->Visit("duration", &duration_s,
           FieldMeta{"s", "simulated time", Range::Positive()}.Require());
  a->Visit("timestep", &timestep_s,
           {"s", "simulation step (null: the model's)", Range::Positive()});
  a->OnRead([this](JsonReader& r) {
    if (timestep_s && *timestep_s > duration_s)
      r.Fail("timestep", "expected timestep <= duration");
  });
  a->Visit(ORTHOLAB_NVP(controller),
           FieldMeta{"", "{\"type\": ..., \"period_s\": ..., parameters}"}
               .Require());
  a->VisitOneOrList("reference", &reference, &reference_is_list,
                    {"", "reference signal(s): one, or a list ([] none)"});
  a->Visit(ORTHOLAB_NVP(joint_reference),
           {"", "references by joint, derivatives derived (null: none)"});
  a->OnRead([this](JsonReader& r) {
    if (joint_reference && !reference.empty())
      r.Fail("joint_reference",
             "expected either reference (positional) or joint_reference "
             "(by joint), not both");
  });
  a->Visit(ORTHOLAB_NVP(start),
           {"",
            "{\"keyframe\": NAME}: start from a model keyframe (null: "
            "qpos0)"});
  a->Visit(ORTHOLAB_NVP(environment), {"", "settings, events and the hand"});
  a->Visit(ORTHOLAB_NVP(sensors), {"", "noise, delay and derived channels"});
  a->Visit(ORTHOLAB_NVP(metrics),
           FieldMeta{"", "the scored window(s) and statistics"}.Require());
  a->Visit(ORTHOLAB_NVP(safety), {"", "limits that end the run"});
  a->Visit(ORTHOLAB_NVP(logging), {"", "the trace's rows"});
  a->Visit(ORTHOLAB_NVP(actuation),
           {"", "how the command reaches the actuators (a lag)"});
  // Read by `ortholab sweep`; a run ignores it.
  a->OnRead([](JsonReader& r) { r.Optional("sweep"); });
  // Drawn by `ortholab sweep` and `tune`; a run checks it and ignores it.
  a->OnRead([](JsonReader& r) {
    if (const Json* u = r.Optional("uncertainty"); u != nullptr)
      ParseUncertainty(*u, r.file(), r.PathOf("uncertainty"));
  });
  // Merged in before the read (ComposeSpec); kept in the document.
  a->OnRead([](JsonReader& r) { r.Optional("extends"); });
}

}  // namespace ortholab
