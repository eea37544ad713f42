// Tuning: numerical optimisation (NLopt) of numeric spec fields against a
// metric objective, over one or more scenarios. Every evaluation is a normal
// run cached by the id of its resolved spec (as sweeps are), so a rerun of
// the same tune resumes and retraces its path without simulating again; a
// cached run is reused only while its identity (report/identity.h) holds.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "experiment/uncertainty.h"
#include "sweep/evaluate.h"

namespace ortholab {

// The objective of a failed evaluation (status not ok, a null or non-finite
// metric, values the spec rejects): far above any real metric, finite so
// every algorithm can use it.
inline constexpr double kTunePenalty = 1e6;

// One tuned field: bounds [lo, hi]; `log` optimises log(value) (lo > 0).
struct TuneParam {
  std::string path;
  double lo = 0.0, hi = 1.0;
  bool log = false;
};

// "PATH=LO:HI" or "PATH=LO:HI:log". InputError("--param", PATH, ...) for a
// malformed text, LO >= HI or a log range with LO <= 0.
TuneParam ParseTuneParam(const std::string& text);

// Each of `texts` parsed; InputError at --param when there is none or a path
// is given twice.
std::vector<TuneParam> ParseTuneParams(const std::vector<std::string>& texts);

// One weighted term of an objective: w * f(metric) with f the metric itself,
// its distance to a target |v - P| / TOL or its squared distance
// (v - P)^2 / TOL (TOL 1 when not given).
struct ObjectiveTerm {
  enum class Kind { kValue, kAbsDistance, kSquaredDistance };
  double weight = 1.0;
  std::string key;  // dotted metric key (report/results_dir.h)
  Kind kind = Kind::kValue;
  double target = 0.0;  // P
  double scale = 1.0;   // TOL, > 0
};

// "ah", "0.5*ah+2*windows.after_change.steady_error", "2*|ah - 8.58|/0.5",
// "(rms_error - 0.1)^2": terms `[w*]key`, `[w*]|key - P|[/TOL]` or
// `[w*](key - P)^2[/TOL]` joined by '+'. InputError(origin, text, ...) when
// malformed.
std::vector<ObjectiveTerm> ParseObjective(
    const std::string& text, const std::string& origin = "--objective");

// One term's value for its metric's value `v`.
double TermValue(const ObjectiveTerm& term, double v);

// The aggregates over an evaluation's draws x scenarios (docs/robust.md,
// "Aggregates"); "success" is the fraction of cases that succeeded.
inline constexpr const char* kTuneAggregates[] = {
    "mean", "max", "p90", "p95", "cvar90", "cvar95", "success"};
bool IsTuneAggregate(const std::string& name);

// `name` (any of kTuneAggregates but success) of `values` (not empty):
// pXX the linear-interpolation quantile (numpy's default): sorted x_0..x_n-1,
// h = (n - 1) q, x_floor(h) + (h - floor(h)) (x_floor(h)+1 - x_floor(h));
// cvarXX the mean of the worst (1 - q) n values, the last one counted in
// part ((1 - q) n < 1: the worst value).
double AggregateValues(const std::string& name, std::vector<double> values);

// The weight of the quadratic penalty that algorithms without native
// constraints minimise: objective + kConstraintPenalty * sum of squared
// violations (docs/robust.md, "Constraints").
inline constexpr double kConstraintPenalty = 1e4;

// "EXPR <= B" or "EXPR >= B": EXPR an objective expression with an optional
// aggregate, `p95(rms_error)`, `windows.recovery.overshoot_pct` (max), or
// `success`.
struct TuneConstraint {
  std::string text;                  // as given
  std::string aggregate = "max";     // of the cases (kTuneAggregates)
  std::vector<ObjectiveTerm> terms;  // empty for success
  bool upper = true;                 // EXPR <= bound; false: >=
  double bound = 0.0;
  // How far `value` is inside the bound (negative: violated).
  double Margin(double value) const {
    return upper ? bound - value : value - bound;
  }
};

// InputError("--constraint", text, ...) when malformed.
TuneConstraint ParseTuneConstraint(const std::string& text);

struct TuneOptions {
  std::string experiment;
  std::vector<std::string> params;  // "PATH=LO:HI[:log]"
  std::string objective = "ah";
  std::vector<std::string> scenarios;  // more experiment files
  // Of the objective over draws x scenarios: mean|max|p90|p95|cvar90|cvar95
  // |success (the objective is then 1 - success).
  std::string aggregate = "mean";
  std::string algorithm = "bobyqa";
  std::string local = "bobyqa";  // auglag's local method: bobyqa | cobyla
  // "EXPR <= B" / "EXPR >= B" (--constraint, repeatable).
  std::vector<std::string> constraints;
  // Start point by param path (warm starts), clamped into the bounds; the
  // others start at the experiment's values.
  std::map<std::string, double> start;
  // The uncertainty block (experiment/uncertainty.h): the tune file's, else
  // the experiment's "uncertainty" section; each scenario runs once per
  // draw. `draws` >= 1 overrides the block's count (--draws); -1: the
  // block's.
  std::optional<UncertaintyBlock> uncertainty;
  int draws = -1;
  // Worker processes for the runs of one evaluation (--jobs): its draws x
  // scenarios in parallel; results are the same for any count.
  int jobs = 1;
  int max_evals = 50;  // evaluations in all, the start point included
  uint64_t seed = 1;
  std::vector<std::string> sets;  // PATH=VALUE, applied to every scenario
  std::string out_dir = "results/tune";
  bool progress = false;       // one line per evaluation on stderr
  IsolationOptions isolation;  // each run in one worker process
  // --layout folders: also a folder per run, DIR/runs/<id>/ (result.json,
  // timing.json); the runs are in DIR/runs/results.sqlite either way.
  bool layout_folders = false;
  // Set by ReadTuneFile: the tune file, and the flags whose values came
  // from it (its errors then name the file and key).
  std::string tune_file;
  std::set<std::string> from_file;
  // Called after each evaluation with its index (0: the start point), the
  // evaluation budget, its objective and the best so far; from the calling
  // thread (the Python package's progress callback).
  std::function<void(int index, int max_evals, double objective, double best)>
      on_evaluation;
};

struct TuneOutcome {
  Json best;  // the content of best.json
  // The best evaluation (the best feasible one when there is one): its
  // values by param path, objective, whether it meets every constraint,
  // and its metrics by dotted key, aggregated over its cases as the
  // objective is (the mean for success).
  std::map<std::string, double> best_params;
  double best_objective = kTunePenalty;
  bool feasible = true;
  Json best_metrics;
  int evaluations = 0;  // objective evaluations
  int runs_executed = 0;
  int runs_reused = 0;  // complete results found on disk
  // Of runs_executed: runs whose complete result was there but built from
  // other inputs (report/identity.h), and why ("" when none).
  int runs_rerun = 0;
  std::string rerun_message;
};

// A tune file (docs/tune.md, "Tune files"): a JSON object with an
// "experiment" key, its paths relative to the file. nullopt when `file` is
// no such object (an experiment, or unreadable: LoadExperiment says why);
// InputError(file, JSON path, ...) for a bad key or value.
std::optional<TuneOptions> ReadTuneFile(const std::string& file);

// `file_options` with every option named in `given` (a flag's name:
// "--objective", "--param", ...) taken from `flags`: flags override the
// file, a repeatable flag its whole list.
TuneOptions OverlayTuneFlags(TuneOptions file_options, const TuneOptions& flags,
                             const std::set<std::string>& given);

// Validates everything (InputError), then optimises and writes
// DIR/runs/<id>/{result,timing}.json, DIR/history.{json,csv}, DIR/best.json.
// Throws std::runtime_error when files cannot be written.
TuneOutcome RunTune(const TuneOptions& o);

// The printed summary of an outcome (several lines).
std::string TuneSummary(const TuneOutcome& outcome, const std::string& out_dir);

}  // namespace ortholab
