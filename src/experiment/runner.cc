#include "experiment/runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>

#include "controllers/registry.h"
#include "core/error.h"
#include "core/finite.h"
#include "core/text.h"
#include "experiment/observation.h"
#include "metrics/trace_scorer.h"

namespace ortholab {
namespace {

// The number of steps of a run: duration / timestep rounded up, refused
// beyond kMaxRunSteps (the count must fit the loop's counters and a run
// must end), and for a timestep or duration that is not a finite number > 0.
long StepCount(const ExperimentSpec& spec, double dt_s) {
  if (!(dt_s > 0) || !std::isfinite(dt_s)) {
    throw InputError(spec.file, "timestep",
                     "expected a timestep > 0 s, got " +
                         FormatNumber(dt_s, kMessageDigits) +
                         (spec.timestep_s ? "" : " (the model's)"));
  }
  if (!(spec.duration_s > 0) || !std::isfinite(spec.duration_s)) {
    throw InputError(spec.file, "duration",
                     "expected a finite number > 0, got " +
                         FormatNumber(spec.duration_s, kMessageDigits));
  }
  const double ratio = spec.duration_s / dt_s;
  if (!(ratio <= kMaxRunSteps)) {
    throw InputError(
        spec.file, "duration",
        "duration " + FormatNumber(spec.duration_s, kMessageDigits) +
            " s at timestep " + FormatNumber(dt_s, kMessageDigits) + " s is " +
            FormatNumber(std::ceil(ratio), kMessageDigits) +
            " steps; at most " + FormatNumber(kMaxRunSteps, kMessageDigits) +
            " steps are allowed (shorten duration or raise timestep)");
  }
  return std::max(1L, std::lround(std::ceil(ratio - 1e-9)));
}

// Steps per period; the period must be a whole number of timesteps.
long StepsPer(double period_s, double dt_s, const std::string& file,
              const std::string& path) {
  double ratio = period_s / dt_s;
  if (!(ratio <= kMaxRunSteps)) {
    throw InputError(
        file, path,
        "expected at most " + FormatNumber(kMaxRunSteps, kMessageDigits) +
            " timesteps of " + FormatNumber(dt_s, kMessageDigits) + " s, got " +
            FormatNumber(period_s, kMessageDigits) + " s");
  }
  long n = std::lround(ratio);
  if (n < 1 || std::fabs(ratio - n) > 1e-6 * ratio) {
    throw InputError(file, path,
                     "expected a whole multiple of the timestep " +
                         std::to_string(dt_s) + " s, got " +
                         std::to_string(period_s));
  }
  return n;
}

// A start pose outside a limited joint's range: MuJoCo would push the
// joint back through its limit at the first step.
void CheckStartPose(const ModelSetting& s, const mjModel* m,
                    const std::string& file, const std::string& path) {
  if (s.element != "joint" || s.field != "qpos") return;
  const int j = mj_name2id(m, mjOBJ_JOINT, s.name.c_str());
  if (j < 0 || !m->jnt_limited[j]) return;
  const double lo = m->jnt_range[2 * j], hi = m->jnt_range[2 * j + 1];
  if (s.value >= lo && s.value <= hi) return;
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "joint '%s' would start at %.6g %s, outside its range [%.6g, "
                "%.6g]: choose a start inside it (or widen the joint's "
                "range in the model)",
                s.name.c_str(), s.value,
                m->jnt_type[j] == mjJNT_SLIDE ? "m" : "rad", lo, hi);
  throw InputError(file, JoinPath(path, "value"), buf);
}

// The model's keyframe `name` (not its time: the run's clock starts at 0);
// InputError at start.keyframe naming the model's keyframes when it has no
// such one.
void StartAtKeyframe(const std::string& name, const mjModel* m, mjData* d,
                     const std::string& file) {
  const int key = mj_name2id(m, mjOBJ_KEY, name.c_str());
  if (key < 0) {
    std::string names;
    for (int k = 0; k < m->nkey; ++k) {
      const char* n = mj_id2name(m, mjOBJ_KEY, k);
      names += (names.empty() ? "" : ", ") +
               (n ? QuoteForMessage(n) : "#" + std::to_string(k));
    }
    throw InputError(file, "start.keyframe",
                     "no keyframe " + QuoteForMessage(name) +
                         " in the model: expected one of its keyframes (" +
                         (names.empty() ? std::string("it has none") : names) +
                         ")");
  }
  mj_resetDataKeyframe(m, d, key);
  d->time = 0.0;
}

// The primary window and the named ones.
std::vector<const MetricsWindow*> MetricsWindows(const MetricsSpec& m) {
  std::vector<const MetricsWindow*> out = {&m.primary};
  for (const auto& w : m.windows) out.push_back(&w);
  return out;
}

// A window's metrics as result.json holds them.
Json WindowJson(const MetricsWindow& w, const Metrics& m) {
  Json j = MetricsToJson(m);
  j["signal"] = w.signal;
  j["reference"] =
      w.reference_value ? Json(*w.reference_value) : Json(w.reference);
  return j;
}

// A statistic's result value: its one value, or its signals' values
// combined; null when one of them is.
Json StatJson(const StatSpec& st,
              const std::vector<std::optional<double>>& values) {
  std::vector<double> v;
  for (const auto& x : values) {
    if (!x) return nullptr;
    v.push_back(*x);
  }
  if (!st.aggregate) return v[0];
  return CombineStats(st.over_kind, v);
}

// The spec's metrics windows (the primary first) and statistics over the
// trace's columns, which must all exist.
TraceScorer MakeScorer(const ExperimentSpec& spec, const Trace& trace,
                       size_t memory_bytes) {
  auto column = [&](const std::string& name) {
    const int c = trace.Column(name);
    ORTHOLAB_CHECK(c >= 0, "no trace column " + name);
    return static_cast<size_t>(c);
  };
  std::vector<ScoredWindow> windows;
  for (const MetricsWindow* w : MetricsWindows(spec.metrics)) {
    ScoredWindow sw;
    sw.config = w->config;
    sw.signal = column(w->signal);
    if (w->reference_value) {
      sw.reference.value = *w->reference_value;
    } else {
      sw.reference.column = column(w->reference);
    }
    windows.push_back(sw);
  }
  // One scored statistic per column pair: an aggregate's come in a row.
  std::vector<ScoredStat> stats;
  for (const StatSpec& st : spec.metrics.stats) {
    for (const auto& [signal, reference] : st.Columns()) {
      ScoredStat ss;
      ss.kind = st.kind;
      ss.signal = column(signal);
      if (st.reference_value) {
        ss.reference.value = *st.reference_value;
      } else if (!reference.empty()) {
        ss.reference.column = column(reference);
      }
      ss.t0_s = st.t0_s;
      ss.t1_s = st.t1_s;
      stats.push_back(ss);
    }
  }
  return TraceScorer(std::move(windows), std::move(stats), memory_bytes);
}

// Copies n doubles (a handful: a row's parts) without a call to memmove,
// which costs more than such a copy; GCC would turn the loop into one.
#if defined(__GNUC__) && !defined(__clang__)
__attribute__((optimize("no-tree-loop-distribute-patterns")))
#endif
inline void
CopyFew(const double* from, size_t n, double* to) {
  for (size_t i = 0; i < n; ++i) to[i] = from[i];
}

std::string Where(double t_s) {
  return " at t = " + FormatNumber(t_s, kMessageDigits) + " s";
}

// The spec's controller, reset on `plant`.
std::unique_ptr<Controller> StartController(const ExperimentSpec& spec,
                                            const Plant& plant,
                                            double period_s) {
  ControllerContext context;
  context.period_s = period_s;
  std::unique_ptr<Controller> controller =
      MakeController(spec.controller, context, spec.file, "controller");
  ResetController(*controller, plant, spec.file);
  return controller;
}

// Binds the joint channels the controller, the metrics and the limits name
// (in that order, after the sensors' derived channels): then the channel
// list is complete before the controller's Reset.
void BindRunChannels(const ExperimentSpec& spec, Plant* plant) {
  BindControllerChannels(ControllerSpecToJson(spec.controller), plant);
  for (const MetricsWindow* w : MetricsWindows(spec.metrics)) {
    plant->FindOrBindChannel(w->signal);
    if (!w->reference_value) plant->FindOrBindChannel(w->reference);
  }
  for (const StatSpec& st : spec.metrics.stats) {
    for (const auto& [signal, reference] : st.Columns()) {
      plant->FindOrBindChannel(signal);
      if (!reference.empty()) plant->FindOrBindChannel(reference);
    }
  }
  for (const SignalLimit& l : spec.safety.limits)
    plant->FindOrBindChannel(l.signal);
}

// Where the logged rows go: the scorer, which scores them as they come in
// fixed memory; the trace's values when keep_trace; the sink when given.
class RowLog {
 public:
  RowLog(const ExperimentSpec& spec, const RunSchedule& schedule,
         const RunLoopOptions& options, Trace* trace)
      : scorer_(MakeScorer(spec, *trace, options.metrics_memory_bytes)),
        trace_(options.keep_trace ? trace : nullptr),
        sink_(options.trace_sink) {
    if (trace_) {
      trace_->values.assign(trace_->columns.size(), {});
      // Reserve what a short run needs; a long one grows as it goes.
      const size_t expected = static_cast<size_t>(std::min<long>(
          schedule.n_steps / schedule.log_every + 2, kTraceReserveRows));
      for (auto& column : trace_->values) column.reserve(expected);
    }
    if (sink_) sink_->Begin(trace->columns);
  }
  void Row(const double* row) {
    if (trace_) {
      for (size_t c = 0; c < trace_->values.size(); ++c)
        trace_->values[c].push_back(row[c]);
    }
    if (sink_) sink_->Row(row);
    scorer_.Row(row);
  }
  TraceScorer::Result Finish() { return scorer_.Finish(); }

 private:
  TraceScorer scorer_;
  Trace* trace_;     // null unless keep_trace
  TraceSink* sink_;  // may be null
};

// The metrics of the rows logged. A failed run is scored where its trace
// allows, so a sweep row shows how far it got; a window it never reached
// is an error entry, a statistic null. A primary window that cannot be
// scored makes an ok run an error.
void ScoreRun(const ExperimentSpec& spec, const TraceScorer::Result& scored,
              RunOutput* out) {
  if (!scored.windows[0]) {
    const std::string& why = scored.window_errors[0];
    if (out->status == RunStatus::kOk) {
      out->status = RunStatus::kError;
      out->message = "metrics: " + why;
    }
    out->metrics = {{"error", why}};
    return;
  }
  out->metrics = WindowJson(spec.metrics.primary, *scored.windows[0]);
  Json windows = Json::object();
  for (size_t i = 0; i < spec.metrics.windows.size(); ++i) {
    const auto& m = scored.windows[1 + i];
    windows[spec.metrics.windows[i].name] =
        m ? WindowJson(spec.metrics.windows[i], *m)
          : Json{{"error", scored.window_errors[1 + i]}};
  }
  out->metrics["windows"] = windows;
  size_t next = 0;
  for (const StatSpec& st : spec.metrics.stats) {
    std::vector<std::optional<double>> values;
    for (size_t k = 0; k < st.Columns().size(); ++k)
      values.push_back(scored.stats[next++]);
    out->metrics[st.name] = StatJson(st, values);
  }
}

}  // namespace

const char* RunStatusName(RunStatus s) {
  return EnumName(s,
                  {"ok", "diverged", "safety_limit", "error", "crashed",
                   "timeout", "out_of_memory"},
                  "error");
}

const std::vector<std::string>& RunStatusNames() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> names;
    for (RunStatus s :
         {RunStatus::kOk, RunStatus::kDiverged, RunStatus::kSafetyLimit,
          RunStatus::kError, RunStatus::kCrashed, RunStatus::kTimeout,
          RunStatus::kOutOfMemory})
      names.push_back(RunStatusName(s));
    return names;
  }();
  return kNames;
}

bool IsRunStatusName(const std::string& name) {
  const auto& names = RunStatusNames();
  return std::find(names.begin(), names.end(), name) != names.end();
}

int Trace::Column(const std::string& name) const {
  for (size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return static_cast<int>(i);
  }
  return -1;
}

ModelPtr LoadExperimentModel(const ExperimentSpec& spec) {
  try {
    return LoadModel(spec.model_path);
  } catch (const InputError& e) {
    throw InputError(spec.file, "model", spec.model + ": " + e.message());
  }
}

Json ScoreTrace(const ExperimentSpec& spec, const Trace& trace) {
  auto score = [&](const MetricsWindow& w) {
    const std::vector<double>& t = trace.values[0];
    const std::vector<double>& y = trace.values[trace.Column(w.signal)];
    std::vector<double> r;
    if (w.reference_value) {
      r.assign(t.size(), *w.reference_value);
    } else {
      r = trace.values[trace.Column(w.reference)];
    }
    return WindowJson(w, ComputeMetrics(t, y, r, w.config));
  };
  Json out = score(spec.metrics.primary);
  Json windows = Json::object();
  for (const auto& w : spec.metrics.windows) {
    try {
      windows[w.name] = score(w);
    } catch (const std::invalid_argument& e) {
      windows[w.name] = {{"error", e.what()}};
    }
  }
  out["windows"] = windows;
  for (const auto& st : spec.metrics.stats) {
    const std::vector<double>& t = trace.values[0];
    std::vector<std::optional<double>> values;
    for (const auto& [signal, reference] : st.Columns()) {
      std::vector<double> r;
      if (st.reference_value) {
        r.assign(t.size(), *st.reference_value);
      } else if (!reference.empty()) {
        r = trace.values[trace.Column(reference)];
      }
      try {
        values.push_back(ComputeStat(st.kind, t,
                                     trace.values[trace.Column(signal)], r,
                                     st.t0_s, st.t1_s));
      } catch (const std::invalid_argument&) {
        values.push_back(std::nullopt);  // e.g. a window the run never reached
      }
    }
    out[st.name] = StatJson(st, values);
  }
  return out;
}

RunOutput RunExperiment(const ExperimentSpec& spec, const mjModel* base,
                        const StepHook& on_step) {
  RunLoopOptions options;
  options.on_step = on_step;
  return RunExperiment(spec, base, options);
}

RunSchedule ScheduleRun(const ExperimentSpec& spec, double dt_s) {
  RunSchedule s;
  s.dt_s = dt_s;
  s.n_steps = StepCount(spec, dt_s);
  if (spec.controller.period_s) {
    s.control_every = StepsPer(*spec.controller.period_s, dt_s, spec.file,
                               "controller.period_s");
  }
  if (spec.logging.period_s) {
    s.log_every =
        StepsPer(*spec.logging.period_s, dt_s, spec.file, "logging.period_s");
  }
  return s;
}

RunEnvironment BindEnvironment(const ExperimentSpec& spec,
                               const RunSchedule& schedule, mjModel* m,
                               mjData* d) {
  const std::string& file = spec.file;
  ResetData(m, d);
  if (spec.start) StartAtKeyframe(spec.start->keyframe, m, d, file);
  for (size_t i = 0; i < spec.environment.initial.size(); ++i) {
    const std::string path = "environment.initial." + std::to_string(i);
    BoundSetting(spec.environment.initial[i], m, d, file, path).Apply();
    CheckStartPose(spec.environment.initial[i], m, file, path);
  }
  RunEnvironment env;
  for (size_t i = 0; i < spec.environment.events.size(); ++i) {
    const ModelSetting& ev = spec.environment.events[i];
    // Takes effect at the first step at or after its time; one after the
    // run's end never does.
    const double at = std::ceil(ev.time_s / schedule.dt_s - 1e-9);
    const long step = at < static_cast<double>(schedule.n_steps)
                          ? std::lround(at)
                          : schedule.n_steps;
    env.events.emplace_back(
        step, BoundSetting(ev, m, d, file,
                           "environment.events." + std::to_string(i)));
  }
  if (spec.environment.hand) {
    env.hand.emplace(*spec.environment.hand, m, file, "environment.hand");
  }
  mj_forward(m, d);
  if (env.hand) {
    env.hand->Start(d);
    env.hand->MoveIntention(d, 0.0);
    mj_forward(m, d);
  }
  return env;
}

TraceLayout LayOutTrace(const ExperimentSpec& spec, const Plant& plant,
                        const std::vector<std::string>& signal_names) {
  return LayOutTrace(spec, PositionalChannels(spec), plant, signal_names);
}

TraceLayout LayOutTrace(const ExperimentSpec& spec,
                        const std::vector<ReferenceChannel>& refs,
                        const Plant& plant,
                        const std::vector<std::string>& signal_names) {
  TraceLayout l;
  l.columns.push_back("t");
  l.n_ref = refs.size();
  for (const ReferenceChannel& r : refs) l.columns.push_back(r.column);
  l.sensor_col = l.columns.size();
  for (int i = 0; i < plant.channel_count(); ++i)
    l.columns.push_back(plant.channel_name(i));
  l.ctrl_col = l.columns.size();
  for (const auto& a : plant.ActuatorNames()) l.columns.push_back("u." + a);
  l.signal_col = l.columns.size();
  for (const auto& s : signal_names)
    l.columns.push_back(spec.controller.type + "." + s);
  return l;
}

std::vector<int> ValidateColumns(const ExperimentSpec& spec,
                                 const std::vector<std::string>& columns,
                                 const Plant& plant) {
  auto column = [&](const std::string& name) {
    return static_cast<int>(std::find(columns.begin(), columns.end(), name) -
                            columns.begin());
  };
  const int n_cols = static_cast<int>(columns.size());
  auto need_column = [&](const std::string& name, const std::string& path) {
    if (column(name) < n_cols) return;
    std::string why;
    if (name.rfind("qpos.", 0) == 0 || name.rfind("qvel.", 0) == 0)
      why = ": " + plant.MissingChannelMessage(name);
    std::string list;
    for (const auto& c : columns) list += (list.empty() ? "" : ", ") + c;
    throw InputError(
        spec.file, path,
        "no trace column '" + name + "' (columns: " + list + ")" + why);
  };
  auto check_window = [&](const MetricsWindow& w, const std::string& path) {
    need_column(w.signal, path + "signal");
    if (!w.reference_value) need_column(w.reference, path + "reference");
    if (w.config.t0_s >= spec.duration_s) {
      throw InputError(spec.file, path + "t0_s", "expected t0_s < duration");
    }
  };
  check_window(spec.metrics.primary, "metrics.");
  for (size_t i = 0; i < spec.metrics.windows.size(); ++i) {
    check_window(spec.metrics.windows[i],
                 "metrics.windows." + std::to_string(i) + ".");
  }
  for (size_t i = 0; i < spec.metrics.stats.size(); ++i) {
    const StatSpec& st = spec.metrics.stats[i];
    std::string path = "metrics.stats." + std::to_string(i) + ".";
    const auto columns = st.Columns();
    for (size_t k = 0; k < columns.size(); ++k) {
      const std::string at = st.aggregate ? "." + std::to_string(k) : "";
      const char* ref_key = st.kind == StatKind::kEnergy
                                ? (st.aggregate ? "velocities" : "velocity")
                                : (st.aggregate ? "references" : "reference");
      need_column(columns[k].first,
                  path + (st.aggregate ? "signals" : "signal") + at);
      if (!columns[k].second.empty())
        need_column(columns[k].second, path + ref_key + at);
    }
  }
  std::vector<int> limit_cols;
  for (size_t i = 0; i < spec.safety.limits.size(); ++i) {
    need_column(spec.safety.limits[i].signal,
                "safety.limits." + std::to_string(i) + ".signal");
    limit_cols.push_back(column(spec.safety.limits[i].signal));
  }
  return limit_cols;
}

SensorDelay::SensorDelay(int delay_steps, const std::vector<double>& initial)
    : slots_(delay_steps > 0 ? delay_steps + 1L : 1L), size_(initial.size()) {
  if (slots_ == 1) return;
  ring_.resize(static_cast<size_t>(slots_) * size_);
  for (long slot = 0; slot < slots_; ++slot)
    std::copy(initial.begin(), initial.end(), ring_.begin() + slot * size_);
}

ActuatorLag::ActuatorLag(double tau_s, double dt_s, const double* initial,
                         int n)
    : active_(tau_s > 0.0),
      alpha_(tau_s > 0.0 ? -std::expm1(-dt_s / tau_s) : 1.0),
      u_(initial, initial + n) {}

const std::vector<double>& ActuatorLag::Step(const double* command) {
  for (size_t i = 0; i < u_.size(); ++i) u_[i] += alpha_ * (command[i] - u_[i]);
  return u_;
}

std::optional<StepFailure> ComputeControl(Controller& controller,
                                          const Observation& measured,
                                          const std::vector<double>& ref,
                                          double since_s,
                                          std::vector<double>* ctrl, mjData* d,
                                          ComputeTimer* timer) {
  std::optional<StepFailure> failure;
  const uint64_t start = timer ? timer->Now() : 0;
  try {
    controller.Compute(measured, ref, since_s, ctrl->data());
    if (timer) timer->Stop(start);
  } catch (const std::exception& e) {
    if (timer) timer->Stop(start);
    // The controller's text (a plugin's, maybe), one line and bounded.
    failure = StepFailure{RunStatus::kError,
                          std::string("controller failed") +
                              Where(measured.time_s()) + ": " +
                              ShortForMessage(e.what(), kForeignMessageBytes)};
  }
  CopyFew(ctrl->data(), ctrl->size(), d->ctrl);
  return failure;
}

void FinishStep(const mjModel* m, mjData* d) {
  if (m->opt.integrator != mjINT_RK4) {
    mj_step2(m, d);
    return;
  }
  // mj_step2's stages (mj_step1 did position and velocity), with the
  // integrator mj_step would use.
  mj_forwardSkip(m, d, mjSTAGE_VEL, 0);
  mj_checkAcc(m, d);
  if (m->opt.enableflags & mjENBL_FWDINV) mj_compareFwdInv(m, d);
  mj_RungeKutta(m, d, 4);
}

void RecordRow(const TraceLayout& layout, double t_s,
               const std::vector<double>& ref, const double* obs,
               const std::vector<double>& ctrl, const Controller& controller,
               double* row) {
  row[0] = t_s;
  CopyFew(ref.data(), ref.size(), row + 1);
  CopyFew(obs, layout.ctrl_col - layout.sensor_col, row + layout.sensor_col);
  CopyFew(ctrl.data(), ctrl.size(), row + layout.ctrl_col);
  if (layout.signal_col < layout.columns.size())
    controller.Signals(row + layout.signal_col);
}

HealthCheck::HealthCheck(const mjData* d) {
  for (int w = 0; w < mjNWARNING; ++w)
    warnings_before_[w] = d->warning[w].number;
}

std::optional<StepFailure> HealthCheck::Check(
    const mjModel* m, const mjData* d, const std::vector<std::string>& columns,
    const double* row, double t_s) const {
  for (int w :
       {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC, mjWARN_BADCTRL}) {
    if (d->warning[w].number > warnings_before_[w]) {
      static const char* kNames[] = {"",     "",     "",     "",
                                     "qpos", "qvel", "qacc", "ctrl"};
      return StepFailure{RunStatus::kDiverged,
                         std::string("MuJoCo reported a bad ") + kNames[w] +
                             " (dof " + std::to_string(d->warning[w].lastinfo) +
                             ")" + Where(t_s)};
    }
  }
  // One pass without a branch per number; the failure's message (the first
  // non-finite column, then qpos entry) only when there is one.
  const size_t n_cols = columns.size();
  if (AllFinite(row, n_cols) && AllFinite(d->qpos, static_cast<size_t>(m->nq)))
    return std::nullopt;
  for (size_t c = 0; c < n_cols; ++c) {
    if (!std::isfinite(row[c])) {
      return StepFailure{RunStatus::kDiverged,
                         "non-finite " + columns[c] + Where(t_s)};
    }
  }
  for (int i = 0; i < m->nq; ++i) {
    if (!std::isfinite(d->qpos[i])) {
      return StepFailure{
          RunStatus::kDiverged,
          "non-finite qpos[" + std::to_string(i) + "]" + Where(t_s)};
    }
  }
  return std::nullopt;
}

std::optional<StepFailure> CheckLimits(const std::vector<SignalLimit>& limits,
                                       const std::vector<int>& limit_cols,
                                       const double* row, double t_s) {
  for (size_t i = 0; i < limit_cols.size(); ++i) {
    const SignalLimit& l = limits[i];
    const double v = row[limit_cols[i]];
    const bool bad = (l.min && v < *l.min) || (l.max && v > *l.max) ||
                     (l.max_abs && std::fabs(v) > *l.max_abs);
    if (bad) {
      return StepFailure{RunStatus::kSafetyLimit,
                         l.signal + " = " + FormatNumber(v, kMessageDigits) +
                             " outside its limit" + Where(t_s)};
    }
  }
  return std::nullopt;
}

RunOutput RunExperiment(const ExperimentSpec& spec, const mjModel* base,
                        const RunLoopOptions& options) {
  const RunSchedule schedule =
      ScheduleRun(spec, spec.timestep_s.value_or(base->opt.timestep));
  const double dt_s = schedule.dt_s;
  std::optional<Plant> own;
  Plant& plant = options.plants != nullptr
                     ? options.plants->Acquire(base, spec.model_path)
                     : own.emplace(base, spec.model_path);
  mjModel* m = plant.model();
  mjData* d = plant.data();
  if (spec.timestep_s) m->opt.timestep = *spec.timestep_s;

  RunEnvironment env = BindEnvironment(spec, schedule, m, d);
  // The one binding step: every channel, in a fixed order, before Reset.
  Observer observer(spec.sensors, plant, spec.file);
  BindRunChannels(spec, &plant);
  std::unique_ptr<Controller> controller =
      StartController(spec, plant, schedule.control_every * dt_s);
  // The controller's entries first (reference_size() of them).
  const std::vector<ReferenceChannel> refs =
      RunReferences(spec, *controller, m);
  std::vector<double> obs(observer.size(), 0.0);
  observer.SampleJoints(d);
  observer.Observe(m, d, obs.data());

  RunOutput out;
  const TraceLayout layout =
      LayOutTrace(spec, refs, plant, controller->signal_names());
  out.trace.columns = layout.columns;
  const std::vector<int> limit_cols =
      ValidateColumns(spec, layout.columns, plant);
  RowLog log(spec, schedule, options, &out.trace);

  // all: every reference logged; ref: the controller's.
  std::vector<double> all(layout.n_ref, 0.0),
      ref(controller->reference_size(), 0.0), ctrl(m->nu, 0.0),
      row(layout.columns.size(), 0.0);
  SensorDelay delay(spec.sensors.delay_steps, obs);
  ActuatorLag lag(spec.actuation.lag_tau_s, dt_s, d->ctrl, m->nu);
  const HealthCheck health(d);
  long last_control_step = -1;
  // The next controller call and logged row, by step (k % period == 0
  // without a division per step).
  long next_control = 0, next_log = 0;
  const double period_s = schedule.control_every * dt_s;
  ComputeTimer timer(
      (schedule.n_steps + schedule.control_every - 1) / schedule.control_every,
      period_s);
  const auto start = std::chrono::steady_clock::now();

  for (long k = 0; k < schedule.n_steps; ++k) {
    const double t_s = k * dt_s;
    std::optional<StepFailure> failure;
    env.ApplyDue(k);
    if (env.hand) env.hand->MoveIntention(d, t_s);
    mj_step1(m, d);
    observer.SampleJoints(d);  // the state this row's sensors come from
    if (env.hand) env.hand->ApplyForce(m, d, t_s);
    for (size_t i = 0; i < all.size(); ++i) all[i] = refs[i].At(t_s);
    CopyFew(all.data(), ref.size(), ref.data());
    if (k == next_control) {
      next_control += schedule.control_every;
      // The latest measurement: sampled after the previous step (one
      // timestep of sensor delay, as a digital loop's sample-and-hold),
      // or delay_steps rows before it.
      const Observation measured{t_s, delay.Measured(k, obs.data()),
                                 observer.size(), m, d};
      const double since_s =
          last_control_step < 0 ? 0.0 : (k - last_control_step) * dt_s;
      failure =
          ComputeControl(*controller, measured, ref, since_s, &ctrl, d, &timer);
      last_control_step = k;
    }
    // The lagged input reaches the actuators (and the trace's ctrl columns).
    if (lag.active()) {
      const std::vector<double>& u = lag.Step(ctrl.data());
      std::copy(u.begin(), u.end(), d->ctrl);
    }
    if (!failure) FinishStep(m, d);
    out.steps = k + 1;
    out.sim_time_s = t_s;

    // Row at time t_s: MuJoCo computed the sensors from the state at t_s
    // and this step's control.
    observer.Observe(m, d, obs.data());
    delay.Push(k, obs.data());
    RecordRow(layout, t_s, all, obs.data(), lag.active() ? lag.value() : ctrl,
              *controller, row.data());
    if (!failure) failure = health.Check(m, d, layout.columns, row.data(), t_s);
    if (!failure)
      failure = CheckLimits(spec.safety.limits, limit_cols, row.data(), t_s);
    if (failure) {
      out.status = failure->status;
      out.message = std::move(failure->message);
    }
    const bool log_now = k == next_log;
    if (log_now) next_log += schedule.log_every;
    if (log_now || failure) log.Row(row.data());
    if (options.on_step)
      options.on_step(m, d, k, out.trace.columns, row.data(),
                      failure.has_value());
    if (failure) break;
  }
  out.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  out.compute = timer.Summary();
  ScoreRun(spec, log.Finish(), &out);
  return out;
}

}  // namespace ortholab
