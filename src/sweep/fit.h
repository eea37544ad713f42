// Fitting a set-up to a paper's table (`ortholab fit`, docs/robust.md
// "Fitting a set-up to a table"): an NLopt search, as `tune`'s, over named
// spec fields of every experiment the claims name, minimising the sum of
// squares of the fitted claims' residuals (our value's distance from the
// paper's, in tolerance units). Every evaluation runs each experiment as tune
// does (by a worker into DIR/runs/<id>, reused while complete and of the
// same identity), so a rerun resumes without simulating. The residual rule is
// the caller's (the verdicts' own: papers/verdict.h ClaimResidual): this
// layer does not read claims.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "sweep/evaluate.h"

namespace ortholab {

// One claim under one protocol.
struct FitTarget {
  std::string id, protocol, experiment, metric;  // experiment: a spec name
  std::string compare;                           // shown in fit.json
  double paper = 0.0, tolerance = 0.0;           // shown in fit.json
  // Our value's distance from the paper's, in tolerance units (<= 1:
  // within tolerance).
  std::function<double(double ours)> residual;
  bool holdout = false;  // reported, never in the objective
};

struct FitOptions {
  std::vector<FitTarget> targets;
  // Spec name -> experiment file, for every experiment a target names.
  std::map<std::string, std::string> experiments;
  std::vector<std::string> params;  // "PATH=LO:HI[:log]" (tune's form)
  // Of the fitted residuals: squares (least squares, smooth for the local
  // quadratic models) or sum.
  std::string loss = "squares";
  std::string algorithm = "bobyqa";  // bobyqa | neldermead | sbplx | cobyla
  int max_evals = 60;                // the start point included
  uint64_t seed = 1;
  std::vector<std::string> sets;  // PATH=VALUE, applied to every experiment
  std::string out_dir = "results/fit";
  bool progress = false;  // one line per evaluation on stderr
  IsolationOptions isolation;
  // Worker processes for one evaluation's experiments (--jobs); fit.json is
  // the same for any count.
  int jobs = 1;
  // --layout folders: also DIR/runs/<id>/ per run (tune's option).
  bool layout_folders = false;
  std::map<std::string, double> start;  // start value by param path
  std::string claims_file;              // recorded in fit.json
  // Claims left out, each with why (relations to another run): fit.json.
  std::vector<std::pair<std::string, std::string>> skipped;
};

struct FitOutcome {
  Json fit;  // the content of fit.json
  int evaluations = 0;
  int runs_executed = 0;
  int runs_reused = 0;
};

// The residual of a target whose run failed or whose metric is null.
inline constexpr double kFitPenalty = 1e6;

// Validates (InputError), fits and writes DIR/runs/ (its store, and with
// layout_folders a folder per run), DIR/history.json
// and DIR/fit.json. Throws std::runtime_error when files cannot be written.
FitOutcome RunFit(const FitOptions& o);

// The printed summary: best set-up, each claim's residual, held-out
// residuals, claims no point brought within tolerance.
std::string FitSummary(const FitOutcome& outcome, const std::string& out_dir);

}  // namespace ortholab
