#include "app/commands.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>

#include "controllers/plugins.h"
#include "controllers/registry.h"
#include "core/error.h"
#include "core/files.h"
#include "experiment/runner.h"
#include "metrics/metrics.h"
#include "metrics/trace_csv.h"
#include "papers/paper_table.h"
#include "papers/verdict.h"
#include "render/render.h"
#include "report/check.h"
#include "report/pivot.h"
#include "report/report_page.h"
#include "report/result.h"
#include "report/results_dir.h"
#include "report/results_store.h"
#include "report/summary_folder.h"
#include "report/table.h"
#include "sweep/evaluate.h"
#include "sweep/slurm.h"
#include "sweep/sweep_merge.h"
#include "sweep/sweep_runner.h"
#include "sweep/tune.h"
#include "sweep/worker_pool.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

std::string AbsolutePath(const std::string& path) {
  return fs::absolute(path).lexically_normal().string();
}

// Runs `sbatch --parsable ARGS` and returns the job id.
std::string Sbatch(const std::string& args) {
  const std::string command = "sbatch --parsable " + args + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) throw std::runtime_error("cannot run " + command);
  std::string output;
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, pipe)) output += buffer;
  const int status = ::pclose(pipe);
  const std::string id = ParseSbatchJobId(output);
  if (status != 0 || id.empty()) {
    while (!output.empty() && output.back() == '\n') output.pop_back();
    for (char& c : output) {
      if (c == '\n') c = ' ';
    }
    throw std::runtime_error("sbatch failed (" + command + "): " + output);
  }
  return id;
}

int CommandSweepSlurm(const SweepCommandOptions& o) {
  if (!o.shard.empty())
    throw InputError("--shard", "",
                     "not with --slurm (the array tasks take one shard each; "
                     "use --shards N)");
  SweepPlan plan = LoadSweepPlan(o.experiment, o.grid, o.zip, o.sets);
  SlurmScriptOptions so;
  std::error_code ec;
  so.binary = fs::read_symlink("/proc/self/exe", ec).string();
  // Every plugin this process loaded (--plugin and the spec's "plugins").
  so.plugins = LoadedPlugins();
  if (ec) throw std::runtime_error("cannot find the ortholab binary");
  so.experiment = AbsolutePath(o.experiment);
  so.out_dir = AbsolutePath(o.out_dir);
  while (so.out_dir.size() > 1 && so.out_dir.back() == '/')
    so.out_dir.pop_back();
  so.grid = o.grid;
  so.zip = o.zip;
  so.sets = o.sets;
  so.variants = plan.sweep.size();
  so.shards = o.shards;
  so.max_parallel = o.max_parallel;
  if (o.jobs != 0) so.jobs = o.jobs;
  so.partition = o.partition;
  so.time = o.time;
  so.trace = o.trace;
  so.force = o.force;
  so.isolation = o.isolation;
  ParseSummaryPolicy(o.summaries);  // a bad value fails before any script
  so.summaries = o.summaries;
  const std::string array = SlurmArrayScript(so);  // validates
  const std::string merge = SlurmMergeScript(so);
  if (o.submit && !ProgramOnPath("sbatch"))
    throw InputError("--submit", "",
                     "sbatch not found: install slurm or submit the scripts by "
                     "hand");
  // Another sweep's plan in DIR fails now, not in every array task.
  CheckSweepFolder(plan, so.out_dir, o.force);
  const std::string dir = so.out_dir + "/slurm";
  fs::create_directories(dir, ec);
  if (ec)
    throw std::runtime_error("cannot create " + dir + ": " + ec.message());
  RemoveOrphanTemporaries(dir);
  WriteFileAtomic(dir + "/array.sbatch", array);
  WriteFileAtomic(dir + "/merge.sbatch", merge);
  if (!o.submit) {
    std::printf("# %s/array.sbatch\n%s\n# %s/merge.sbatch\n%s", dir.c_str(),
                array.c_str(), dir.c_str(), merge.c_str());
    std::fprintf(stderr,
                 "slurm: wrote %s/array.sbatch (%d tasks) and "
                 "merge.sbatch; submit with --submit or: %s\n",
                 dir.c_str(), SlurmShardCount(so),
                 SlurmSubmitCommand(so).c_str());
    return kExitOk;
  }
  const std::string array_id = Sbatch(ShellQuote(dir + "/array.sbatch"));
  const std::string merge_id = Sbatch("--dependency=afterok:" + array_id + " " +
                                      ShellQuote(dir + "/merge.sbatch"));
  std::printf("array job %s (%d tasks)\nmerge job %s (after array)\n",
              array_id.c_str(), SlurmShardCount(so), merge_id.c_str());
  return kExitOk;
}

}  // namespace

void LoadPlugins(const std::vector<std::string>& paths) {
  for (const auto& p : paths) LoadPlugin(p);
}

int CommandRun(const RunOptions& o) {
  ExperimentSpec spec = LoadExperiment(o.experiment, o.sets);
  if (o.print_spec) {
    std::printf("%s", DumpJson(ExperimentToJson(spec)).c_str());
    return kExitOk;
  }
  // The model loads before anything runs (a bad one is exit 2); the run
  // goes to one worker process, which inherits it.
  std::string dir;
  const Json result =
      RunExperimentIsolated(spec, o.out_dir, o.trace, o.isolation, &dir);
  const std::string status = result["status"].get<std::string>();
  const std::string message = result["message"].get<std::string>();
  bool ok = status == RunStatusName(RunStatus::kOk);
  if (!o.quiet || !ok) {
    std::fprintf(ok ? stdout : stderr, "%s: %s%s%s -> %s/result.json\n",
                 spec.name.c_str(), status.c_str(), message.empty() ? "" : ": ",
                 message.c_str(), dir.c_str());
  }
  return ok ? kExitOk : kExitRunNotOk;
}

int CommandMetrics(const MetricsOptions& o) {
  TraceTable table;
  try {
    table = ReadTraceCsv(o.trace);
  } catch (const std::runtime_error& e) {
    throw InputError("", "", e.what());
  }
  int tc = table.Column(o.time_column);
  if (tc < 0)
    throw InputError("--time", "",
                     "no column '" + o.time_column + "' in " + o.trace);
  int sc = table.Column(o.signal);
  if (sc < 0)
    throw InputError("--signal", "",
                     "no column '" + o.signal + "' in " + o.trace);
  std::vector<double> ref;
  int rc = table.Column(o.reference);
  if (rc >= 0) {
    ref = table.values[rc];
  } else {
    char* end = nullptr;
    double v = std::strtod(o.reference.c_str(), &end);
    if (end == o.reference.c_str() || *end != '\0') {
      throw InputError("--reference", "",
                       "expected a column of " + o.trace +
                           " or a number, got '" + o.reference + "'");
    }
    ref.assign(table.values[tc].size(), v);
  }
  MetricsConfig c;
  if (o.t0_s) c.t0_s = *o.t0_s;
  c.t1_s = o.t1_s;
  if (o.band) c.band_fraction = *o.band;
  c.steady_window_s = o.steady_window_s;
  if (o.baseline) c.baseline = *o.baseline;
  c.scale = o.scale;
  if (!o.weights.empty()) {
    if (o.weights.size() != 3)
      throw InputError("--weights", "", "expected three numbers a,b,c");
    for (int i = 0; i < 3; ++i) c.weights[i] = o.weights[i];
  }
  try {
    Json j = MetricsToJson(
        ComputeMetrics(table.values[tc], table.values[sc], ref, c));
    std::printf("%s", DumpJson(j).c_str());
  } catch (const std::invalid_argument& e) {
    throw InputError(o.trace, "", e.what());
  }
  return kExitOk;
}

namespace {

// The summary writer of the sweep layer, for the report layer's readers of
// a sweep without its summary pair (report/summary_folder.h).
void WriteSummaryInto(const std::string& dir, const std::string& dest) {
  WriteSweepSummary(dir, dest);
}

}  // namespace

int CommandTable(const TableOptions& o) {
  TableFormat format = ParseTableFormat(o.format);
  if (o.timing && !o.rows.empty()) {
    throw InputError("--timing", "",
                     "not with --rows: a pivot reads summary.json, which "
                     "holds no timing (without --rows, every variant is a "
                     "row with its timing.json)");
  }
  if (!o.rows.empty()) {
    if (o.dirs.size() != 1) {
      throw InputError("--rows", "",
                       "a pivot takes one sweep folder or summary.json");
    }
    PivotOptions p;
    p.rows = o.rows;
    p.cols = o.cols;
    p.metrics = o.metrics;
    p.aggregate = ParseAggregate(o.aggregate);
    p.ok_only = !o.all_variants;
    p.lower_is_better = !o.higher_is_better;
    const SummaryFolder summary(o.dirs[0], WriteSummaryInto);
    std::printf("%s", PivotTable(summary.path(), p, format).c_str());
    return kExitOk;
  }
  if (!o.cols.empty()) throw InputError("--cols", "", "needs --rows");
  // A sweep folder alone: its own pivot (the sweep file's `pivot`).
  if (o.dirs.size() == 1 && o.results.empty() && !o.timing &&
      o.verdicts.empty()) {
    const SummaryFolder summary(o.dirs[0], WriteSummaryInto);
    if (summary.has_summary()) {
      PivotHint hint = ReadPivotHint(summary.path());
      if (hint.from_sweep_file) {
        if (!o.metrics.empty()) hint.options.metrics = o.metrics;
        if (o.all_variants) hint.options.ok_only = false;
        std::printf("%s",
                    PivotTable(summary.path(), hint.options, format).c_str());
        return kExitOk;
      }
    }
  }
  if (o.dirs.size() == 1 && HasPaperTables(o.dirs[0])) {
    if (o.timing)
      throw InputError("--timing", "",
                       "not for a paper's tables: give the results folder");
    const VerdictView view = o.verdicts.empty() ? VerdictView::kSummary
                                                : ParseVerdictView(o.verdicts);
    std::printf("%s", PaperTables(o.dirs[0], o.results, format, view).c_str());
    return kExitOk;
  }
  if (!o.verdicts.empty()) {
    throw InputError("--verdicts", "",
                     "only for a folder holding paper_tables.json");
  }
  if (!o.results.empty()) {
    throw InputError("--results", "",
                     "only for a folder holding paper_tables.json");
  }
  std::vector<ResultRecord> records = CollectResults(o.dirs);
  if (records.empty()) {
    throw InputError("", "", "no result.json found under the given folders");
  }
  std::printf("%s", ResultsTable(records, o.metrics, format, o.timing).c_str());
  return kExitOk;
}

int CommandReport(const ReportCommandOptions& o) {
  ReportOptions r;
  r.results_dir = o.results_dir;
  r.out = o.out;
  r.format = ParseReportFormat(o.format, o.out);
  r.paper_dirs = o.papers;
  SetPaperTables(&r);
  r.tune_dirs = o.tunes;
  r.plots = !o.no_plots;
  r.write_summary = WriteSummaryInto;
  WriteReport(r);
  return kExitOk;
}

int CommandCheck(const CheckOptions& o) {
  std::vector<ResultRecord> records = CollectResults(o.dirs);
  std::vector<CheckOutcome> outcomes =
      RunChecks(o.thresholds, records, CheckClaims);
  std::printf("%s", CheckTable(outcomes).c_str());
  for (const auto& c : outcomes) {
    if (!c.passed) return kExitCheckFailed;
  }
  return kExitOk;
}

int CommandSweep(const SweepCommandOptions& o) {
  if (o.slurm) return CommandSweepSlurm(o);
  const char* slurm_only = o.submit               ? "--submit"
                           : !o.partition.empty() ? "--partition"
                           : !o.time.empty()      ? "--time"
                           : o.shards             ? "--shards"
                           : o.max_parallel       ? "--max-parallel"
                                                  : nullptr;
  if (slurm_only) throw InputError(slurm_only, "", "only with --slurm");
  const SummaryPolicy summaries = ParseSummaryPolicy(o.summaries);
  SweepPlan plan = LoadSweepPlan(o.experiment, o.grid, o.zip, o.sets);
  SweepOptions so;
  so.out_dir = o.out_dir;
  so.jobs = o.jobs;
  so.trace = o.trace;
  so.layout_folders = o.layout == "folders";
  so.force = o.force;
  so.progress = !o.quiet;
  so.progress_tty = isatty(STDERR_FILENO) != 0;
  so.isolation = o.isolation;
  if (!o.shard.empty()) {
    int k = -1, n = -1;
    char extra = 0;
    if (std::sscanf(o.shard.c_str(), "%d/%d%c", &k, &n, &extra) != 2 || n < 1 ||
        k < 0 || k >= n) {
      throw InputError("--shard", "",
                       "expected K/N with 0 <= K < N, got '" + o.shard + "'");
    }
    so.shard_index = k;
    so.shard_count = n;
  }
  SweepOutcome out = RunSweep(plan, so);
  // Said even with --quiet: results of other inputs were replaced.
  if (!out.rerun_message.empty())
    std::fprintf(stderr, "sweep: %s\n", out.rerun_message.c_str());
  // The summary files are exports of the store: written for a plan of at
  // most --summaries' size, by `ortholab summary DIR` on demand otherwise.
  const bool summarised =
      so.shard_count == 1 && WritesSummaries(summaries, plan.sweep.size());
  if (summarised)
    WriteSweepSummary(o.out_dir);
  else if (so.shard_count == 1)
    RemoveSummaries(o.out_dir);
  if (!o.quiet) {
    std::fprintf(
        stderr,
        "sweep: %lld variants (%lld run, %lld already done), %lld not ok -> "
        "%s\n",
        static_cast<long long>(out.total), static_cast<long long>(out.ran),
        static_cast<long long>(out.skipped), static_cast<long long>(out.not_ok),
        summarised ? (o.out_dir + "/summary.csv").c_str()
        : so.shard_count == 1
            ? (o.out_dir + "/results.sqlite (`ortholab summary " + o.out_dir +
               "` writes summary.csv)")
                  .c_str()
            : (o.out_dir + " (shard; merge for the summary)").c_str());
  }
  return kExitOk;
}

int CommandSummary(const SummaryOptions& o) {
  WriteSweepSummary(o.dir, o.out_dir);
  const std::string dest = o.out_dir.empty() ? o.dir : o.out_dir;
  std::printf("%s/summary.csv %s/summary.json\n", dest.c_str(), dest.c_str());
  return kExitOk;
}

int CommandTune(const TuneCommandOptions& o) {
  TuneOptions t = o.tune;
  if (auto file = ReadTuneFile(t.experiment))
    t = OverlayTuneFlags(std::move(*file), t, o.given);
  t.progress = !o.quiet;
  TuneOutcome out = RunTune(t);
  if (!out.rerun_message.empty())
    std::fprintf(stderr, "tune: %s\n", out.rerun_message.c_str());
  std::printf("%s", TuneSummary(out, t.out_dir).c_str());
  return kExitOk;
}

int CommandMerge(const MergeOptions& o) {
  const bool summarised =
      MergeSweeps(o.inputs, o.out_dir, ParseSummaryPolicy(o.summaries));
  std::printf("merged %zu folder(s) -> %s\n", o.inputs.size(),
              (summarised ? o.out_dir + "/summary.csv"
                          : o.out_dir + "/results.sqlite (`ortholab summary " +
                                o.out_dir + "` writes summary.csv)")
                  .c_str());
  return kExitOk;
}

int CommandRender(const RenderCommandOptions& o) {
  const RenderOptions& ro = o.render;
  if (ro.out.empty() && ro.frames_dir.empty()) {
    throw InputError("--out", "", "expected --out VIDEO or --frames DIR");
  }
  ExperimentSpec spec = LoadExperiment(o.experiment, o.sets);
  ModelPtr model = LoadExperimentModel(spec);
  RenderResult r = RenderExperiment(spec, model.get(), ro);
  bool ok = r.status == RunStatus::kOk;
  const std::string where =
      ro.frames_dir.empty() ? ro.out : ro.frames_dir + "/frame_*.png";
  std::fprintf(ok ? stdout : stderr,
               "%s: %s%s%s -> %s (%ld frames, %.6g fps)\n", spec.name.c_str(),
               RunStatusName(r.status), r.message.empty() ? "" : ": ",
               r.message.c_str(), where.c_str(), r.frames, r.frame_fps);
  return ok ? kExitOk : kExitRunNotOk;
}

}  // namespace ortholab
