#include "sweep/sweep_runner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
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
#include "experiment/spec_fields.h"
#include "report/identity.h"
#include "report/result.h"
#include "report/results_store.h"
#include "sweep/evaluate.h"
#include "sweep/pool_setup.h"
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
  std::string rejected;
  const std::vector<Json> values =
      VariantValues(plan.sweep, index, plan.base, &rejected);
  for (size_t i = 0; i < paths.size() && i < values.size(); ++i)
    what += ", " + paths[i] + "=" + ShortForMessage(values[i].dump());
  return what + ")";
}

// A variant whose document cannot be made (VariantDocument's `rejected`):
// its `error` result, as of a document the spec rejects.
VariantRun RejectedVariant(const Json& doc, const std::string& why,
                           const std::string& out_dir, bool folder) {
  VariantRun v;
  v.check.resolved = doc;
  v.check.rejected = why;
  v.check.identity = BuildIdentity();
  v.check.id = VariantId(doc);
  v.check.dir = (fs::path(out_dir) / v.check.id).string();
  v.folder = folder;
  v.result = WriteRejectedRun(folder ? v.check.dir : "", doc, why,
                              v.check.identity, &v.texts);
  return v;
}

// Every number in `j` that is not finite made null, as JSON text has it.
void NullNonFinite(Json* j) {
  if (j->is_number_float()) {
    if (!std::isfinite(j->get<double>())) *j = nullptr;
  } else if (j->is_structured()) {
    for (Json& v : *j) NullNonFinite(&v);
  }
}

// Whether `dir` holds a folder (a variant's, of today's layout).
bool HasRunFolders(const std::string& dir) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end;
       it.increment(ec)) {
    if (it->is_directory(ec) && !it->is_symlink(ec)) return true;
  }
  return false;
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
  // Axes may name a field the resolved form leaves out at its default.
  const Json fields = ExperimentFieldsJson(base);
  if (!plan.sweep.paths().empty()) ValidateSweepPaths(plan.sweep, fields, file);
  if (!shell.paths().empty()) ValidateSweepPaths(shell, fields, "--grid");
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

Json VariantDocument(const SweepPlan& plan, int64_t index,
                     std::string* rejected) {
  Json doc = plan.document;
  std::vector<std::string> paths = plan.sweep.paths();
  std::vector<Json> values =
      VariantValues(plan.sweep, index, plan.base, rejected);
  for (size_t k = 0; k < paths.size(); ++k) {
    if (rejected != nullptr && !rejected->empty()) {
      if (values[k].is_null()) continue;  // a draw that failed
    }
    try {
      SetSpecAtPath(doc, paths[k], values[k], "sweep");
    } catch (const InputError& e) {
      if (rejected == nullptr) throw;
      if (rejected->empty()) *rejected = e.what();
    }
  }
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
  // Looked up once, not per string (each string that names no file reaches
  // the data folder).
  const std::string spec_dir =
      fs::absolute(DirName(plan.spec_file), ec).string();
  const std::string data_dir = DataDir();
  for (const std::string& s : strings) {
    if (s.empty() || s.size() > 4096) continue;
    const std::string found = ResolveSpecPath(s, spec_dir, data_dir);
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

  // The store of this folder, one writer (this process): the plan it is of
  // (as sweep.json says now) and the shard that writes it.
  const std::string plan_identity =
      ExistingPlanIdentity(o.out_dir).value_or("");
  ResultsStore store = ResultsStore::OpenForWriting(
      o.out_dir,
      {{"plan_identity", plan_identity},
       {"plan_size", std::to_string(plan.sweep.size())},
       {"paths", Json(plan.sweep.paths()).dump()},
       {"shard",
        std::to_string(o.shard_index) + "/" + std::to_string(o.shard_count)}},
      o.force);
  // Which variants the store holds a row of: only those (and, in a folder of
  // today's layout with no store yet, every one) are checked for reuse in
  // the parent; the others go straight to a worker, which resolves them.
  std::vector<bool> stored(static_cast<size_t>(plan.sweep.size()), false);
  store.ForEachIndex([&](int64_t i) {
    if (i >= 0 && i < plan.sweep.size()) stored[static_cast<size_t>(i)] = true;
  });
  const bool legacy_folders = store.Count() == 0 && HasRunFolders(o.out_dir);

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
  const bool folders = o.layout_folders;
  // The workers inherit the plan, so a task is the variant's index; each
  // resolves its variant, runs it (into a folder only with a trace or
  // --layout folders) and replies with its files' bytes, which the parent
  // stores.
  ModelCache models;
  WorkerPool pool(
      jobs,
      [&](const Json& task) -> Json {
        const int64_t index = task["index"].get<int64_t>();
        std::string rejected;
        const Json doc = VariantDocument(plan, index, &rejected);
        Json reply =
            rejected.empty()
                ? VariantRunReply(ResolveAndRun(doc, plan.spec_file, o.out_dir,
                                                &models, o.trace, folders))
                : VariantRunReply(
                      RejectedVariant(doc, rejected, o.out_dir, folders));
        // The metrics as the result's text has them (a NaN is null there),
        // which CBOR would carry as numbers.
        if (auto m = reply.find("metrics"); m != reply.end())
          NullNonFinite(&*m);
        return reply;
      },
      o.isolation.run_memory_MB);
  if (store.writer_lock_fd() >= 0) pool.CloseInWorkers(store.writer_lock_fd());
  int64_t ran = 0, skipped = 0, not_ok = 0;
  RerunReasons reruns;
  auto count = [&](const std::string& status, bool reused) {
    const bool ok = status == "ok";
    ++(reused ? skipped : ran);
    if (!ok) ++not_ok;
    progress.Done(ok);
    if (o.on_variant) o.on_variant(ran + skipped, outcome.total, ok);
  };
  // Rows are committed every commit_rows rows or commit_s: a kill -9 loses
  // at most those (they run again on resume).
  // Rows go into the store in plan order: a row waits here until no
  // variant of a lower index runs (in_flight), or until the commit. Two
  // workers' batches would otherwise interleave two runs of indices, and the
  // b-tree's pages split half full (7 % more bytes at 10^5 variants). Either
  // way a kill -9 loses exactly the rows not committed.
  struct PendingRow {
    StoredRun row;
    Json metrics;  // {"metrics": ...} of its result, for Put
  };
  std::multimap<int64_t, PendingRow> pending;
  std::set<int64_t> in_flight;  // handed to a worker, not replied yet
  auto drain = [&](bool all) {
    const int64_t below = all || in_flight.empty()
                              ? std::numeric_limits<int64_t>::max()
                              : *in_flight.begin();
    auto it = pending.begin();
    for (; it != pending.end() && it->first < below; ++it)
      store.Put(it->second.row, &it->second.metrics);
    pending.erase(pending.begin(), it);
  };
  auto flush = [&]() {
    drain(true);
    store.Commit();
  };
  auto last_commit = std::chrono::steady_clock::now();
  auto put = [&](StoredRun row, Json metrics) {
    std::string rejected;  // its draws null (the row is its error result)
    row.params =
        Json(VariantValues(plan.sweep, row.index, plan.base, &rejected)).dump();
    const int64_t index = row.index;
    pending.emplace(index, PendingRow{std::move(row), std::move(metrics)});
    drain(false);
    const auto now = std::chrono::steady_clock::now();
    if (store.pending() + static_cast<int64_t>(pending.size()) >=
            o.commit_rows ||
        std::chrono::duration<double>(now - last_commit).count() >=
            o.commit_s) {
      flush();
      last_commit = now;
    }
  };
  // What Put flattens of a result: its metrics.
  auto metrics_of = [](const Json& result) {
    Json m = Json::object();
    if (auto it = result.find("metrics"); it != result.end())
      m["metrics"] = *it;
    return m;
  };
  auto put_result = [&](int64_t index, const VariantCheck& c, RunTexts texts,
                        const Json& result, bool folder) {
    StoredRun row = StoredRunOf(c.id, result, std::move(texts), folder);
    row.index = index;
    put(std::move(row), metrics_of(result));
    count(result.value("status", "error"), false);
  };
  // A failed variant's line on stderr first clears a redrawn progress line.
  const std::string named_line = o.progress && o.progress_tty ? "\r\x1b[K" : "";
  // The limit of a variant's run: of its duration, swept or the base's.
  const std::vector<std::string> paths = plan.sweep.paths();
  const auto duration_at =
      std::find(paths.begin(), paths.end(), std::string("duration"));
  auto timeout_s = [&](int64_t index) {
    Json d = {{"duration", plan.base.value("duration", Json())}};
    std::string rejected;  // a rejected variant ends before it runs
    if (duration_at != paths.end()) {
      Json v = VariantValues(
          plan.sweep, index, plan.base,
          &rejected)[static_cast<size_t>(duration_at - paths.begin())];
      if (!v.is_null()) d["duration"] = std::move(v);
    }
    return RunTimeout_s(o.isolation.run_timeout_s, d);
  };
  // Variants per task: one until the replies tell how long a variant runs,
  // then as many as make about kBatchWork_s of work (at most kMaxBatch), so
  // a short variant costs no round trip of its own (docs/sweep.md,
  // "Isolation"); a long one still goes alone.
  int64_t batch = o.batch_variants > 0 ? o.batch_variants : 1;
  double mean_run_s = -1;
  auto learn = [&](const WorkerReply& reply) {
    if (o.batch_variants > 0 || reply.failed()) return;
    mean_run_s = mean_run_s < 0 ? reply.elapsed_s
                                : 0.8 * mean_run_s + 0.2 * reply.elapsed_s;
    batch = std::clamp<int64_t>(
        static_cast<int64_t>(kBatchWork_s / std::max(mean_run_s, 1e-6)), 1,
        kMaxBatch);
  };
  std::vector<int64_t> next;  // checked already, waiting for a worker
  // Checks variants until a batch must run (`next`); the reused and
  // rejected ones on the way are done here. While the workers run, so a
  // worker that finishes gets its next variants at once.
  auto prepare = [&]() {
    while (static_cast<int64_t>(next.size()) < batch && next_index < size) {
      const int64_t index = next_index;
      next_index += o.shard_count;
      if (!folders && !stored[static_cast<size_t>(index)] && !legacy_folders) {
        next.push_back(index);  // nothing to reuse: the worker resolves it
        continue;
      }
      std::string rejected;
      const Json doc = VariantDocument(plan, index, &rejected);
      if (!rejected.empty()) {
        // No document to look up: its `error` result again (cheap).
        VariantRun v = RejectedVariant(doc, rejected, o.out_dir, folders);
        put_result(index, v.check, std::move(v.texts), v.result, v.folder);
        continue;
      }
      // With --layout folders the folder is what resumes, as before the
      // store, which then mirrors it.
      VariantCheck c =
          CheckVariant(doc, plan.spec_file, o.out_dir, o.isolation.retry_failed,
                       &models.identities(), folders ? nullptr : &store);
      if (!c.rerun_why.empty()) reruns.Add(c.rerun_why);
      if (!c.reusable.is_null()) {
        if (folders || !c.stored || c.stored->index != index) {
          // Found in a folder (today's layout), or stored for another index
          // of the same spec: this index gets its row.
          StoredRun row;
          if (c.stored) {
            row = *c.stored;
          } else {
            row.result = DumpJson(c.reusable);
            row.timing = ReadRunTimingText(c.dir, c.reusable);
            row.folder = true;
          }
          row.index = index;
          row.id = c.id;
          row.status = c.reusable.value("status", "error");
          row.message = c.reusable.value("message", "");
          row.identity = c.reusable.value("identity", Json()).dump();
          put(std::move(row), metrics_of(c.reusable));
        }
        count(c.reusable.value("status", "error"), true);
      } else if (c.rejected) {
        // A document whose values the spec rejects is a result, not an abort.
        RunTexts texts;
        const Json result = WriteRejectedRun(folders ? c.dir : "", c.resolved,
                                             *c.rejected, c.identity, &texts);
        put_result(index, c, std::move(texts), result, folders);
      } else {
        next.push_back(index);
      }
    }
  };
  auto submit = [&]() {
    std::vector<WorkerTask> tasks;
    for (int64_t index : next) {
      tasks.push_back({{{"index", index}}, index, timeout_s(index)});
      in_flight.insert(index);
    }
    pool.SubmitBatch(std::move(tasks));
    next.clear();
  };
  // A worker holding less than a batch gets the next one, which waits in
  // its socket: it never waits for the parent between batches.
  auto room = [&]() { return pool.HasRoom(static_cast<size_t>(batch)); };
  // The reply of a worker that ran its variant: its row.
  auto store_reply = [&](WorkerReply reply) {
    in_flight.erase(reply.tag);
    if (!reply.failed()) {
      Json& r = reply.result;
      StoredRun row = StoredRunFromReply(reply.tag, r);
      const std::string status = row.status;
      Json metrics = Json::object();
      if (auto m = r.find("metrics"); m != r.end())
        metrics["metrics"] = std::move(*m);
      put(std::move(row), std::move(metrics));
      count(status, false);
      return;
    }
    // The worker died (or threw): the variant is resolved here for its
    // failed result.
    std::string rejected;
    const VariantCheck c = CheckVariant(
        VariantDocument(plan, reply.tag, &rejected), plan.spec_file, o.out_dir,
        false, &models.identities(), nullptr);
    RunTexts texts;
    const Json result = VariantResult(
        reply, folders ? c.dir : "", c.resolved, c.identity,
        named_line + VariantWhat(plan, reply.tag, c.id), true, &texts);
    put_result(reply.tag, c, std::move(texts), result, folders);
  };
  try {
    for (;;) {
      prepare();
      while (!next.empty() && room()) {
        submit();
        prepare();
      }
      if (pool.busy() == 0) break;
      WorkerReply reply = pool.Wait();
      learn(reply);
      if (!next.empty() && room()) submit();  // the worker first
      store_reply(std::move(reply));
    }
    flush();
  } catch (...) {
    // What finished is kept: a resume reuses it.
    try {
      flush();
    } catch (...) {
    }
    throw;
  }
  outcome.ran = ran;
  outcome.skipped = skipped;
  outcome.not_ok = not_ok;
  outcome.rerun = reruns.count();
  outcome.rerun_message = reruns.Message();
  return outcome;
}

}  // namespace ortholab
