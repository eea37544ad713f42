// The run loop: steps MuJoCo, calls the controller at its own rate, applies
// environment events, logs every signal and checks health every step, so a
// bad run ends with a status instead of garbage.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "experiment/spec.h"
#include "metrics/spill.h"
#include "plant/plant.h"

namespace ortholab {

// The most steps one run may take (duration / timestep); more is an input
// error naming `duration`. At a microsecond a step it is about three hours.
inline constexpr double kMaxRunSteps = 1e10;
// Rows of RunOutput::trace reserved up front (keep_trace); beyond, it grows.
inline constexpr long kTraceReserveRows = 1L << 20;

enum class RunStatus { kOk, kDiverged, kSafetyLimit, kError };
const char* RunStatusName(RunStatus s);

struct Trace {
  std::vector<std::string> columns;         // "t" first
  std::vector<std::vector<double>> values;  // values[column][row]
  int Column(const std::string& name) const;
  size_t rows() const { return values.empty() ? 0 : values[0].size(); }
};

struct RunOutput {
  RunStatus status = RunStatus::kOk;
  std::string message;
  Trace trace;
  Json metrics;  // primary metrics plus "windows"; see docs/metrics.md
  long steps = 0;
  double sim_time_s = 0.0;  // time reached
  double wall_time_s = 0.0;
};

// Runs `spec` on a copy of `base` (which must be the model spec.model_path
// names). Throws InputError for problems found before the first step (a name
// the model lacks, a control period that is not a multiple of the timestep,
// more than kMaxRunSteps steps); failures during the run become the output's
// status. The metrics are scored as the rows are made (TraceScorer), in
// memory that does not grow with the run's length unless keep_trace; a long
// run keeps what their second pass needs in an unlinked file in $TMPDIR
// (docs/metrics.md, "Long runs"), and std::runtime_error is thrown when that
// file cannot be written.
//
// `on_step`, when given, is called after every step with the state (to read:
// mjData is not const only because MuJoCo 2.2.2's mjv_updateScene takes it so),
// the step's trace row (laid out as `columns`, the trace's columns) and whether
// the run failed at this step (it ends there); the renderer draws frames from
// it. It runs on
// the caller's thread; an exception from it ends the run and propagates.
using StepHook = std::function<void(const mjModel* m, mjData* d, long step,
                                    const std::vector<std::string>& columns,
                                    const double* row, bool failed)>;

// Receives the trace as the run makes it: Begin() once with the column names,
// then Row() per logged sample (columns.size() values), the failing step's
// row last. An exception from it ends the run and propagates.
class TraceSink {
 public:
  virtual ~TraceSink() = default;
  virtual void Begin(const std::vector<std::string>& columns) = 0;
  virtual void Row(const double* row) = 0;
};

struct RunLoopOptions {
  StepHook on_step;                 // see StepHook; may be empty
  TraceSink* trace_sink = nullptr;  // not owned; may be null
  // Whether RunOutput::trace holds the rows (tests, render, report). Off,
  // it holds only the column names (values is empty), and memory does not
  // grow with duration. The metrics are the same bit for bit either way.
  bool keep_trace = true;
  // Bytes of the metrics' second-pass values held in memory before they go
  // to a temporary file (SpillStore); tests make it small to exercise the
  // file.
  size_t metrics_memory_bytes = SpillStore::kDefaultMemoryBytes;
};

RunOutput RunExperiment(const ExperimentSpec& spec, const mjModel* base,
                        const RunLoopOptions& options);
RunOutput RunExperiment(const ExperimentSpec& spec, const mjModel* base,
                        const StepHook& on_step = nullptr);

// Loads spec.model_path; rethrows MuJoCo's message as an InputError naming
// the spec file and the `model` field.
ModelPtr LoadExperimentModel(const ExperimentSpec& spec);

// Scores `trace` as `spec.metrics` says. Throws std::invalid_argument when a
// window cannot be scored.
Json ScoreTrace(const ExperimentSpec& spec, const Trace& trace);

}  // namespace ortholab
