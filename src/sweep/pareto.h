// Trade-off fronts of two objectives by epsilon-constraint (`tune --pareto
// OBJ1,OBJ2 --points K`, docs/robust.md "Trade-off fronts"): minimise each
// objective alone for the range of OBJ2, then OBJ1 with OBJ2 bounded at K
// levels inside it, each level a tune warm-started from its neighbour's best
// point, all sharing one run cache. The level placement, the dominance
// filter and the writers are pure functions of the points.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "sweep/tune.h"

namespace ortholab {

// One tune's best point on the front.
struct ParetoPoint {
  std::string tune;  // its subfolder ("min_obj1", "min_obj2", "level_1", ...)
  std::map<std::string, double> params;
  double obj1 = 0.0, obj2 = 0.0;
  std::optional<double> epsilon;  // the bound on OBJ2; none for the two ends
  // Met every --constraint of the user (the epsilon bound aside).
  bool meets_constraints = true;
  // Met its epsilon bound too.
  bool feasible = true;
  // Some other point that meets the user's constraints is no worse in both
  // objectives and better in one (MarkDominated).
  bool dominated = false;
  Json metrics = Json::object();  // the best point's metrics
};

// "OBJ1,OBJ2": two objective expressions split at the one top-level comma
// (a comma inside parentheses, e.g. none today, is kept). InputError at
// --pareto when there are not exactly two non-empty ones or they are equal.
std::vector<std::string> ParsePareto(const std::string& text);

// The K epsilon levels strictly between the two ends of OBJ2's range, from
// `hi` (OBJ2 at OBJ1's minimum, the loose end) down to `lo` (OBJ2's own
// minimum): eps_k = hi - (hi - lo) k / (K + 1), k = 1..K. Empty when
// hi <= lo (the objectives do not conflict: one point is the front).
std::vector<double> EpsilonLevels(double lo, double hi, int points);

// Sets `dominated` of every point: dominated by another point that meets the
// user's constraints, not worse in both objectives and better in one. Equal
// points do not dominate each other.
void MarkDominated(std::vector<ParetoPoint>& points);

// pareto.json: {"objectives": [OBJ1, OBJ2], "points": [{"tune", "params",
// "objectives": [v1, v2], "epsilon" (null at the ends), "feasible",
// "dominated", "metrics"}]}, in the order given.
Json ParetoJson(const std::vector<std::string>& objectives,
                const std::vector<ParetoPoint>& points);

// pareto.csv: tune,<OBJ1>,<OBJ2>,epsilon,<param paths...>,feasible,dominated;
// one row per point, params in the order of the first point's map.
std::string ParetoCsv(const std::vector<std::string>& objectives,
                      const std::vector<ParetoPoint>& points);

struct ParetoOptions {
  // The tunes' common options: params, constraints, aggregate, scenarios,
  // algorithm, max_evals (per tune), seed; out_dir is DIR.
  TuneOptions tune;
  std::string pareto;  // "OBJ1,OBJ2"
  int points = 5;      // epsilon levels
};

struct ParetoOutcome {
  Json pareto;  // the content of pareto.json
  std::vector<ParetoPoint> points;
  int tunes = 0;
  int evaluations = 0, runs_executed = 0, runs_reused = 0;
};

// Runs the 2 + K tunes into DIR/<tune>/ (their runs in DIR/runs, each
// DIR/<tune>/runs a link to it) and writes DIR/pareto.json and
// DIR/pareto.csv. InputError for bad --pareto / --points or any tune's bad
// input; std::runtime_error when files cannot be written.
ParetoOutcome RunPareto(const ParetoOptions& o);

// The printed summary: one line per point.
std::string ParetoSummary(const ParetoOutcome& outcome,
                          const std::string& out_dir);

}  // namespace ortholab
