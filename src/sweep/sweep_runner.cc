#include "sweep/sweep_runner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include "controllers/plugins.h"
#include "core/error.h"
#include "core/files.h"
#include "core/json_path.h"
#include "core/paths.h"
#include "core/text.h"
#include "experiment/runner.h"
#include "report/identity.h"
#include "report/result.h"
#include "sweep/evaluate.h"
#include "sweep/sweep_plan_io.h"
#include "sweep/worker_pool.h"

namespace ortholab {

using internal::ExistingPlanIdentity;
using internal::PlanClash;
using internal::PlanPath;

namespace {

namespace fs = std::filesystem;

// Writes the plan (sweep/sweep_plan_io.h: its head, no variant rows) to *os
// when given and returns its identity. Costs nothing per variant: a variant's
// id is computed when it is checked or run.
std::string EmitPlan(const SweepPlan& plan, std::ostream* os) {
  const Json head = internal::PlanHead(plan);
  if (os != nullptr) *os << "{\"head\": " << head.dump() << "}\n";
  return internal::PlanIdentity(head);
}

// Writes DIR/sweep.json unless it holds this plan already. Another plan
// there is refused unless `force`, which replaces it and drops its summary.
void WritePlan(const SweepPlan& plan, const std::string& dir, bool force) {
  AtomicFileWriter file(PlanPath(dir));
  const std::string mine = EmitPlan(plan, &file.stream());
  Json existing_pivot;
  const std::optional<std::string> existing =
      ExistingPlanIdentity(dir, &existing_pivot);
  if (existing && *existing == mine) {
    // The same plan is kept as it is, unless only how it is shown changed.
    if (existing_pivot != plan.pivot) file.Commit();
    return;  // else the temporary goes
  }
  if (existing && !force) PlanClash(dir, true);
  if (existing) {
    for (const char* name : {"summary.json", "summary.csv"}) {
      std::error_code ec;
      fs::remove(fs::path(dir) / name, ec);
      if (ec)
        throw std::runtime_error("cannot remove " +
                                 (fs::path(dir) / name).string() + ": " +
                                 ec.message());
    }
  }
  file.Commit();
}

class Progress {
 public:
  Progress(int64_t total, bool enabled, bool tty)
      : total_(total), enabled_(enabled), tty_(tty), start_(Clock::now()) {}
  void Done(bool ok) {
    int64_t done = ++done_;
    if (!ok) ++failed_;
    if (!enabled_) return;
    std::lock_guard<std::mutex> lock(mu_);
    double now_s = Seconds();
    bool last = done == total_;
    if (!last && now_s - last_print_s_ < (tty_ ? 0.1 : 2.0)) return;
    last_print_s_ = now_s;
    double rate = now_s > 0 ? (done - skipped_at_start_) / now_s : 0.0;
    double eta = rate > 0 ? (total_ - done) / rate : 0.0;
    char line[200];
    std::snprintf(line, sizeof(line),
                  "sweep: %lld/%lld done, %.1f runs/s, ETA %.0f s, %lld not ok",
                  static_cast<long long>(done), static_cast<long long>(total_),
                  rate, eta, static_cast<long long>(failed_.load()));
    if (tty_) {
      std::fprintf(stderr, "\r%-78s%s", line, last ? "\n" : "");
    } else {
      std::fprintf(stderr, "%s\n", line);
    }
    std::fflush(stderr);
  }
  void Skipped(bool ok) {
    ++skipped_at_start_;
    ++done_;
    if (!ok) ++failed_;
  }

 private:
  using Clock = std::chrono::steady_clock;
  double Seconds() const {
    return std::chrono::duration<double>(Clock::now() - start_).count();
  }
  const int64_t total_;
  const bool enabled_, tty_;
  const Clock::time_point start_;
  std::atomic<int64_t> done_{0}, failed_{0};
  int64_t skipped_at_start_ = 0;
  std::mutex mu_;
  double last_print_s_ = -1e9;
};

// A sweep file's `pivot`: known fields of the right types, and axes that
// are swept paths (or "status").
void CheckPivotHint(const Json& pivot, const std::string& file,
                    const SweepSpec& sweep) {
  JsonReader r(pivot, file, "pivot");
  const std::vector<std::string> paths = sweep.paths();
  auto axis = [&](const std::string& key, bool required) {
    if (!required && !r.Has(key)) return;
    const std::string v = required ? r.RequiredString(key) : r.String(key, "");
    if (v == "status" ||
        std::find(paths.begin(), paths.end(), v) != paths.end())
      return;
    std::string known;
    for (const auto& p : paths) known += (known.empty() ? "" : ", ") + p;
    r.Fail(key, "expected a swept path (" + known + ") or status, got " +
                    QuoteForMessage(v));
  };
  axis("rows", true);
  axis("cols", false);
  r.StringArray("metrics", {});
  r.Choice("agg", "mean", {"mean", "min", "max", "ci95"});
  r.Bool("higher_is_better", false);
  r.Bool("all", false);
  r.String("title", "");
  r.Finish();
}

// A variant named on stderr: its index, id and swept values.
std::string VariantWhat(const SweepPlan& plan, int64_t index,
                        const std::string& id) {
  std::string what = "sweep: variant " + std::to_string(index) + " (id " + id;
  const std::vector<std::string> paths = plan.sweep.paths();
  const std::vector<Json> values = VariantValues(plan.sweep, index, plan.base);
  for (size_t i = 0; i < paths.size() && i < values.size(); ++i)
    what += ", " + paths[i] + "=" + ShortForMessage(values[i].dump());
  return what + ")";
}

}  // namespace

SweepPlan LoadSweepPlan(const std::string& file,
                        const std::vector<std::string>& grid,
                        const std::vector<std::string>& zip,
                        const std::vector<std::string>& sets) {
  SweepPlan plan;
  plan.file = file;
  Json doc = ReadJsonFile(file);
  if (!doc.is_object()) throw InputError(file, "", "expected an object");
  Json sweep_json = Json::object();
  Json uncertainty_json;  // the block of the file named, if any
  Json base_doc;
  if (doc.contains("base")) {
    // A sweep file: {"base": "EXP.json", "sweep": {...}}.
    JsonReader r(doc, file, "");
    std::string base = r.RequiredString("base");
    if (const Json* s = r.Optional("sweep"); s != nullptr) sweep_json = *s;
    if (const Json* p = r.Optional("pivot"); p != nullptr) plan.pivot = *p;
    if (const Json* u = r.Optional("uncertainty"); u != nullptr)
      uncertainty_json = *u;
    r.Finish();
    plan.spec_file = ResolveSpecPath(base, DirName(file));
    if (plan.spec_file.empty())
      r.Fail("base", "no such experiment file '" + base + "'");
    base_doc = ReadJsonFile(plan.spec_file);
  } else {
    plan.spec_file = file;
    base_doc = doc;
  }
  if (base_doc.is_object() && base_doc.contains("sweep")) {
    if (doc.contains("base")) {
      // The sweep file's own axes win; the base's are not merged in.
    } else {
      sweep_json = base_doc["sweep"];
    }
    base_doc.erase("sweep");
  }
  if (base_doc.is_object() && base_doc.contains("uncertainty")) {
    // As the axes: a sweep file's block is its own, the base's is not drawn.
    if (!doc.contains("base")) uncertainty_json = base_doc["uncertainty"];
    base_doc.erase("uncertainty");
  }
  if (sweep_json.is_object() && !sweep_json.empty()) {
    plan.sweep = ParseSweep(sweep_json, file, "sweep");
  }
  // Shell axes are parsed on their own first, so errors name their option.
  SweepSpec shell;
  for (const auto& g : grid) AddShellAxis(g, "--grid", false, &shell);
  for (const auto& z : zip) AddShellAxis(z, "--zip", true, &shell);
  std::vector<std::pair<std::string, Json>> assignments;
  for (const auto& s : sets) assignments.push_back(ParseAssignment(s, "--set"));
  ExperimentSpec base =
      ParseWithOverrides(base_doc, plan.spec_file, assignments);
  plan.base = ExperimentToJson(base);
  plan.document = base.document;
  if (!plan.sweep.paths().empty())
    ValidateSweepPaths(plan.sweep, plan.base, file);
  if (!shell.paths().empty()) ValidateSweepPaths(shell, plan.base, "--grid");
  for (const auto& g : grid) AddShellAxis(g, "--grid", false, &plan.sweep);
  for (const auto& z : zip) AddShellAxis(z, "--zip", true, &plan.sweep);
  if (!uncertainty_json.is_null())
    AddUncertainty(uncertainty_json, file, plan.base, &plan.sweep);
  if (plan.sweep.paths().empty()) {
    throw InputError(file, "sweep",
                     "no axis to sweep: add a `sweep` object, an "
                     "`uncertainty` block or --grid/--zip");
  }
  if (!plan.pivot.is_null()) CheckPivotHint(plan.pivot, file, plan.sweep);
  return plan;
}

Json VariantDocument(const SweepPlan& plan, int64_t index) {
  Json doc = plan.document;
  std::vector<std::string> paths = plan.sweep.paths();
  std::vector<Json> values = VariantValues(plan.sweep, index, plan.base);
  for (size_t k = 0; k < paths.size(); ++k)
    SetSpecAtPath(doc, paths[k], values[k], "sweep");
  return doc;
}

namespace {

// Every string in `j`, recursively.
void CollectStrings(const Json& j, std::vector<std::string>* out) {
  if (j.is_string()) {
    out->push_back(j.get<std::string>());
  } else if (j.is_structured()) {
    for (const Json& v : j) CollectStrings(v, out);
  }
}

// Whether `file` is `dir` or lies under it (both canonical).
bool Inside(const fs::path& file, const fs::path& dir) {
  auto d = dir.begin(), f = file.begin();
  for (; d != dir.end(); ++d, ++f) {
    if (f == file.end() || *d != *f) return false;
  }
  return true;
}

}  // namespace

void RefuseInputsInOutput(const SweepPlan& plan, const std::string& out_dir) {
  std::error_code ec;
  const fs::path out = fs::weakly_canonical(fs::absolute(out_dir), ec);
  if (ec) return;  // creating it fails later, with the reason
  // (what, file as named): the spec files, then what strings of the plan
  // name as the loader resolves them, then the plugins.
  std::vector<std::pair<std::string, std::string>> inputs = {
      {"the sweep file", plan.file}, {"the base experiment", plan.spec_file}};
  std::vector<std::string> strings;
  CollectStrings(plan.base, &strings);
  for (const auto* axes : {&plan.sweep.grid, &plan.sweep.zip}) {
    for (const SweepAxis& a : *axes) {
      for (const Json& v : a.values) CollectStrings(v, &strings);
    }
  }
  for (const UncertainField& f : plan.sweep.uncertainty.fields) {
    for (const Json& v : f.choices) CollectStrings(v, &strings);
  }
  for (const std::string& s : strings) {
    if (s.empty() || s.size() > 4096) continue;
    const std::string found = ResolveSpecPath(s, DirName(plan.spec_file));
    if (!found.empty()) inputs.push_back({"a file the spec names", found});
  }
  for (const std::string& p : LoadedPlugins())
    inputs.push_back({"a loaded plugin", p});
  for (const auto& [what, file] : inputs) {
    const fs::path canonical = fs::canonical(file, ec);  // as named in errors
    if (ec || !Inside(canonical, out)) continue;
    throw InputError("--out", "",
                     out_dir + " holds " + canonical.string() + " (" + what +
                         "): the sweep writes its plan, summary and variant "
                         "folders there and never overwrites an input (not "
                         "with --force either); use another --out");
  }
}

void CheckSweepFolder(const SweepPlan& plan, const std::string& out_dir,
                      bool force) {
  RefuseInputsInOutput(plan, out_dir);
  if (force) return;
  const std::optional<std::string> existing = ExistingPlanIdentity(out_dir);
  if (existing && *existing != EmitPlan(plan, nullptr))
    PlanClash(out_dir, true);
}

SweepOutcome RunSweep(const SweepPlan& plan, const SweepOptions& o) {
  if (o.shard_count < 1 || o.shard_index < 0 ||
      o.shard_index >= o.shard_count) {
    throw InputError("--shard", "", "expected K/N with 0 <= K < N");
  }
  RefuseInputsInOutput(plan, o.out_dir);
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec)
    throw std::runtime_error("cannot create " + o.out_dir + ": " +
                             ec.message());
  RemoveOrphanTemporaries(o.out_dir);
  WritePlan(plan, o.out_dir, o.force);

  // This shard's indices, iterated and never collected: o.shard_index,
  // + shard_count, ... below the plan's size.
  const int64_t size = plan.sweep.size();
  int64_t next_index = o.shard_index;
  SweepOutcome outcome;
  outcome.total =
      next_index < size ? (size - next_index - 1) / o.shard_count + 1 : 0;

  int jobs = o.jobs > 0 ? o.jobs
                        : static_cast<int>(std::thread::hardware_concurrency());
  jobs = std::max(1, std::min<int>(jobs, std::max<int64_t>(1, outcome.total)));
  Progress progress(outcome.total, o.progress, o.progress_tty);
  // The parent checks each variant and writes the rejected ones; only the
  // runs go to the workers, forked on first use (none when all are reused).
  // The workers inherit the plan, so a task is the variant's index and a
  // reply its status: little to encode and decode per variant.
  ModelCache models;
  WorkerPool pool(
      jobs,
      [&](const Json& task) -> Json {
        const Json result = RunVariant(
            VariantDocument(plan, task["index"].get<int64_t>()), plan.spec_file,
            task["dir"].get<std::string>(), &models, o.trace, true);
        return {{"status", result["status"]}};
      },
      o.isolation.run_memory_MB);
  struct Pending {
    VariantCheck check;
    int64_t index = 0;
    Json task;  // {"index", "dir"}
  };
  std::map<int64_t, Pending> in_flight;  // by plan index
  std::optional<Pending> next;  // checked already, waiting for a worker
  int64_t ran = 0, skipped = 0, not_ok = 0;
  RerunReasons reruns;
  auto count = [&](const Json& result, bool reused) {
    const bool ok = result.value("status", "error") == "ok";
    ++(reused ? skipped : ran);
    if (!ok) ++not_ok;
    progress.Done(ok);
    if (o.on_variant) o.on_variant(ran + skipped, outcome.total, ok);
  };
  // A failed variant's line on stderr first clears a redrawn progress line.
  const std::string named_line = o.progress && o.progress_tty ? "\r\x1b[K" : "";
  // Checks variants until one must run (`next`); the reused and rejected
  // ones on the way are done here. While the workers run, so a worker that
  // finishes gets its next variant at once.
  auto prepare = [&]() {
    while (!next && next_index < size) {
      const int64_t index = next_index;
      next_index += o.shard_count;
      const Json doc = VariantDocument(plan, index);
      VariantCheck c =
          CheckVariant(doc, plan.spec_file, o.out_dir, o.isolation.retry_failed,
                       &models.identities());
      if (!c.rerun_why.empty()) reruns.Add(c.rerun_why);
      if (!c.reusable.is_null()) {
        count(c.reusable, true);
      } else if (c.rejected) {
        // A document whose values the spec rejects is a result, not an abort.
        count(WriteRejectedRun(c.dir, c.resolved, *c.rejected, c.identity),
              false);
      } else {
        Json task = {{"index", index}, {"dir", c.dir}};
        next = Pending{std::move(c), index, std::move(task)};
      }
    }
  };
  auto submit = [&]() {
    pool.Submit(next->task, next->index,
                RunTimeout_s(o.isolation.run_timeout_s, next->check.resolved));
    const int64_t index = next->index;
    in_flight[index] = std::move(*next);
    next.reset();
  };
  for (;;) {
    prepare();
    while (next && pool.HasIdle()) {
      submit();
      prepare();
    }
    if (pool.busy() == 0) break;
    const WorkerReply reply = pool.Wait();
    if (next) submit();  // the freed worker first, then the bookkeeping
    auto it = in_flight.find(reply.tag);
    const Pending& f = it->second;
    count(VariantResult(reply, f.check.dir, f.check.resolved, f.check.identity,
                        reply.failed() ? named_line + VariantWhat(plan, f.index,
                                                                  f.check.id)
                                       : "",
                        true),
          false);
    in_flight.erase(it);
  }
  outcome.ran = ran;
  outcome.skipped = skipped;
  outcome.not_ok = not_ok;
  outcome.rerun = reruns.count();
  outcome.rerun_message = reruns.Message();
  return outcome;
}

}  // namespace ortholab
