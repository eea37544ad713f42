// The commands behind the CLI. Each returns a process exit code (core/error.h)
// and throws InputError for bad input.
#pragma once

#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "render/render.h"
#include "sweep/evaluate.h"
#include "sweep/fit.h"
#include "sweep/tune.h"

namespace ortholab {

// Loads each controller plugin (--plugin PATH, relative to the current
// folder) before a command runs; InputError for a bad one.
void LoadPlugins(const std::vector<std::string>& paths);

struct RunOptions {
  std::string experiment;
  std::string out_dir = "results";
  std::vector<std::string> sets;
  bool trace = false;
  bool quiet = false;
  bool print_spec = false;     // print the resolved spec as JSON, do not run
  IsolationOptions isolation;  // --run-timeout, --run-memory, --retry-failed
};
int CommandRun(const RunOptions& o);

struct MetricsOptions {
  std::string trace;
  std::string signal;
  std::string reference;
  std::string time_column = "t";
  std::optional<double> t0_s, t1_s, band, steady_window_s, baseline, scale;
  std::vector<double> weights;
};
int CommandMetrics(const MetricsOptions& o);

struct TableOptions {
  std::vector<std::string> dirs;
  std::string format = "md";
  std::vector<std::string> metrics;
  std::vector<std::string> results;            // paper mode only
  std::string rows, cols, aggregate = "mean";  // pivot mode (a sweep's summary)
  bool all_variants = false, higher_is_better = false;
  bool timing = false;  // add timing.json's columns (runs table only)
  // Paper mode: the verdicts' "summary" or every row ("full"); "" = summary.
  std::string verdicts;
};
int CommandTable(const TableOptions& o);

struct CheckOptions {
  std::string thresholds;
  std::vector<std::string> dirs;
};
int CommandCheck(const CheckOptions& o);

struct SweepCommandOptions {
  std::string experiment;
  std::string out_dir = "results/sweep";
  int jobs = 0;
  std::vector<std::string> grid, zip, sets;
  std::string shard;  // "K/N"
  bool trace = false;
  std::string layout = "store";  // or "folders" (SweepOptions::layout_folders)
  std::string summaries = "auto";  // auto, always, never (SummaryPolicy)
  bool quiet = false;
  bool force = false;  // replace another sweep's plan in out_dir
  // --slurm: write DIR/slurm/{array,merge}.sbatch instead of running.
  bool slurm = false;
  bool submit = false;  // also sbatch them (the merge after the array)
  std::string partition, time;
  std::optional<int> shards, max_parallel;
  IsolationOptions isolation;  // --run-timeout, --run-memory, --retry-failed
};
int CommandSweep(const SweepCommandOptions& o);

struct TuneCommandOptions {
  // `tune.experiment` may be a tune file (ReadTuneFile); the flags in
  // `given` override its keys.
  TuneOptions tune;  // progress is !quiet
  std::set<std::string> given;
  bool quiet = false;
};
int CommandTune(const TuneCommandOptions& o);

// `tune --pareto OBJ1,OBJ2 --points K` (docs/robust.md, "Trade-off fronts";
// src/app/pareto_command.cc): the tune's options drive the front's tunes.
struct ParetoFlags {
  std::string pareto;  // empty: a plain tune
  int points = 5;
};
int CommandPareto(const TuneCommandOptions& o, const ParetoFlags& front);

// `ortholab summary DIR [--out DIR2]`: the sweep's summary.csv and
// summary.json from its store (docs/sweep.md, "Summaries at scale").
struct SummaryOptions {
  std::string dir, out_dir;  // out_dir "": DIR
};
int CommandSummary(const SummaryOptions& o);

struct MergeOptions {
  std::vector<std::string> inputs;
  std::string out_dir;
  std::string summaries = "auto";  // auto, always, never (SummaryPolicy)
};
int CommandMerge(const MergeOptions& o);

struct BenchOptions {
  std::string experiment = "experiments/spring_1dof_impedance.json";
  int repeats = 5;
  double duration_s = 20.0;  // simulated seconds per repetition
};
int CommandBenchLoop(const BenchOptions& o);

struct BenchRunOptions {
  std::string experiment = "experiments/spring_1dof_impedance.json";
  double duration_s = 200.0;  // simulated seconds of each run
  int repeats = 3;            // each child this often; the best counts
  int memory_factor = 10;     // also a run factor x longer; 1 = skip
};
int CommandBenchRun(const BenchRunOptions& o);

struct BenchSweepOptions {
  std::string experiment = "experiments/spring_1dof_t1_adaptive.json";
  int variants = 1000;
  // Swept axis as PATH=LO:HI; the variant count is appended as its steps.
  std::string axis = "controller.kd=400:1600";
  int memory_factor =
      10;  // also run variants * factor for the memory figure; 1 = skip
  int repeats = 1;        // each sweep this often, alternated; the best counts
  std::string baseline;   // another ortholab binary whose --jobs 2 is timed too
  double duration_s = 0;  // each variant's duration (--set duration=); 0: own
  // Also time a shard of a 10^6-variant plan: AXIS x SHARD_AXIS, 1000
  // values each, --shard 0/100000 (10 variants).
  bool shard_start = false;
  std::string shard_axis = "controller.bd=50:150";
  // > 0: also kill -9 a --jobs 2 sweep at a random moment in [kill_s,
  // 1.5 kill_s), resume it, and compare its summaries with the
  // uninterrupted sweep's (--kill).
  double kill_s = 0;
};
int CommandBenchSweep(const BenchSweepOptions& o);

struct BenchMpcOptions {
  // Paper B's problem (2 joints) and the same with all 7 joints ("" skips).
  std::string experiment = "experiments/paper_b/tracking_mpc.json";
  std::string experiment_all = "experiments/paper_b/tracking_mpc_7dof.json";
  int steps = 500;          // closed-loop steps whose QPs are captured
  int repeats = 3;          // passes over the captured QPs (best time counts)
  int alglib_samples = 20;  // QPs also solved by ALGLIB (it is slow)
  double closed_loop_duration_s = 0;  // 0: the experiment's own duration
  bool per_qp = false;  // each QP's time, iterations and rounds as well
};
int CommandBenchMpc(const BenchMpcOptions& o);

struct BenchLinOptions {
  // Paper B's MPC (2 joints) and the 7-joint one ("" skips).
  std::string experiment = "experiments/paper_b/tracking_mpc.json";
  std::string experiment_all = "experiments/paper_b/tracking_mpc_7dof.json";
  double duration_s = 1.0;  // simulated seconds of the loop states come from
  int samples = 50;         // states, evenly spaced over the run
  int repeats = 20;         // calls per state (the best counts)
};
int CommandBenchLin(const BenchLinOptions& o);

struct ControllersOptions {
  std::string type;  // empty: every registered type
  bool json = false;
  bool check = false;  // run the controller contract (exit 1 on a failure)
};
// Lists the controllers, documents one type's fields, or runs the contract
// test on its example (docs/extending.md).
int CommandControllers(const ControllersOptions& o);

struct InspectOptions {
  std::string model;       // MJCF file
  std::string controller;  // type to check the model against ("" none)
  std::string config;      // controller spec: a JSON file or JSON text
  bool json = false;
  // Writes a runnable starting spec there (StartingSpec) when the
  // controller fits.
  std::string write_spec;
};
// Describes a model and, with a controller, what it lacks for it; exit 1
// when the controller does not fit (docs/inspect.md).
int CommandInspect(const InspectOptions& o);

struct SchemaOptions {
  std::string kind;  // spec, sweep, thresholds, claims, result, summary
  std::string out;   // a folder: write KIND.schema.json there (every kind)
};
// Prints the JSON Schema of `kind`, or writes them into `out`
// (app/schemas.h; docs/spec.md "Schemas").
int CommandSchema(const SchemaOptions& o);

struct RenderCommandOptions {
  std::string experiment;
  std::vector<std::string> sets;
  RenderOptions render;  // --out or --frames, size, camera
};
// Runs the experiment and renders it headless (docs/render.md).
int CommandRender(const RenderCommandOptions& o);

struct ReportCommandOptions {
  std::string results_dir;
  std::string out;
  std::string format;  // html or md; empty: from the --out extension
  std::vector<std::string> papers;
  std::vector<std::string> tunes;
  bool no_plots = false;
};
// One HTML or Markdown page over a results folder (docs/report.md).
int CommandReport(const ReportCommandOptions& o);

struct LinearizeOptions {
  std::string experiment;
  double t_s = 0.0;  // linearise at the first step whose state has time >= t
  // Empty: the controller's `joints`, else every hinge/slide with a motor.
  std::vector<std::string> joints;
  std::string site;               // empty: "ee" when the model has it
  std::vector<std::string> axes;  // x, y, z; empty: x,y when there is a site
  double k_s = 1e-4;
  std::string scheme = "central";  // central | forward (DifferenceScheme)
  std::vector<std::string> sets;
};
// Runs the experiment to t and prints the Stirling linear model of the step
// there as JSON (docs/linearize.md).
int RunLinearize(const LinearizeOptions& o);

// `ortholab fit CLAIMS.json` (docs/robust.md, "Fitting a set-up to a
// table"; src/app/fit_command.cc).
struct FitCommandOptions {
  std::string claims_file;
  std::vector<std::string> holdouts;  // claim ids reported, never fitted
  FitOptions fit;                     // params, loss, algorithm, budget, out
  bool quiet = false;
};
// The fit's targets from the claims file: every claim with a number, under
// each protocol, its residual the verdicts' (papers/verdict.h ClaimResidual);
// each experiment found by its spec name under the claims file's folder.
// InputError (file, JSON path or flag) for an unknown --holdout id, a
// missing or ambiguous experiment.
FitOptions FitOptionsFromClaims(const FitCommandOptions& o);
int CommandFit(const FitCommandOptions& o);

// `ortholab query DIR [DIR...] "SQL"` (docs/sweep.md, "Querying a sweep";
// src/app/query_command.cc): read-only SQL over the sweep's results stores.
struct QueryOptions {
  std::vector<std::string> args;  // the folders, then the SQL
  std::string format = "md";      // md, csv, json
};
int CommandQuery(const QueryOptions& o);

}  // namespace ortholab
