#include "experiment/runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "controllers/registry.h"
#include "core/error.h"
#include "experiment/observation.h"
#include "metrics/trace_scorer.h"

namespace ortholab {
namespace {

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

// The number of steps of a run: duration / timestep rounded up, refused
// beyond kMaxRunSteps (the count must fit the loop's counters and a run
// must end), and for a timestep or duration that is not a finite number > 0.
long StepCount(const ExperimentSpec& spec, double dt_s) {
  if (!(dt_s > 0) || !std::isfinite(dt_s)) {
    throw InputError(spec.file, "timestep",
                     "expected a timestep > 0 s, got " + Num(dt_s) +
                         (spec.timestep_s ? "" : " (the model's)"));
  }
  if (!(spec.duration_s > 0) || !std::isfinite(spec.duration_s)) {
    throw InputError(
        spec.file, "duration",
        "expected a finite number > 0, got " + Num(spec.duration_s));
  }
  const double ratio = spec.duration_s / dt_s;
  if (!(ratio <= kMaxRunSteps)) {
    throw InputError(
        spec.file, "duration",
        "duration " + Num(spec.duration_s) + " s at timestep " + Num(dt_s) +
            " s is " + Num(std::ceil(ratio)) + " steps; at most " +
            Num(kMaxRunSteps) +
            " steps are allowed (shorten duration or raise timestep)");
  }
  return std::max(1L, std::lround(std::ceil(ratio - 1e-9)));
}

// Steps per period; the period must be a whole number of timesteps.
long StepsPer(double period_s, double dt_s, const std::string& file,
              const std::string& path) {
  double ratio = period_s / dt_s;
  if (!(ratio <= kMaxRunSteps)) {
    throw InputError(file, path,
                     "expected at most " + Num(kMaxRunSteps) +
                         " timesteps of " + Num(dt_s) + " s, got " +
                         Num(period_s) + " s");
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

std::string ColumnList(const Trace& t) {
  std::string s;
  for (const auto& c : t.columns) s += (s.empty() ? "" : ", ") + c;
  return s;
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
  std::vector<ScoredStat> stats;
  for (const StatSpec& st : spec.metrics.stats) {
    ScoredStat ss;
    ss.kind = st.kind;
    ss.signal = column(st.signal);
    if (st.reference_value) {
      ss.reference.value = *st.reference_value;
    } else if (!st.reference.empty()) {
      ss.reference.column = column(st.reference);
    }
    ss.t0_s = st.t0_s;
    ss.t1_s = st.t1_s;
    stats.push_back(ss);
  }
  return TraceScorer(std::move(windows), std::move(stats), memory_bytes);
}

std::string Where(double t_s) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), " at t = %.6g s", t_s);
  return buf;
}

}  // namespace

const char* RunStatusName(RunStatus s) {
  switch (s) {
    case RunStatus::kOk:
      return "ok";
    case RunStatus::kDiverged:
      return "diverged";
    case RunStatus::kSafetyLimit:
      return "safety_limit";
    case RunStatus::kError:
      return "error";
  }
  return "error";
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
    std::vector<double> r;
    if (st.reference_value) {
      r.assign(t.size(), *st.reference_value);
    } else if (!st.reference.empty()) {
      r = trace.values[trace.Column(st.reference)];
    }
    try {
      out[st.name] =
          ComputeStat(st.kind, t, trace.values[trace.Column(st.signal)], r,
                      st.t0_s, st.t1_s);
    } catch (const std::invalid_argument&) {
      out[st.name] = nullptr;  // e.g. a window the run never reached
    }
  }
  return out;
}

RunOutput RunExperiment(const ExperimentSpec& spec, const mjModel* base,
                        const StepHook& on_step) {
  RunLoopOptions options;
  options.on_step = on_step;
  return RunExperiment(spec, base, options);
}

RunOutput RunExperiment(const ExperimentSpec& spec, const mjModel* base,
                        const RunLoopOptions& options) {
  const StepHook& on_step = options.on_step;
  const std::string& file = spec.file;
  Plant plant(base);
  plant.set_mjcf_path(spec.model_path);
  mjModel* m = plant.model();
  mjData* d = plant.data();
  if (spec.timestep_s) m->opt.timestep = *spec.timestep_s;
  const double dt_s = m->opt.timestep;
  const long n_steps = StepCount(spec, dt_s);
  const long control_every = spec.controller.period_s
                                 ? StepsPer(*spec.controller.period_s, dt_s,
                                            file, "controller.period_s")
                                 : 1;
  plant.set_control_period_s(control_every * dt_s);
  const long log_every =
      spec.logging.period_s
          ? StepsPer(*spec.logging.period_s, dt_s, file, "logging.period_s")
          : 1;

  // Environment: initial values now, events bound for later.
  mj_resetData(m, d);
  for (size_t i = 0; i < spec.environment.initial.size(); ++i) {
    const std::string path = "environment.initial." + std::to_string(i);
    BoundSetting(spec.environment.initial[i], m, d, file, path).Apply();
    CheckStartPose(spec.environment.initial[i], m, file, path);
  }
  std::vector<std::pair<long, BoundSetting>> events;
  for (size_t i = 0; i < spec.environment.events.size(); ++i) {
    const ModelSetting& ev = spec.environment.events[i];
    // Takes effect at the first step at or after its time; one after the
    // run's end never does.
    const double at = std::ceil(ev.time_s / dt_s - 1e-9);
    const long step =
        at < static_cast<double>(n_steps) ? std::lround(at) : n_steps;
    events.emplace_back(
        step, BoundSetting(ev, m, d, file,
                           "environment.events." + std::to_string(i)));
  }
  std::optional<BoundHand> hand;
  if (spec.environment.hand) {
    hand.emplace(*spec.environment.hand, m, file, "environment.hand");
  }
  mj_forward(m, d);
  if (hand) {
    hand->Start(d);
    hand->MoveIntention(d, 0.0);
    mj_forward(m, d);
  }
  Observer observer(spec.sensors, plant, file);

  std::unique_ptr<Controller> controller =
      MakeController(spec.controller, file, "controller");
  ResetController(*controller, plant, file);
  if (controller->reference_size() != static_cast<int>(spec.reference.size())) {
    throw InputError(file, "reference",
                     "controller '" + spec.controller.type + "' expects " +
                         std::to_string(controller->reference_size()) +
                         " reference signal(s), got " +
                         std::to_string(spec.reference.size()));
  }

  // Joint channels the metrics and limits name exist once asked for; then
  // the channel list is complete and the first observation can be taken.
  for (const MetricsWindow* w : MetricsWindows(spec.metrics)) {
    plant.FindChannel(w->signal);
    if (!w->reference_value) plant.FindChannel(w->reference);
  }
  for (const StatSpec& st : spec.metrics.stats) {
    plant.FindChannel(st.signal);
    if (!st.reference.empty()) plant.FindChannel(st.reference);
  }
  for (const SignalLimit& l : spec.safety.limits) plant.FindChannel(l.signal);
  std::vector<double> obs(observer.size(), 0.0);
  observer.SampleJoints(d);
  observer.Observe(m, d, obs.data());

  // Trace layout: t, reference, sensors, controls, controller signals.
  RunOutput out;
  Trace& trace = out.trace;
  trace.columns.push_back("t");
  const size_t n_ref = spec.reference.size();
  for (size_t i = 0; i < n_ref; ++i) {
    trace.columns.push_back(n_ref == 1 ? "ref" : "ref_" + std::to_string(i));
  }
  const size_t sensor_col = trace.columns.size();
  for (const auto& c : plant.channels()) trace.columns.push_back(c.name);
  const size_t ctrl_col = trace.columns.size();
  for (const auto& a : plant.ActuatorNames()) trace.columns.push_back("u." + a);
  const size_t signal_col = trace.columns.size();
  std::vector<std::string> signal_names = controller->signal_names();
  for (const auto& s : signal_names)
    trace.columns.push_back(spec.controller.type + "." + s);
  const size_t n_cols = trace.columns.size();

  // Every name the metrics and limits use must be a column.
  auto need_column = [&](const std::string& name, const std::string& path) {
    if (trace.Column(name) < 0) {
      std::string why;
      if (name.rfind("qpos.", 0) == 0 || name.rfind("qvel.", 0) == 0)
        why = ": " + plant.MissingChannelMessage(name);
      throw InputError(file, path,
                       "no trace column '" + name +
                           "' (columns: " + ColumnList(trace) + ")" + why);
    }
  };
  auto check_window = [&](const MetricsWindow& w, const std::string& path) {
    need_column(w.signal, path + "signal");
    if (!w.reference_value) need_column(w.reference, path + "reference");
    if (w.config.t0_s >= spec.duration_s) {
      throw InputError(file, path + "t0_s", "expected t0_s < duration");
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
    need_column(st.signal, path + "signal");
    if (!st.reference.empty()) need_column(st.reference, path + "reference");
  }
  std::vector<int> limit_cols;
  for (size_t i = 0; i < spec.safety.limits.size(); ++i) {
    need_column(spec.safety.limits[i].signal,
                "safety.limits." + std::to_string(i) + ".signal");
    limit_cols.push_back(trace.Column(spec.safety.limits[i].signal));
  }

  // Metrics are scored row by row as the run goes, in fixed memory; the
  // rows themselves are kept only when asked for (keep_trace).
  TraceScorer scorer = MakeScorer(spec, trace, options.metrics_memory_bytes);
  if (options.keep_trace) {
    trace.values.assign(n_cols, {});
    // Reserve what a short run needs; a long one grows as it goes.
    const size_t expected = static_cast<size_t>(
        std::min<long>(n_steps / log_every + 2, kTraceReserveRows));
    for (auto& column : trace.values) column.reserve(expected);
  }
  if (options.trace_sink) options.trace_sink->Begin(trace.columns);

  const int nu = m->nu, nobs = observer.size();
  std::vector<double> ref(n_ref, 0.0), ctrl(nu, 0.0), row(n_cols, 0.0);
  // sensors.delay_steps: the last D + 1 observations in a ring; until row
  // 0 is D rows old the controller sees the initial observation.
  const int delay_steps = spec.sensors.delay_steps;
  std::vector<double> delayed;
  if (delay_steps > 0) {
    delayed.resize(static_cast<size_t>(delay_steps + 1) * nobs);
    for (int slot = 0; slot <= delay_steps; ++slot)
      std::copy(obs.begin(), obs.end(), delayed.begin() + slot * nobs);
  }
  int warnings_before[mjNWARNING];
  for (int w = 0; w < mjNWARNING; ++w)
    warnings_before[w] = d->warning[w].number;
  size_t next_event = 0;
  long last_control_step = -1;
  auto start = std::chrono::steady_clock::now();

  for (long k = 0; k < n_steps; ++k) {
    const double t_s = k * dt_s;
    while (next_event < events.size() && events[next_event].first <= k) {
      events[next_event++].second.Apply();
    }
    if (hand) hand->MoveIntention(d, t_s);
    mj_step1(m, d);
    observer.SampleJoints(d);  // the state this row's sensors come from
    if (hand) hand->ApplyForce(m, d, t_s);
    for (size_t i = 0; i < n_ref; ++i)
      ref[i] = EvaluateSignal(spec.reference[i], t_s);
    if (k % control_every == 0) {
      // The latest measurement: sampled after the previous step (one
      // timestep of sensor delay, as a digital loop's sample-and-hold),
      // or delay_steps rows before it.
      const double* channels = obs.data();
      if (delay_steps > 0) channels = &delayed[(k % (delay_steps + 1)) * nobs];
      Observation measured{t_s, channels, m, d};
      double since_s =
          last_control_step < 0 ? 0.0 : (k - last_control_step) * dt_s;
      try {
        controller->Compute(measured, ref, since_s, ctrl.data());
      } catch (const std::exception& e) {
        out.status = RunStatus::kError;
        out.message =
            std::string("controller failed") + Where(t_s) + ": " + e.what();
      }
      last_control_step = k;
      for (int i = 0; i < nu; ++i) d->ctrl[i] = ctrl[i];
    }
    if (out.status == RunStatus::kOk) mj_step2(m, d);
    out.steps = k + 1;
    out.sim_time_s = t_s;

    // Row at time t_s: MuJoCo computed the sensors from the state at t_s
    // and this step's control.
    observer.Observe(m, d, obs.data());
    row[0] = t_s;
    for (size_t i = 0; i < n_ref; ++i) row[1 + i] = ref[i];
    for (int i = 0; i < nobs; ++i) row[sensor_col + i] = obs[i];
    if (delay_steps > 0) {
      // Row k goes to slot k mod (D + 1), which step k + 1 + D reads: the
      // D rows written in between use the other slots.
      std::copy(obs.begin(), obs.end(),
                delayed.begin() + (k % (delay_steps + 1)) * nobs);
    }
    for (int i = 0; i < nu; ++i) row[ctrl_col + i] = ctrl[i];
    if (!signal_names.empty()) controller->Signals(&row[signal_col]);

    // Health: MuJoCo's own checks (it resets the state on bad qpos, qvel or
    // qacc and counts a warning), then non-finite numbers anywhere.
    if (out.status == RunStatus::kOk) {
      for (int w :
           {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC, mjWARN_BADCTRL}) {
        if (d->warning[w].number > warnings_before[w]) {
          static const char* kNames[] = {"",     "",     "",     "",
                                         "qpos", "qvel", "qacc", "ctrl"};
          out.status = RunStatus::kDiverged;
          out.message = std::string("MuJoCo reported a bad ") + kNames[w] +
                        " (dof " + std::to_string(d->warning[w].lastinfo) +
                        ")" + Where(t_s);
          break;
        }
      }
    }
    if (out.status == RunStatus::kOk) {
      for (size_t c = 0; c < n_cols; ++c) {
        if (!std::isfinite(row[c])) {
          out.status = RunStatus::kDiverged;
          out.message = "non-finite " + trace.columns[c] + Where(t_s);
          break;
        }
      }
      for (int i = 0; i < m->nq && out.status == RunStatus::kOk; ++i) {
        if (!std::isfinite(d->qpos[i])) {
          out.status = RunStatus::kDiverged;
          out.message =
              "non-finite qpos[" + std::to_string(i) + "]" + Where(t_s);
        }
      }
    }
    if (out.status == RunStatus::kOk) {
      for (size_t i = 0; i < limit_cols.size(); ++i) {
        const SignalLimit& l = spec.safety.limits[i];
        double v = row[limit_cols[i]];
        bool bad = (l.min && v < *l.min) || (l.max && v > *l.max) ||
                   (l.max_abs && std::fabs(v) > *l.max_abs);
        if (bad) {
          char buf[256];
          std::snprintf(buf, sizeof(buf), "%s = %.6g outside its limit",
                        l.signal.c_str(), v);
          out.status = RunStatus::kSafetyLimit;
          out.message = buf + Where(t_s);
          break;
        }
      }
    }
    if (k % log_every == 0 || out.status != RunStatus::kOk) {
      if (options.keep_trace) {
        for (size_t c = 0; c < n_cols; ++c) trace.values[c].push_back(row[c]);
      }
      if (options.trace_sink) options.trace_sink->Row(row.data());
      scorer.Row(row.data());
    }
    if (on_step)
      on_step(m, d, k, trace.columns, row.data(), out.status != RunStatus::kOk);
    if (out.status != RunStatus::kOk) break;
  }
  out.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();

  // Metrics of a failed run are still computed where the trace allows, so a
  // sweep row shows how far it got; a window it never reached is null.
  TraceScorer::Result scored = scorer.Finish();
  if (!scored.windows[0]) {
    const std::string& why = scored.window_errors[0];
    if (out.status == RunStatus::kOk) {
      out.status = RunStatus::kError;
      out.message = "metrics: " + why;
    }
    out.metrics = {{"error", why}};
    return out;
  }
  out.metrics = WindowJson(spec.metrics.primary, *scored.windows[0]);
  Json windows = Json::object();
  for (size_t i = 0; i < spec.metrics.windows.size(); ++i) {
    const auto& m = scored.windows[1 + i];
    windows[spec.metrics.windows[i].name] =
        m ? WindowJson(spec.metrics.windows[i], *m)
          : Json{{"error", scored.window_errors[1 + i]}};
  }
  out.metrics["windows"] = windows;
  for (size_t i = 0; i < spec.metrics.stats.size(); ++i) {
    const auto& v = scored.stats[i];
    out.metrics[spec.metrics.stats[i].name] = v ? Json(*v) : Json(nullptr);
  }
  return out;
}

}  // namespace ortholab
