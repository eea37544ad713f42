// Tuning: numerical optimisation (NLopt) of numeric spec fields against a
// metric objective, over one or more scenarios. Every evaluation is a normal
// run cached by the id of its resolved spec (as sweeps are), so a rerun of
// the same tune resumes and retraces its path without simulating again; a
// cached run is reused only while its identity (report/identity.h) holds.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/json_reader.h"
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

// One weighted term of the objective.
struct ObjectiveTerm {
  double weight = 1.0;
  std::string key;  // dotted metric key (report/results_dir.h)
};

// "ah", "0.5*ah+2*windows.after_change.steady_error": `w*key` or `key` terms
// joined by '+'. InputError("--objective", text, ...) when malformed.
std::vector<ObjectiveTerm> ParseObjective(const std::string& text);

struct TuneOptions {
  std::string experiment;
  std::vector<std::string> params;  // "PATH=LO:HI[:log]"
  std::string objective = "ah";
  std::vector<std::string> scenarios;  // more experiment files
  std::string aggregate = "mean";      // mean | max over scenarios
  std::string algorithm = "bobyqa";
  int max_evals = 50;  // evaluations in all, the start point included
  uint64_t seed = 1;
  std::vector<std::string> sets;  // PATH=VALUE, applied to every scenario
  std::string out_dir = "results/tune";
  bool progress = false;       // one line per evaluation on stderr
  IsolationOptions isolation;  // each run in one worker process
  // Called after each evaluation with its index (0: the start point), the
  // evaluation budget, its objective and the best so far; from the calling
  // thread (the Python package's progress callback).
  std::function<void(int index, int max_evals, double objective, double best)>
      on_evaluation;
};

struct TuneOutcome {
  Json best;            // the content of best.json
  int evaluations = 0;  // objective evaluations
  int runs_executed = 0;
  int runs_reused = 0;  // complete results found on disk
  // Of runs_executed: runs whose complete result was there but built from
  // other inputs (report/identity.h), and why ("" when none).
  int runs_rerun = 0;
  std::string rerun_message;
};

// Validates everything (InputError), then optimises and writes
// DIR/runs/<id>/{result,timing}.json, DIR/history.{json,csv}, DIR/best.json.
// Throws std::runtime_error when files cannot be written.
TuneOutcome RunTune(const TuneOptions& o);

// The printed summary of an outcome (several lines).
std::string TuneSummary(const TuneOutcome& outcome, const std::string& out_dir);

}  // namespace ortholab
