// The run loop: steps MuJoCo, calls the controller at its own rate, applies
// environment events, logs every signal and checks health every step, so a
// bad run ends with a status instead of garbage.
#pragma once

#include <algorithm>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "experiment/compute_timer.h"
#include "experiment/environment.h"
#include "experiment/hand.h"
#include "experiment/spec.h"
#include "metrics/spill.h"
#include "plant/plant.h"

namespace ortholab {

// The most steps one run may take (duration / timestep); more is an input
// error naming `duration`. At a microsecond a step it is about three hours.
inline constexpr double kMaxRunSteps = 1e10;
// Rows of RunOutput::trace reserved up front (keep_trace); beyond, it grows.
inline constexpr long kTraceReserveRows = 1L << 20;

// How a run ended. The run loop ends with the first four; the last three are
// given by the process that ran it (sweep/worker_pool.h): its worker died on
// a signal or exited, ran over --run-timeout, or over --run-memory.
enum class RunStatus {
  kOk,
  kDiverged,
  kSafetyLimit,
  kError,
  kCrashed,
  kTimeout,
  kOutOfMemory
};
const char* RunStatusName(RunStatus s);
// Every status's name, in the enum's order: ok, diverged, safety_limit,
// error, crashed, timeout, out_of_memory.
const std::vector<std::string>& RunStatusNames();
bool IsRunStatusName(const std::string& name);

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
  // Noise (timing.json, never result.json): the run's wall time and its
  // controller's compute time per call (ComputeControl).
  double wall_time_s = 0.0;
  ComputeTiming compute;
};

// Runs `spec` on a copy of `base` (which must be the model spec.model_path
// names; in options.plants when given). Throws InputError for problems found
// before the first step (a name the model lacks, a control period that is not a
// multiple of the timestep, more than kMaxRunSteps steps); failures during the
// run become the output's status. The metrics are scored as the rows are made
// (TraceScorer), in memory that does not grow with the run's length unless
// keep_trace; a long run keeps what their second pass needs in an unlinked file
// in $TMPDIR (docs/metrics.md, "Long runs"), and std::runtime_error is thrown
// when that file cannot be written.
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
  // Where the run's model/data pair comes from: reused from here (not
  // owned; a sweep's worker keeps one), else made for this run. The result
  // is the same bit for bit (plant/plant.h PlantCache).
  PlantCache* plants = nullptr;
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

// --- The stages of RunExperiment, in its order (declared for their tests).
// Before the first step: ScheduleRun, BindEnvironment, the binding step (the
// observer's derived channels, then the joint channels the controller,
// metrics and limits name), the controller's Reset, LayOutTrace,
// ValidateColumns. Each step k: the due events
// (RunEnvironment::ApplyDue), mj_step1, the control at its rate
// (ComputeControl), FinishStep, RecordRow, HealthCheck, CheckLimits, then the
// row is logged. A failure ends the run after its row is logged.

// The steps of a run and of its control and logging periods.
struct RunSchedule {
  double dt_s = 0.0;
  long n_steps = 0;        // duration / dt_s rounded up, at least 1
  long control_every = 1;  // steps per controller call
  long log_every = 1;      // steps per logged row
};
// InputError for a timestep or duration that is not a finite number > 0,
// more than kMaxRunSteps steps, or a controller or logging period that is
// not a whole number of timesteps.
RunSchedule ScheduleRun(const ExperimentSpec& spec, double dt_s);

// The spec's environment bound to one model: its events by the step they
// take effect at, and the hand.
struct RunEnvironment {
  // (step, setting) in the spec's order (by time); a step of n_steps is
  // never reached.
  std::vector<std::pair<long, BoundSetting>> events;
  size_t next_event = 0;  // the first event not applied yet
  std::optional<BoundHand> hand;
  // Applies, in order, every event not applied yet whose step <= k.
  void ApplyDue(long k) {
    while (next_event < events.size() && events[next_event].first <= k)
      events[next_event++].second.Apply();
  }
};
// Resets `d`, applies the initial settings, binds the events (each to the
// first step at or after its time) and the hand, then mj_forward (again
// after the hand starts). InputError for a name the model lacks or a start
// pose outside a limited joint's range.
RunEnvironment BindEnvironment(const ExperimentSpec& spec,
                               const RunSchedule& schedule, mjModel* m,
                               mjData* d);

// A trace row's parts: "t", the references ("ref", or "ref_0", "ref_1", ...
// for several; "ref.q.<joint>", "ref.qd.<joint>" ... by joint), the plant's
// channels, "u.<actuator>", then
// "<controller type>.<signal>".
struct TraceLayout {
  std::vector<std::string> columns;
  size_t n_ref = 0;  // references, from column 1
  size_t sensor_col = 0, ctrl_col = 0, signal_col = 0;  // each part's first
};
TraceLayout LayOutTrace(const ExperimentSpec& spec,
                        const std::vector<ReferenceChannel>& refs,
                        const Plant& plant,
                        const std::vector<std::string>& signal_names);
// The same with the spec's positional references.
TraceLayout LayOutTrace(const ExperimentSpec& spec, const Plant& plant,
                        const std::vector<std::string>& signal_names);

// InputError naming the spec path when a metrics window, statistic or
// safety limit names a column not in `columns`, or a window starts at or
// after the run's end. Returns the safety limits' columns, in spec order.
std::vector<int> ValidateColumns(const ExperimentSpec& spec,
                                 const std::vector<std::string>& columns,
                                 const Plant& plant);

// sensors.delay_steps D: the last D + 1 observations in a ring. Until row 0
// is D rows old the controller sees the initial observation.
class SensorDelay {
 public:
  SensorDelay(int delay_steps, const std::vector<double>& initial);
  // What the controller measures at step k: `latest` (the observation of
  // row k - 1) without delay, else row k - 1 - D's.
  const double* Measured(long k, const double* latest) const {
    return slots_ == 1 ? latest : &ring_[(k % slots_) * size_];
  }
  // Stores row k's observation in slot k mod (D + 1), which step k + 1 + D
  // reads: the D rows written in between use the other slots.
  void Push(long k, const double* obs) {
    if (slots_ > 1) std::copy(obs, obs + size_, &ring_[(k % slots_) * size_]);
  }

 private:
  long slots_;
  size_t size_;
  std::vector<double> ring_;
};

// actuation.lag_tau_s: each actuator's input u follows the controller's
// command through a first-order lag, u' = (u_cmd - u) / tau, advanced once
// per timestep by the exact solution for a command held over the step
// (u += (1 - exp(-dt/tau)) (u_cmd - u)), so it is stable for any tau and
// the step response is 1 - exp(-t/tau) at every step's end. tau 0: none.
class ActuatorLag {
 public:
  ActuatorLag(double tau_s, double dt_s, const double* initial, int n);
  bool active() const { return active_; }
  // Moves u one timestep towards `command`; the actuators' input after it.
  const std::vector<double>& Step(const double* command);
  const std::vector<double>& value() const { return u_; }

 private:
  bool active_;
  double alpha_;  // the fraction of the gap closed per timestep
  std::vector<double> u_;
};

// Why a run ends early, at the step that found it.
struct StepFailure {
  RunStatus status = RunStatus::kError;
  std::string message;  // ends with " at t = <t> s"
};

// Calls the controller (since_s after its previous call) and copies its
// controls into d->ctrl. An exception from it is a kError failure; the
// controls it left are copied still. With a `timer`, the call's compute
// time goes to it: steady_clock read just before Controller::Compute and
// just after it returns (or its std::exception is caught), so the copy of
// the controls and the failure's message are not timed.
std::optional<StepFailure> ComputeControl(Controller& controller,
                                          const Observation& measured,
                                          const std::vector<double>& ref,
                                          double since_s,
                                          std::vector<double>* ctrl, mjData* d,
                                          ComputeTimer* timer = nullptr);

// The rest of one mj_step after mj_step1 and the control: the step
// mj_step takes for the model's integrator, bit for bit. mj_step2 is that
// for Euler and implicit; under RK4 (which mj_step2 integrates as Euler)
// the acceleration stage, mj_checkAcc, then mj_RungeKutta. The controls and
// applied forces set between the phases hold for the whole step (all four
// RK4 stages). Afterwards sensordata is the step's start's; under RK4 the
// kinematics are those of its last inner stage, not the start's.
void FinishStep(const mjModel* m, mjData* d);

// Fills `row` (layout.columns.size() values) for time t_s.
void RecordRow(const TraceLayout& layout, double t_s,
               const std::vector<double>& ref, const double* obs,
               const std::vector<double>& ctrl, const Controller& controller,
               double* row);

// A run's health at each step: MuJoCo's own checks (it resets the state on
// a bad qpos, qvel, qacc or ctrl and counts a warning) since construction,
// then a non-finite number in the row or in qpos (kDiverged).
class HealthCheck {
 public:
  explicit HealthCheck(const mjData* d);
  std::optional<StepFailure> Check(const mjModel* m, const mjData* d,
                                   const std::vector<std::string>& columns,
                                   const double* row, double t_s) const;

 private:
  int warnings_before_[mjNWARNING];
};

// The first of `limits` (whose columns are `limit_cols`) that row breaks,
// as a kSafetyLimit failure.
std::optional<StepFailure> CheckLimits(const std::vector<SignalLimit>& limits,
                                       const std::vector<int>& limit_cols,
                                       const double* row, double t_s);

}  // namespace ortholab
