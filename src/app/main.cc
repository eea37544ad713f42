// ortholab: batch experiments on compliant force control in MuJoCo.
// The only place that includes CLI11. Each subcommand is one Add* function
// that registers its options into its own options struct and names the
// command of commands.h that runs it, so every command can be tested
// without a shell.

#include <sys/mman.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "app/commands.h"
#include "app/schemas.h"
#include "controllers/plugins.h"
#include "core/error.h"
#include "core/paths.h"
#include "ortholab_version.h"
#include "plant/plant.h"

namespace ortholab {
namespace {

// More workers than this is a typo, not a machine.
constexpr int kMaxJobs = 1024;

// MuJoCo's allocations, 64-byte aligned as its own allocator makes them.
// Those of at least kHugeBytes (spring_1dof's mjData: a 3 MB buffer that
// mj_resetData clears and a 10 MB stack) are mappings of their own marked
// for transparent huge pages: in 4 KiB pages, clearing them costs
// thousands of page faults, a large part of a short run. Each block starts with
// a header of kHeaderBytes recording how it was made. A mapping's first
// kSmallPage (the header and the block's first 4032 bytes) lies below its
// first huge page and is not marked: a stack a small model barely uses
// (spring_1dof's: 192 bytes of 10 MB) costs one 4 KiB fault instead of a
// 2 MiB page cleared.
constexpr size_t kHeaderBytes = 64;
constexpr size_t kHugeBytes = size_t{2} << 20;
constexpr size_t kHugePage = size_t{2} << 20;
constexpr size_t kSmallPage = size_t{4} << 10;
struct BlockHeader {
  size_t mapped_bytes;  // 0: from aligned_alloc
};

// `total` bytes (>= kHugeBytes) in a mapping that starts kSmallPage below a
// huge-page boundary; *mapped its length.
void* MapLarge(size_t total, size_t* mapped) {
  const size_t length =
      kSmallPage + ((total - kSmallPage + kHugePage - 1) & ~(kHugePage - 1));
  // Room to place it, then the rest unmapped.
  const size_t room = length + kHugePage;
  void* raw = mmap(nullptr, room, PROT_READ | PROT_WRITE,
                   MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED) return nullptr;
  const uintptr_t start = reinterpret_cast<uintptr_t>(raw);
  const uintptr_t boundary =
      (start + kSmallPage + kHugePage - 1) & ~uintptr_t{kHugePage - 1};
  const uintptr_t base = boundary - kSmallPage;
  if (base > start) munmap(raw, base - start);
  if (start + room > base + length)
    munmap(reinterpret_cast<void*>(base + length),
           start + room - base - length);
  // Advice: without THP, a no-op.
  madvise(reinterpret_cast<void*>(boundary), length - kSmallPage,
          MADV_HUGEPAGE);
  *mapped = length;
  return reinterpret_cast<void*>(base);
}

void* MujocoMalloc(size_t size) {
  const size_t total = kHeaderBytes + ((size + 63) & ~size_t{63});
  void* base = nullptr;
  size_t mapped = 0;
  if (total >= kHugeBytes) {
    base = MapLarge(total, &mapped);
  } else {
    base = std::aligned_alloc(64, total);
  }
  if (base == nullptr) return nullptr;
  static_cast<BlockHeader*>(base)->mapped_bytes = mapped;
  return static_cast<char*>(base) + kHeaderBytes;
}

void MujocoFree(void* p) {
  if (p == nullptr) return;
  void* base = static_cast<char*>(p) - kHeaderBytes;
  const size_t mapped = static_cast<BlockHeader*>(base)->mapped_bytes;
  if (mapped > 0) {
    munmap(base, mapped);
  } else {
    std::free(base);
  }
}

// Ends the process after a command that returned `code`: stdio flushed,
// then _exit, without the destructors of the command line, the registries
// and the libraries. Those only free memory the exit frees anyway, and
// after `run`'s fork every page they write is a copy-on-write fault (about
// 100 of a 1-step run's 740; docs/PERFORMANCE.md, "Issue 33, third session").
// A normal exit when a plugin is loaded (its library, or Python, may have
// work at exit) and in a sanitizer build (the leak check runs at exit).
[[noreturn]] void EndProcess(int code) {
#ifndef ORTHOLAB_SANITIZED
  if (LoadedPlugins().empty()) {
    std::fflush(nullptr);
    _exit(code);
  }
#endif
  std::exit(code);
}

// The parsed command line: the subcommands and what runs each.
class Cli {
 public:
  Cli()
      : app_(
            "ortholab: batch experiments on compliant force control in "
            "MuJoCo") {
    app_.set_version_flag("--version", std::string(ORTHOLAB_VERSION) + " (" +
                                           ORTHOLAB_GIT_COMMIT + ")");
    app_.require_subcommand(1);
  }

  CLI::App& app() { return app_; }
  const std::vector<std::string>& plugins() const { return plugins_; }

  // Adds subcommand `name` under `parent` (default: the top level); `run`
  // is called when it was parsed. With `plugins`, it takes --plugin PATH.
  CLI::App* Add(const std::string& name, const std::string& description,
                std::function<int()> run, bool plugins = false,
                CLI::App* parent = nullptr) {
    CLI::App* cmd =
        (parent ? parent : &app_)->add_subcommand(name, description);
    if (plugins) {
      cmd->add_option("--plugin", plugins_,
                      "load a controller plugin (a shared library; "
                      "repeatable; relative to the current folder)")
          ->allow_extra_args(false);
    }
    if (run) runs_.push_back({cmd, std::move(run)});
    return cmd;
  }

  // `path` (an option naming what a command writes) is made absolute
  // before any plugin loads: a controller that changes the working
  // directory, at load or during a run, cannot redirect the results.
  void OutputPath(std::string* path) { output_paths_.push_back(path); }
  void MakeOutputPathsAbsolute() const {
    for (std::string* p : output_paths_) {
      if (!p->empty()) *p = std::filesystem::absolute(*p).string();
    }
  }

  // Runs the parsed subcommand; kExitInternal if none (CLI11 requires one).
  int Run() const {
    for (const auto& [cmd, run] : runs_) {
      if (cmd->parsed()) return run();
    }
    return kExitInternal;
  }

 private:
  CLI::App app_;
  std::vector<std::string> plugins_;
  std::vector<std::string*> output_paths_;
  std::vector<std::pair<CLI::App*, std::function<int()>>> runs_;
};

// A repeatable PATH=VALUE option, one value per flag (the positional stays
// positional).
void AddSets(CLI::App* cmd, std::vector<std::string>* sets,
             const std::string& description) {
  cmd->add_option("--set", *sets, description)->allow_extra_args(false);
}

// --run-timeout, --run-memory and --retry-failed: the limits of the worker
// process each run goes to, and the resume rule (docs/sweep.md).
// A finite number above (or, with `zero_ok`, at least) zero.
CLI::Validator PositiveValue(bool zero_ok) {
  return CLI::Validator(
      [zero_ok](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        const bool ok = end != text.c_str() && *end == '\0' &&
                        std::isfinite(v) && (zero_ok ? v >= 0 : v > 0);
        return ok ? std::string()
                  : std::string("expected a number ") +
                        (zero_ok ? ">= 0" : "> 0") + ", got '" + text + "'";
      },
      zero_ok ? "NUMBER >= 0" : "NUMBER > 0");
}

// --layout of the commands that keep a run cache (tune, fit): its runs
// are in DIR/runs/results.sqlite; folders also writes DIR/runs/<id>/.
void AddRunLayout(CLI::App* cmd, bool* folders) {
  cmd->add_option_function<std::string>(
         "--layout",
         [folders](const std::string& v) { *folders = v == "folders"; },
         "store: runs in DIR/runs/results.sqlite (default); folders: also a "
         "folder per run, DIR/runs/<id>/ (result.json, timing.json)")
      ->check(CLI::IsMember({"store", "folders"}));
}

void AddIsolation(CLI::App* cmd, IsolationOptions* o) {
  cmd->add_option("--run-timeout", o->run_timeout_s,
                  "wall-clock seconds a run may take before its worker is "
                  "killed (status timeout; default 600 + 100 per simulated "
                  "second)")
      ->check(PositiveValue(false));
  cmd->add_option("--run-memory", o->run_memory_MB,
                  "MB of resident memory a run may use before its worker is "
                  "killed (status out_of_memory; default 0: no limit)")
      ->check(PositiveValue(true));
  cmd->add_flag("--retry-failed", o->retry_failed,
                "rerun every result that is not ok (by default a crashed, "
                "timed-out or failed result counts as done)");
}

// The default experiments are shipped ones: found in the data folder when
// the current folder has no experiments/ of its own.
std::string Shipped(const std::string& path) {
  if (path.empty()) return path;
  std::string found = ResolveSpecPath(path, ".");
  return found.empty() ? path : found;
}

void AddRun(Cli& cli) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* cmd = cli.Add(
      "run", "run one experiment", [o] { return CommandRun(*o); }, true);
  cmd->add_option("experiment", o->experiment, "experiment JSON")->required();
  cmd->add_option("--out", o->out_dir, "output folder (default: results)");
  cli.OutputPath(&o->out_dir);
  AddSets(cmd, &o->sets, "override a spec field: PATH=VALUE (repeatable)");
  cmd->add_flag("--trace", o->trace, "also write trace.csv");
  cmd->add_flag("--quiet", o->quiet, "print nothing on success");
  cmd->add_flag("--print-spec", o->print_spec,
                "print the resolved spec (--set applied) as JSON; do not run");
  AddIsolation(cmd, &o->isolation);
}

void AddMetrics(Cli& cli) {
  auto o = std::make_shared<MetricsOptions>();
  CLI::App* cmd = cli.Add("metrics", "score a column of any trace CSV",
                          [o] { return CommandMetrics(*o); });
  cmd->add_option("trace", o->trace, "trace CSV (header row, numeric cells)")
      ->required();
  cmd->add_option("--signal", o->signal, "column scored")->required();
  cmd->add_option("--reference", o->reference, "reference column or constant")
      ->required();
  cmd->add_option("--time", o->time_column, "time column (default t)");
  cmd->add_option("--t0", o->t0_s, "window start, s");
  cmd->add_option("--t1", o->t1_s, "window end, s");
  cmd->add_option("--band", o->band,
                  "settling band, fraction of the scale (default 0.02)");
  cmd->add_option("--weights", o->weights,
                  "AH weights a,b,c (default 0.3,0.5,0.2)")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--steady-window", o->steady_window_s,
                  "steady-error window, s");
  cmd->add_option("--baseline", o->baseline,
                  "rest value of the signal (default 0)");
  cmd->add_option("--scale", o->scale, "size of the reference move");
}

void AddTable(Cli& cli) {
  auto o = std::make_shared<TableOptions>();
  CLI::App* cmd = cli.Add(
      "table",
      "comparison table of the results in folders, or a paper's tables "
      "(a folder of experiments with a paper_tables.json)",
      [o] { return CommandTable(*o); }, true);
  cmd->add_option("dirs", o->dirs,
                  "results folders (searched recursively), or one experiments "
                  "folder holding paper_tables.json")
      ->required();
  cmd->add_option("--results", o->results,
                  "paper mode: take results from these folders instead of "
                  "running")
      ->allow_extra_args(false);
  cmd->add_option("--format", o->format, "md, csv or latex (default md)");
  cmd->add_option("--metric", o->metrics,
                  "metric key, repeatable (default: the six standard metrics)")
      ->allow_extra_args(false);
  cmd->add_option("--rows", o->rows,
                  "pivot a sweep: swept path (or status) for the rows");
  cmd->add_option("--cols", o->cols,
                  "pivot: second swept path for the columns");
  cmd->add_option("--agg", o->aggregate,
                  "pivot: mean, min, max or ci95 (mean ± 95 % t-interval) of "
                  "the variants in a cell (default mean)");
  cmd->add_flag("--all", o->all_variants,
                "pivot: aggregate every variant, not only status ok");
  cmd->add_flag("--higher-is-better", o->higher_is_better,
                "pivot: mark the largest cell instead of the smallest");
  cmd->add_flag("--timing", o->timing,
                "add each run's timing.json: controller compute time per "
                "call (p50, p99, max, us), control period, calls over it, "
                "real-time factor (a row per run or variant; not with "
                "--rows)");
  cmd->add_option("--verdicts", o->verdicts,
                  "paper mode: the verdicts' summary per claim group with the "
                  "rows not reproduced (summary, the default) or every row "
                  "(full)")
      ->check(CLI::IsMember({"summary", "full"}));
}

void AddCheck(Cli& cli) {
  auto o = std::make_shared<CheckOptions>();
  CLI::App* cmd =
      cli.Add("check", "check results against thresholds; exit 1 if any fails",
              [o] { return CommandCheck(*o); });
  cmd->add_option("thresholds", o->thresholds, "thresholds JSON")->required();
  cmd->add_option("dirs", o->dirs, "results folders")->required();
}

void AddSweep(Cli& cli) {
  auto o = std::make_shared<SweepCommandOptions>();
  CLI::App* cmd = cli.Add(
      "sweep",
      "run every variant of a sweep (parallel, resumable, deterministic)",
      [o] { return CommandSweep(*o); }, true);
  cmd->add_option("experiment", o->experiment,
                  "experiment with a `sweep` object, or a sweep file")
      ->required();
  cmd->add_option("--out", o->out_dir, "output folder (default results/sweep)");
  cli.OutputPath(&o->out_dir);
  cmd->add_option("--jobs", o->jobs,
                  "worker processes, 1.." + std::to_string(kMaxJobs) +
                      " (default: every core)")
      ->check(CLI::Range(1, kMaxJobs));
  cmd->add_option("--grid", o->grid,
                  "axis PATH=A:B:N, PATH=A:B:N:log or PATH=v1,v2 (repeatable)")
      ->allow_extra_args(false);
  cmd->add_option("--zip", o->zip, "paired axis, same forms (repeatable)")
      ->allow_extra_args(false);
  AddSets(cmd, &o->sets, "fix PATH=VALUE for every variant");
  cmd->add_option("--shard", o->shard, "run variants i with i % N == K (K/N)");
  cmd->add_flag("--trace", o->trace, "write each variant's trace.csv");
  cmd->add_option("--layout", o->layout,
                  "store: results in DIR/results.sqlite (default); folders: "
                  "also a folder per variant (result.json, timing.json)")
      ->check(CLI::IsMember({"store", "folders"}));
  cmd->add_option("--summaries", o->summaries,
                  "when to write summary.csv/summary.json: auto (a plan of "
                  "at most 20000 variants, the default), always, never "
                  "(`ortholab summary DIR` writes them later)");
  cmd->add_flag("--quiet", o->quiet, "no progress on stderr");
  cmd->add_flag("--force", o->force,
                "replace another sweep's plan and summary in --out (without "
                "it, a different sweep there is refused)");
  cmd->add_flag("--slurm", o->slurm,
                "write DIR/slurm/{array,merge}.sbatch instead of running "
                "(docs/cluster.md)");
  cmd->add_option("--partition", o->partition, "with --slurm: Slurm partition");
  cmd->add_option("--time", o->time,
                  "with --slurm: time limit per task (e.g. 1:00:00)");
  cmd->add_option("--shards", o->shards,
                  "with --slurm: array tasks (default min(variants, 64))");
  cmd->add_option("--max-parallel", o->max_parallel,
                  "with --slurm: at most K array tasks at once (%K)");
  cmd->add_flag("--submit", o->submit,
                "with --slurm: sbatch the array, then the merge after it");
  AddIsolation(cmd, &o->isolation);
}

void AddTune(Cli& cli) {
  auto o = std::make_shared<TuneCommandOptions>();
  auto front = std::make_shared<ParetoFlags>();
  auto self = std::make_shared<CLI::App*>(nullptr);
  CLI::App* cmd = cli.Add(
      "tune", "optimise numeric spec fields against a metric (NLopt)",
      [o, front, self] {
        // The flags given override a tune file's keys.
        for (const CLI::Option* opt : (*self)->get_options())
          if (opt->count() > 0) o->given.insert(opt->get_name());
        if (front->pareto.empty() && o->given.count("--points"))
          throw InputError("--points", std::to_string(front->points),
                           "needs --pareto OBJ1,OBJ2");
        return front->pareto.empty() ? CommandTune(*o)
                                     : CommandPareto(*o, *front);
      },
      true);
  *self = cmd;
  cmd->add_option("experiment", o->tune.experiment,
                  "experiment JSON, or a tune file (docs/tune.md)")
      ->required();
  cmd->add_option("--param", o->tune.params,
                  "tuned field PATH=LO:HI or PATH=LO:HI:log (repeatable)")
      ->allow_extra_args(false);
  cmd->add_option("--objective", o->tune.objective,
                  "metric key, target distance |KEY - P|/TOL or (KEY - P)^2, "
                  "or a weighted sum, e.g. 0.5*ah+2*rms_error (default ah)");
  cmd->add_option("--scenario", o->tune.scenarios,
                  "another experiment the objective is measured on "
                  "(repeatable)")
      ->allow_extra_args(false);
  cmd->add_option("--aggregate", o->tune.aggregate,
                  "over draws x scenarios: mean, max, p90, p95, cvar90, "
                  "cvar95 or success (default mean)");
  cmd->add_option("--algorithm", o->tune.algorithm,
                  "bobyqa, neldermead, cobyla, sbplx, direct, crs2, isres or "
                  "auglag (default bobyqa)");
  cmd->add_option("--local", o->tune.local,
                  "auglag's local method: bobyqa or cobyla (default bobyqa)");
  cmd->add_option("--constraint", o->tune.constraints,
                  "'EXPR <= B' or 'EXPR >= B' on an aggregate, e.g. "
                  "'p95(rms_error) <= 1e-3', 'success >= 0.9' (repeatable)")
      ->allow_extra_args(false);
  cmd->add_option("--pareto", front->pareto,
                  "OBJ1,OBJ2: trace their trade-off front by epsilon-"
                  "constraint (docs/robust.md)");
  cmd->add_option("--points", front->points,
                  "with --pareto: levels of OBJ2 between its ends (default 5)");
  cmd->add_option("--max-evals", o->tune.max_evals,
                  "evaluations in all, the start included (default 50; "
                  "with --pareto, per tune)");
  cmd->add_option("--draws", o->tune.draws,
                  "draws of the uncertainty block per evaluation (default: "
                  "the block's)")
      ->check(CLI::Range(1, 1 << 20));
  cmd->add_option("--jobs", o->tune.jobs,
                  "worker processes for one evaluation's draws x scenarios, "
                  "1.." +
                      std::to_string(kMaxJobs) + " (default 1)")
      ->check(CLI::Range(1, kMaxJobs));
  cmd->add_option("--seed", o->tune.seed, "random seed (default 1)");
  AddSets(cmd, &o->tune.sets, "fix PATH=VALUE in every scenario (repeatable)");
  cmd->add_option("--out", o->tune.out_dir,
                  "output folder (default results/tune)");
  cli.OutputPath(&o->tune.out_dir);
  cmd->add_flag("--quiet", o->quiet, "no progress on stderr");
  AddIsolation(cmd, &o->tune.isolation);
  AddRunLayout(cmd, &o->tune.layout_folders);
}

void AddFit(Cli& cli) {
  auto o = std::make_shared<FitCommandOptions>();
  o->fit.out_dir = "results/fit";
  CLI::App* cmd = cli.Add(
      "fit", "fit set-up fields to a paper's table of claims (NLopt)",
      [o] { return CommandFit(*o); }, true);
  cmd->add_option("claims", o->claims_file, "claims JSON (docs/verdicts.md)")
      ->required();
  cmd->add_option("--param", o->fit.params,
                  "fitted field PATH=LO:HI or PATH=LO:HI:log (repeatable)")
      ->allow_extra_args(false)
      ->required();
  cmd->add_option("--holdout", o->holdouts,
                  "claim id reported but never fitted (repeatable)")
      ->allow_extra_args(false);
  cmd->add_option("--loss", o->fit.loss,
                  "squares or sum of the residuals (default squares)");
  cmd->add_option("--algorithm", o->fit.algorithm,
                  "bobyqa, neldermead, sbplx or cobyla (default bobyqa)");
  cmd->add_option("--max-evals", o->fit.max_evals,
                  "evaluations in all, the start included (default 60)");
  cmd->add_option("--seed", o->fit.seed, "random seed (default 1)");
  cmd->add_option("--jobs", o->fit.jobs,
                  "worker processes for one evaluation's experiments, 1.." +
                      std::to_string(kMaxJobs) + " (default 1)")
      ->check(CLI::Range(1, kMaxJobs));
  AddSets(cmd, &o->fit.sets, "fix PATH=VALUE in every experiment (repeatable)");
  cmd->add_option("--out", o->fit.out_dir,
                  "output folder (default results/fit)");
  cli.OutputPath(&o->fit.out_dir);
  cmd->add_flag("--quiet", o->quiet, "no progress on stderr");
  AddIsolation(cmd, &o->fit.isolation);
  AddRunLayout(cmd, &o->fit.layout_folders);
}

void AddMerge(Cli& cli) {
  auto o = std::make_shared<MergeOptions>();
  CLI::App* cmd = cli.Add("merge", "combine shard folders into one summary",
                          [o] { return CommandMerge(*o); });
  cmd->add_option("inputs", o->inputs, "shard output folders")->required();
  cmd->add_option("--out", o->out_dir, "merged folder")->required();
  cmd->add_option("--summaries", o->summaries,
                  "when to write summary.csv/summary.json: auto (a plan of "
                  "at most 20000 variants, the default), always, never "
                  "(`ortholab summary DIR` writes them later)");
}

void AddSummary(Cli& cli) {
  auto o = std::make_shared<SummaryOptions>();
  CLI::App* cmd = cli.Add(
      "summary", "write a sweep's summary.csv/summary.json from its store",
      [o] { return CommandSummary(*o); });
  cmd->add_option("dir", o->dir, "sweep (or merged) folder")->required();
  cmd->add_option("--out", o->out_dir,
                  "write them into this folder instead of DIR");
}

void AddQuery(Cli& cli) {
  auto o = std::make_shared<QueryOptions>();
  CLI::App* cmd = cli.Add("query", "read-only SQL over a sweep's results store",
                          [o] { return CommandQuery(*o); });
  cmd->add_option("args", o->args,
                  "DIR [DIR...] \"SQL\": sweep (or shard) folders, then one "
                  "SQL statement over the views variants, metrics, windows")
      ->required();
  cmd->add_option("--format", o->format, "md (default), csv or json");
}

void AddBench(Cli& cli) {
  CLI::App* bench =
      cli.Add("bench", "performance measurements (JSON on stdout)", nullptr);
  bench->require_subcommand(1);

  auto loop = std::make_shared<BenchOptions>();
  CLI::App* loop_cmd = cli.Add(
      "loop", "run loop vs a bare mj_step loop",
      [loop] {
        loop->experiment = Shipped(loop->experiment);
        return CommandBenchLoop(*loop);
      },
      false, bench);
  loop_cmd->add_option(
      "--experiment", loop->experiment,
      "experiment JSON (default experiments/spring_1dof_impedance.json)");
  loop_cmd->add_option("--repeats", loop->repeats,
                       "repetitions; the best of each is kept");
  loop_cmd->add_option("--duration", loop->duration_s,
                       "simulated seconds per repetition (default 20)");

  auto run = std::make_shared<BenchRunOptions>();
  CLI::App* run_cmd = cli.Add(
      "run",
      "whole `ortholab run` processes (with and without --trace) vs "
      "mujoco-testspeed on the same MJCF and steps",
      [run] {
        run->experiment = Shipped(run->experiment);
        return CommandBenchRun(*run);
      },
      false, bench);
  run_cmd->add_option(
      "--experiment", run->experiment,
      "experiment JSON (default experiments/spring_1dof_impedance.json)");
  run_cmd->add_option("--duration", run->duration_s,
                      "simulated seconds of each run (default 200)");
  run_cmd->add_option("--repeats", run->repeats,
                      "runs of each child, in turn; the best counts (3)");
  run_cmd->add_option(
      "--memory-factor", run->memory_factor,
      "also a run factor x longer for peak memory (default 10; 1 skips)");

  auto sweep = std::make_shared<BenchSweepOptions>();
  CLI::App* sweep_cmd = cli.Add(
      "sweep", "sweep with --jobs 1 vs 2, and memory vs variants",
      [sweep] {
        sweep->experiment = Shipped(sweep->experiment);
        return CommandBenchSweep(*sweep);
      },
      false, bench);
  sweep_cmd->add_option(
      "--experiment", sweep->experiment,
      "experiment (default experiments/spring_1dof_t1_adaptive.json)");
  sweep_cmd->add_option("--variants", sweep->variants,
                        "variants (default 1000)");
  sweep_cmd->add_option("--axis", sweep->axis,
                        "swept axis PATH=LO:HI, --variants steps (default "
                        "controller.kd=400:1600)");
  sweep_cmd->add_option(
      "--memory-factor", sweep->memory_factor,
      "also run variants x factor for peak memory (default 10; 1 skips)");
  sweep_cmd->add_option("--repeats", sweep->repeats,
                        "each sweep this often, alternated; the best counts "
                        "(default 1)");
  sweep_cmd->add_option("--baseline", sweep->baseline,
                        "another ortholab binary: also time its --jobs 2 "
                        "sweep (jobs2_vs_baseline)");
  sweep_cmd->add_option("--duration", sweep->duration_s,
                        "each variant's duration in s (--set duration=; "
                        "default the experiment's)");
  sweep_cmd->add_flag("--shard-start", sweep->shard_start,
                      "also time one 10-variant shard of a 10^6-variant "
                      "plan (--axis x --shard-axis, 1000 values each)");
  sweep_cmd->add_option("--shard-axis", sweep->shard_axis,
                        "second axis PATH=LO:HI of the 10^6-variant plan "
                        "(default controller.bd=50:150)");
  sweep_cmd->add_option("--kill", sweep->kill_s,
                        "also kill -9 a --jobs 2 sweep after SECONDS (a "
                        "random moment up to 1.5x), resume it and compare its "
                        "summaries with the uninterrupted sweep's");

  auto lin = std::make_shared<BenchLinOptions>();
  CLI::App* lin_cmd = cli.Add(
      "lin", "Stirling linearisation per call, central vs forward scheme",
      [lin] {
        lin->experiment = Shipped(lin->experiment);
        lin->experiment_all = Shipped(lin->experiment_all);
        return CommandBenchLin(*lin);
      },
      false, bench);
  lin_cmd->add_option("--experiment", lin->experiment,
                      "2-joint MPC experiment (default "
                      "experiments/paper_b/tracking_mpc.json)");
  lin_cmd->add_option("--experiment-all", lin->experiment_all,
                      "7-joint MPC experiment (\"\" skips)");
  lin_cmd->add_option("--duration", lin->duration_s,
                      "simulated seconds the states come from (1)");
  lin_cmd->add_option("--samples", lin->samples, "states (50)");
  lin_cmd->add_option("--repeats", lin->repeats,
                      "calls per state, the best counts (20)");

  auto mpc = std::make_shared<BenchMpcOptions>();
  CLI::App* mpc_cmd = cli.Add(
      "mpc", "MPC QP solves (ours vs ALGLIB) and closed-loop real-time factor",
      [mpc] {
        mpc->experiment = Shipped(mpc->experiment);
        mpc->experiment_all = Shipped(mpc->experiment_all);
        return CommandBenchMpc(*mpc);
      },
      false, bench);
  mpc_cmd->add_option("--experiment", mpc->experiment,
                      "2-joint MPC experiment (default "
                      "experiments/paper_b/tracking_mpc.json)");
  mpc_cmd->add_option("--experiment-all", mpc->experiment_all,
                      "7-joint MPC experiment (\"\" skips)");
  mpc_cmd->add_option("--steps", mpc->steps,
                      "closed-loop steps whose QPs are timed (500)");
  mpc_cmd->add_option("--repeats", mpc->repeats,
                      "passes over the QPs, best time counts (3)");
  mpc_cmd->add_option("--alglib-samples", mpc->alglib_samples,
                      "QPs also solved by ALGLIB (20)");
  mpc_cmd->add_option("--closed-loop-duration", mpc->closed_loop_duration_s,
                      "simulated s of the closed-loop run (default: the "
                      "experiment's)");
  mpc_cmd->add_flag("--per-qp", mpc->per_qp,
                    "also each QP's time, iterations, rounds and factored "
                    "stages (riccati_ipm.per_qp)");
}

void AddRender(Cli& cli) {
  auto o = std::make_shared<RenderCommandOptions>();
  CLI::App* cmd = cli.Add(
      "render", "run an experiment and render it headless (OSMesa) to a video",
      [o] { return CommandRender(*o); }, true);
  cmd->add_option("experiment", o->experiment, "experiment JSON")->required();
  cmd->add_option("--out", o->render.out, "video file (ffmpeg, H.264)");
  cmd->add_option("--frames", o->render.frames_dir,
                  "write PNG frames DIR/frame_00000.png ... instead");
  cli.OutputPath(&o->render.out);
  cli.OutputPath(&o->render.frames_dir);
  cmd->add_option("--fps", o->render.fps, "frames per second (default 30)");
  cmd->add_option("--width", o->render.width, "pixels (default 640)");
  cmd->add_option("--height", o->render.height, "pixels (default 480)");
  cmd->add_option("--camera", o->render.camera,
                  "named camera of the model (default: free camera)");
  AddSets(cmd, &o->sets, "override a spec field: PATH=VALUE (repeatable)");
}

void AddReport(Cli& cli) {
  auto o = std::make_shared<ReportCommandOptions>();
  CLI::App* cmd = cli.Add(
      "report",
      "one HTML or Markdown page over a results folder: tables, specs, "
      "figures",
      [o] { return CommandReport(*o); }, true);
  cmd->add_option("results_dir", o->results_dir, "results folder")->required();
  cmd->add_option("--out", o->out, "page file, e.g. report.html")->required();
  cmd->add_option("--format", o->format,
                  "html or md (default: from --out, else html)");
  cmd->add_option("--paper", o->papers,
                  "experiments folder with paper_tables.json (repeatable)")
      ->allow_extra_args(false);
  cmd->add_option("--tune", o->tunes,
                  "folder of `ortholab tune` outputs (best.json) to tabulate")
      ->allow_extra_args(false);
  cmd->add_flag("--no-plots", o->no_plots, "no force-tracking figures");
}

void AddControllers(Cli& cli) {
  auto o = std::make_shared<ControllersOptions>();
  CLI::App* cmd = cli.Add(
      "controllers",
      "list the registered controllers, document one type's fields, or run "
      "the controller contract on its example",
      [o] { return CommandControllers(*o); }, true);
  cmd->add_option("type", o->type,
                  "a controller type: print its fields (default, unit, range, "
                  "doc)");
  cmd->add_flag("--json", o->json, "print JSON instead of text");
  cmd->add_flag("--check", o->check,
                "run the contract test on the type's example model (every "
                "type without TYPE); exit 1 when a check fails");
}

void AddInspect(Cli& cli) {
  auto o = std::make_shared<InspectOptions>();
  CLI::App* cmd = cli.Add(
      "inspect",
      "describe a model (joints, actuators, sensors) and what a controller "
      "needs from it that is missing (docs/inspect.md)",
      [o] { return CommandInspect(*o); }, true);
  cmd->add_option("model", o->model, "MJCF file")->required();
  cmd->add_option("--controller", o->controller,
                  "controller type to check the model against");
  cmd->add_option("--config", o->config,
                  "the controller spec: a JSON file or JSON text (default: "
                  "the type's defaults)");
  cmd->add_flag("--json", o->json, "print JSON instead of text");
  cmd->add_option("--write-spec", o->write_spec,
                  "write a runnable starting spec for the model and the "
                  "controller (when it fits) to this file");
  cli.OutputPath(&o->write_spec);
}

void AddSchema(Cli& cli) {
  auto o = std::make_shared<SchemaOptions>();
  CLI::App* cmd = cli.Add(
      "schema",
      "print the JSON Schema (draft 2020-12) of a file kind: spec, sweep, "
      "thresholds, claims, result, summary (docs/spec.md)",
      [o] { return CommandSchema(*o); }, true);
  cmd->add_option("kind", o->kind,
                  "spec, sweep, thresholds, claims, result or summary")
      ->check(CLI::IsMember(SchemaKinds()));
  cmd->add_option("--out", o->out,
                  "write KIND.schema.json of every kind (or of KIND) into "
                  "this folder");
  cli.OutputPath(&o->out);
}

void AddLinearize(Cli& cli) {
  auto o = std::make_shared<LinearizeOptions>();
  CLI::App* cmd = cli.Add(
      "linearize",
      "run an experiment to time t and print the Stirling linear model "
      "xi+ = A xi + B tau + w, P = C xi + w_o there (JSON, docs/linearize.md)",
      [o] { return RunLinearize(*o); }, true);
  cmd->add_option("experiment", o->experiment, "experiment JSON")->required();
  cmd->add_option("--t", o->t_s, "time, s (first step at or after it)")
      ->required();
  cmd->add_option("--joints", o->joints,
                  "joints j2,j5 (default: the controller's `joints`, else "
                  "every hinge/slide joint with a motor)")
      ->delimiter(',')
      ->allow_extra_args(false);
  cmd->add_option("--site", o->site, "output site (default ee)");
  cmd->add_option("--axes", o->axes, "output axes of the site (default x,y)")
      ->delimiter(',')
      ->allow_extra_args(false);
  cmd->add_option("--k-s", o->k_s, "difference step k_s (default 1e-4)");
  cmd->add_option("--scheme", o->scheme,
                  "central (paper eq. 6, default) or forward (one-sided "
                  "differences, analytic B: the MPC's `linearization`)");
  AddSets(cmd, &o->sets, "override a spec field: PATH=VALUE (repeatable)");
}

}  // namespace
}  // namespace ortholab

int main(int argc, char** argv) {
  using namespace ortholab;
  SilenceMujocoWarnings();
  mju_user_malloc = MujocoMalloc;
  mju_user_free = MujocoFree;
  Cli cli;
  for (auto add :
       {AddRun, AddMetrics, AddBench, AddTable, AddSweep, AddTune, AddFit,
        AddMerge, AddSummary, AddQuery, AddCheck, AddRender, AddReport,
        AddControllers, AddInspect, AddLinearize, AddSchema}) {
    add(cli);
  }

  try {
    cli.app().parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return cli.app().exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return cli.app().exit(e);
  } catch (const CLI::CallForVersion& e) {
    return cli.app().exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "ortholab: %s (see --help)\n", e.what());
    return kExitBadInput;
  }

  try {
    cli.MakeOutputPathsAbsolute();
    LoadPlugins(cli.plugins());
    EndProcess(cli.Run());
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ortholab: %s\n", e.what());
    return kExitInternal;
  }
}
