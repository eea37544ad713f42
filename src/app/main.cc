// ortholab: batch experiments on compliant force control in MuJoCo.
// The only place that includes CLI11; every command is a function of
// commands.h so it can be tested without a shell.

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "app/commands.h"
#include "core/error.h"
#include "core/paths.h"
#include "ortholab_version.h"
#include "plant/plant.h"

int main(int argc, char** argv) {
  using namespace ortholab;
  SilenceMujocoWarnings();
  CLI::App app{
      "ortholab: batch experiments on compliant force control in MuJoCo"};
  app.set_version_flag("--version", std::string(ORTHOLAB_VERSION) + " (" +
                                        ORTHOLAB_GIT_COMMIT + ")");
  app.require_subcommand(1);

  RunOptions run;
  auto* run_cmd = app.add_subcommand("run", "run one experiment");
  run_cmd->add_option("experiment", run.experiment, "experiment JSON")
      ->required();
  run_cmd->add_option("--out", run.out_dir, "output folder (default: results)");
  run_cmd
      ->add_option("--set", run.sets,
                   "override a spec field: PATH=VALUE (repeatable)")
      ->allow_extra_args(
          false);  // one value per --set; the spec stays positional
  run_cmd->add_flag("--trace", run.trace, "also write trace.csv");
  run_cmd->add_flag("--quiet", run.quiet, "print nothing on success");
  run_cmd->add_flag("--print-spec", run.print_spec,
                    "print the resolved spec (--set applied) as JSON; do not "
                    "run");

  MetricsOptions met;
  auto* met_cmd =
      app.add_subcommand("metrics", "score a column of any trace CSV");
  met_cmd
      ->add_option("trace", met.trace, "trace CSV (header row, numeric cells)")
      ->required();
  met_cmd->add_option("--signal", met.signal, "column scored")->required();
  met_cmd
      ->add_option("--reference", met.reference, "reference column or constant")
      ->required();
  met_cmd->add_option("--time", met.time_column, "time column (default t)");
  met_cmd->add_option("--t0", met.t0_s, "window start, s");
  met_cmd->add_option("--t1", met.t1_s, "window end, s");
  met_cmd->add_option("--band", met.band,
                      "settling band, fraction of the scale (default 0.02)");
  met_cmd
      ->add_option("--weights", met.weights,
                   "AH weights a,b,c (default 0.3,0.5,0.2)")
      ->delimiter(',')
      ->expected(3);
  met_cmd->add_option("--steady-window", met.steady_window_s,
                      "steady-error window, s");
  met_cmd->add_option("--baseline", met.baseline,
                      "rest value of the signal (default 0)");
  met_cmd->add_option("--scale", met.scale, "size of the reference move");

  BenchOptions bench;
  auto* bench_cmd =
      app.add_subcommand("bench", "performance measurements (JSON on stdout)");
  auto* bench_loop =
      bench_cmd->add_subcommand("loop", "run loop vs a bare mj_step loop");
  bench_cmd->require_subcommand(1);
  bench_loop->add_option(
      "--experiment", bench.experiment,
      "experiment JSON (default experiments/spring_1dof_impedance.json)");
  bench_loop->add_option("--repeats", bench.repeats,
                         "repetitions; the best of each is kept");
  bench_loop->add_option("--duration", bench.duration_s,
                         "simulated seconds per repetition (default 20)");

  TableOptions table;
  auto* table_cmd = app.add_subcommand(
      "table",
      "comparison table of the results in folders, or a paper's tables "
      "(a folder of experiments with a paper_tables.json)");
  table_cmd
      ->add_option(
          "dirs", table.dirs,
          "results folders (searched recursively), or one experiments folder "
          "holding paper_tables.json")
      ->required();
  table_cmd
      ->add_option(
          "--results", table.results,
          "paper mode: take results from these folders instead of running")
      ->allow_extra_args(false);
  table_cmd->add_option("--format", table.format,
                        "md, csv or latex (default md)");
  table_cmd
      ->add_option("--metric", table.metrics,
                   "metric key, repeatable (default: the six standard metrics)")
      ->allow_extra_args(false);

  SweepCommandOptions sweep;
  auto* sweep_cmd = app.add_subcommand(
      "sweep",
      "run every variant of a sweep (parallel, resumable, deterministic)");
  sweep_cmd
      ->add_option("experiment", sweep.experiment,
                   "experiment with a `sweep` object, or a sweep file")
      ->required();
  sweep_cmd->add_option("--out", sweep.out_dir,
                        "output folder (default results/sweep)");
  // More threads than this is a typo, not a machine.
  constexpr int kMaxJobs = 1024;
  sweep_cmd
      ->add_option(
          "--jobs", sweep.jobs,
          "threads, 1.." + std::to_string(kMaxJobs) + " (default: every core)")
      ->check(CLI::Range(1, kMaxJobs));
  sweep_cmd
      ->add_option("--grid", sweep.grid,
                   "axis PATH=A:B:N, PATH=A:B:N:log or PATH=v1,v2 (repeatable)")
      ->allow_extra_args(false);
  sweep_cmd
      ->add_option("--zip", sweep.zip, "paired axis, same forms (repeatable)")
      ->allow_extra_args(false);
  sweep_cmd->add_option("--set", sweep.sets, "fix PATH=VALUE for every variant")
      ->allow_extra_args(false);
  sweep_cmd->add_option("--shard", sweep.shard,
                        "run variants i with i % N == K (K/N)");
  sweep_cmd->add_flag("--trace", sweep.trace, "write each variant's trace.csv");
  sweep_cmd->add_flag("--quiet", sweep.quiet, "no progress on stderr");
  sweep_cmd->add_flag("--force", sweep.force,
                      "replace another sweep's plan and summary in --out "
                      "(without it, a different sweep there is refused)");
  sweep_cmd->add_flag("--slurm", sweep.slurm,
                      "write DIR/slurm/{array,merge}.sbatch instead of running "
                      "(docs/cluster.md)");
  sweep_cmd->add_option("--partition", sweep.partition,
                        "with --slurm: Slurm partition");
  sweep_cmd->add_option("--time", sweep.time,
                        "with --slurm: time limit per task (e.g. 1:00:00)");
  sweep_cmd->add_option(
      "--shards", sweep.shards,
      "with --slurm: array tasks (default min(variants, 64))");
  sweep_cmd->add_option("--max-parallel", sweep.max_parallel,
                        "with --slurm: at most K array tasks at once (%K)");
  sweep_cmd->add_flag(
      "--submit", sweep.submit,
      "with --slurm: sbatch the array, then the merge after it");

  TuneCommandOptions tune;
  auto* tune_cmd = app.add_subcommand(
      "tune", "optimise numeric spec fields against a metric (NLopt)");
  tune_cmd->add_option("experiment", tune.experiment, "experiment JSON")
      ->required();
  tune_cmd
      ->add_option("--param", tune.params,
                   "tuned field PATH=LO:HI or PATH=LO:HI:log (repeatable)")
      ->allow_extra_args(false)
      ->required();
  tune_cmd->add_option("--objective", tune.objective,
                       "metric key or weighted sum, e.g. 0.5*ah+2*rms_error "
                       "(default ah)");
  tune_cmd
      ->add_option("--scenario", tune.scenarios,
                   "another experiment the objective is measured on "
                   "(repeatable)")
      ->allow_extra_args(false);
  tune_cmd->add_option("--aggregate", tune.aggregate,
                       "mean or max over the scenarios (default mean)");
  tune_cmd->add_option("--algorithm", tune.algorithm,
                       "bobyqa, neldermead, cobyla, sbplx, direct, crs2 or "
                       "isres (default bobyqa)");
  tune_cmd->add_option("--max-evals", tune.max_evals,
                       "evaluations in all, the start included (default 50)");
  tune_cmd->add_option("--seed", tune.seed, "random seed (default 1)");
  tune_cmd
      ->add_option("--set", tune.sets,
                   "fix PATH=VALUE in every scenario (repeatable)")
      ->allow_extra_args(false);
  tune_cmd->add_option("--out", tune.out_dir,
                       "output folder (default results/tune)");
  tune_cmd->add_flag("--quiet", tune.quiet, "no progress on stderr");

  MergeOptions merge;
  auto* merge_cmd =
      app.add_subcommand("merge", "combine shard folders into one summary");
  merge_cmd->add_option("inputs", merge.inputs, "shard output folders")
      ->required();
  merge_cmd->add_option("--out", merge.out_dir, "merged folder")->required();

  table_cmd->add_option("--rows", table.rows,
                        "pivot a sweep: swept path (or status) for the rows");
  table_cmd->add_option("--cols", table.cols,
                        "pivot: second swept path for the columns");
  table_cmd->add_option("--agg", table.aggregate,
                        "pivot: mean, min, max or ci95 (mean ± 95 % "
                        "t-interval) of the variants in a cell (default mean)");
  table_cmd->add_flag("--all", table.all_variants,
                      "pivot: aggregate every variant, not only status ok");
  table_cmd->add_flag("--higher-is-better", table.higher_is_better,
                      "pivot: mark the largest cell instead of the smallest");

  CheckOptions check;
  auto* check_cmd = app.add_subcommand(
      "check", "check results against thresholds; exit 1 if any fails");
  check_cmd->add_option("thresholds", check.thresholds, "thresholds JSON")
      ->required();
  check_cmd->add_option("dirs", check.dirs, "results folders")->required();

  BenchSweepOptions bench_sweep;
  auto* bench_sweep_cmd = bench_cmd->add_subcommand(
      "sweep", "sweep with --jobs 1 vs 2, and memory vs variants");
  bench_sweep_cmd->add_option(
      "--experiment", bench_sweep.experiment,
      "experiment (default experiments/spring_1dof_t1_adaptive.json)");
  bench_sweep_cmd->add_option("--variants", bench_sweep.variants,
                              "variants (default 1000)");
  bench_sweep_cmd->add_option(
      "--memory-factor", bench_sweep.memory_factor,
      "also run variants x factor for peak memory (default 10; 1 skips)");

  BenchMpcOptions bench_mpc;
  auto* bench_mpc_cmd = bench_cmd->add_subcommand(
      "mpc", "MPC QP solves (ours vs ALGLIB) and closed-loop real-time factor");
  bench_mpc_cmd->add_option("--experiment", bench_mpc.experiment,
                            "2-joint MPC experiment (default "
                            "experiments/paper_b/tracking_mpc.json)");
  bench_mpc_cmd->add_option("--experiment-all", bench_mpc.experiment_all,
                            "7-joint MPC experiment (\"\" skips)");
  bench_mpc_cmd->add_option("--steps", bench_mpc.steps,
                            "closed-loop steps whose QPs are timed (500)");
  bench_mpc_cmd->add_option("--repeats", bench_mpc.repeats,
                            "passes over the QPs, best time counts (3)");
  bench_mpc_cmd->add_option("--alglib-samples", bench_mpc.alglib_samples,
                            "QPs also solved by ALGLIB (20)");
  bench_mpc_cmd->add_option("--closed-loop-duration",
                            bench_mpc.closed_loop_duration_s,
                            "simulated s of the closed-loop run (default: "
                            "the experiment's)");

  RenderCommandOptions render;
  auto* render_cmd = app.add_subcommand(
      "render", "run an experiment and render it headless (OSMesa) to a video");
  render_cmd->add_option("experiment", render.experiment, "experiment JSON")
      ->required();
  render_cmd->add_option("--out", render.out, "video file (ffmpeg, H.264)");
  render_cmd->add_option("--frames", render.frames_dir,
                         "write PNG frames DIR/frame_00000.png ... instead");
  render_cmd->add_option("--fps", render.fps, "frames per second (default 30)");
  render_cmd->add_option("--width", render.width, "pixels (default 640)");
  render_cmd->add_option("--height", render.height, "pixels (default 480)");
  render_cmd->add_option("--camera", render.camera,
                         "named camera of the model (default: free camera)");
  render_cmd
      ->add_option("--set", render.sets,
                   "override a spec field: PATH=VALUE (repeatable)")
      ->allow_extra_args(false);

  ReportCommandOptions report;
  auto* report_cmd = app.add_subcommand(
      "report",
      "one HTML or Markdown page over a results folder: tables, specs, "
      "figures");
  report_cmd->add_option("results_dir", report.results_dir, "results folder")
      ->required();
  report_cmd->add_option("--out", report.out, "page file, e.g. report.html")
      ->required();
  report_cmd->add_option("--format", report.format,
                         "html or md (default: from --out, else html)");
  report_cmd
      ->add_option("--paper", report.papers,
                   "experiments folder with paper_tables.json (repeatable)")
      ->allow_extra_args(false);
  report_cmd
      ->add_option("--tune", report.tunes,
                   "folder of `ortholab tune` outputs (best.json) to tabulate")
      ->allow_extra_args(false);
  report_cmd->add_flag("--no-plots", report.no_plots,
                       "no force-tracking figures");

  ControllersOptions ctl;
  auto* list_cmd = app.add_subcommand(
      "controllers",
      "list the registered controllers, document one type's fields, or run "
      "the controller contract on its example");
  list_cmd->add_option("type", ctl.type,
                       "a controller type: print its fields (default, unit, "
                       "range, doc)");
  list_cmd->add_flag("--json", ctl.json, "print JSON instead of text");
  list_cmd->add_flag("--check", ctl.check,
                     "run the contract test on the type's example model "
                     "(every type without TYPE); exit 1 when a check fails");

  InspectOptions insp;
  auto* inspect_cmd = app.add_subcommand(
      "inspect",
      "describe a model (joints, actuators, sensors) and what a controller "
      "needs from it that is missing (docs/inspect.md)");
  inspect_cmd->add_option("model", insp.model, "MJCF file")->required();
  inspect_cmd->add_option("--controller", insp.controller,
                          "controller type to check the model against");
  inspect_cmd->add_option("--config", insp.config,
                          "the controller spec: a JSON file or JSON text "
                          "(default: the type's defaults)");
  inspect_cmd->add_flag("--json", insp.json, "print JSON instead of text");

  LinearizeOptions lin;
  auto* lin_cmd = app.add_subcommand(
      "linearize",
      "run an experiment to time t and print the Stirling linear model "
      "xi+ = A xi + B tau + w, P = C xi + w_o there (JSON, docs/linearize.md)");
  lin_cmd->add_option("experiment", lin.experiment, "experiment JSON")
      ->required();
  lin_cmd->add_option("--t", lin.t_s, "time, s (first step at or after it)")
      ->required();
  lin_cmd
      ->add_option("--joints", lin.joints,
                   "joints j2,j5 (default: the controller's `joints`, else "
                   "every hinge/slide joint with a motor)")
      ->delimiter(',')
      ->allow_extra_args(false);
  lin_cmd->add_option("--site", lin.site, "output site (default ee)");
  lin_cmd
      ->add_option("--axes", lin.axes, "output axes of the site (default x,y)")
      ->delimiter(',')
      ->allow_extra_args(false);
  lin_cmd->add_option("--k-s", lin.k_s,
                      "central-difference step k_s (default 1e-4)");
  lin_cmd
      ->add_option("--set", lin.sets,
                   "override a spec field: PATH=VALUE (repeatable)")
      ->allow_extra_args(false);

  // Controller plugins, loaded before the command runs.
  std::vector<std::string> plugins;
  for (CLI::App* cmd : {run_cmd, sweep_cmd, tune_cmd, render_cmd, table_cmd,
                        report_cmd, list_cmd, inspect_cmd, lin_cmd}) {
    cmd->add_option("--plugin", plugins,
                    "load a controller plugin (a shared library; "
                    "repeatable; relative to the current folder)")
        ->allow_extra_args(false);
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "ortholab: %s (see --help)\n", e.what());
    return kExitBadInput;
  }

  try {
    LoadPlugins(plugins);
    if (run_cmd->parsed()) return CommandRun(run);
    if (met_cmd->parsed()) return CommandMetrics(met);
    // The default experiments are shipped ones: found in the data folder
    // when the current folder has no experiments/ of its own.
    auto shipped = [](std::string* path) {
      if (path->empty()) return;
      std::string found = ResolveSpecPath(*path, ".");
      if (!found.empty()) *path = found;
    };
    shipped(&bench.experiment);
    shipped(&bench_sweep.experiment);
    shipped(&bench_mpc.experiment);
    shipped(&bench_mpc.experiment_all);
    if (bench_loop->parsed()) return CommandBenchLoop(bench);
    if (bench_sweep_cmd->parsed()) return CommandBenchSweep(bench_sweep);
    if (bench_mpc_cmd->parsed()) return CommandBenchMpc(bench_mpc);
    if (list_cmd->parsed()) return CommandControllers(ctl);
    if (inspect_cmd->parsed()) return CommandInspect(insp);
    if (table_cmd->parsed()) return CommandTable(table);
    if (check_cmd->parsed()) return CommandCheck(check);
    if (sweep_cmd->parsed()) return CommandSweep(sweep);
    if (merge_cmd->parsed()) return CommandMerge(merge);
    if (tune_cmd->parsed()) return CommandTune(tune);
    if (render_cmd->parsed()) return CommandRender(render);
    if (report_cmd->parsed()) return CommandReport(report);
    if (lin_cmd->parsed()) return RunLinearize(lin);
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ortholab: %s\n", e.what());
    return kExitInternal;
  }
  return kExitInternal;
}
