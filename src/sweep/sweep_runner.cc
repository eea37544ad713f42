#include "sweep/sweep_runner.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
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
#include "report/identity.h"
#include "report/result.h"
#include "report/results_dir.h"
#include "sweep/evaluate.h"
#include "sweep/worker_pool.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

constexpr int kPlanSchema = 1;

// A line of a plan, parsed with the input limits (core/input.h), so a
// hostile one cannot exhaust the stack; discarded when it fails them.
Json ParsePlanLine(const std::string& text, const std::string& name) {
  try {
    return ParseJsonText(text, name);
  } catch (const InputError&) {
    return Json(Json::value_t::discarded);
  }
}

std::string PlanPath(const std::string& dir) {
  return (fs::path(dir) / "sweep.json").string();
}
std::string ResultPath(const std::string& dir, const std::string& id) {
  return (fs::path(dir) / id / "result.json").string();
}

// The plan on disk: enough to list every variant without the sweep spec.
// One compact line per variant, so 10,000 of them stream in and out:
//   {"head": {...},
//   "variants": [
//   {"id": ..., "index": 0, "values": [...]},
//   ...
//   ]}
// Writes the plan to *os (when given) and returns its identity: FNV-1a 64
// of the text with the head's "source" left out, so the same sweep named
// by another path (relative, absolute) is the same plan.
std::string EmitPlan(const SweepPlan& plan, std::ostream* os) {
  Json head = {{"schema_version", kPlanSchema},
               {"experiment", plan.base.value("name", "")},
               {"source", plan.file},
               {"paths", plan.sweep.paths()},
               {"size", plan.sweep.size()},
               {"base", plan.base}};
  if (!plan.pivot.is_null()) head["pivot"] = plan.pivot;
  Fnv1a64 identity;
  Json anonymous = head;
  anonymous.erase("source");
  anonymous.erase("pivot");  // how it is shown, not what runs
  identity.Update(anonymous.dump() + "\n");
  auto emit = [&](const std::string& text) {
    if (os != nullptr) *os << text;
    identity.Update(text);
  };
  if (os != nullptr) *os << "{\"head\": " << head.dump() << ",\n";
  emit("\"variants\": [\n");
  const int64_t n = plan.sweep.size();
  for (int64_t i = 0; i < n; ++i) {
    Json doc = VariantDocument(plan, i);
    // The id is of the resolved spec when it parses, of the document if not
    // (that variant will be an `error` result).
    std::string id;
    try {
      id = VariantId(ExperimentToJson(ParseExperiment(doc, plan.spec_file)));
    } catch (const InputError&) {
      id = VariantId(doc);
    }
    Json row = {
        {"index", i}, {"id", id}, {"values", VariantValues(plan.sweep, i)}};
    emit(row.dump() + (i + 1 < n ? ",\n" : "\n"));
  }
  emit("]}\n");
  return identity.Hex();
}

// The identity (as EmitPlan's) of DIR/sweep.json; nullopt when there is
// none, "" when it is not a plan.
std::optional<std::string> ExistingPlanIdentity(const std::string& dir,
                                                Json* pivot = nullptr) {
  const std::string path = PlanPath(dir);
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(path, ec))) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!in || !std::getline(in, line) || line.rfind("{\"head\": ", 0) != 0 ||
      line.back() != ',')
    return "";
  Json head = ParsePlanLine(line.substr(9, line.size() - 10), path);
  if (head.is_discarded() || !head.is_object()) return "";
  head.erase("source");
  if (pivot != nullptr) *pivot = head.value("pivot", Json());
  head.erase("pivot");
  Fnv1a64 identity;
  identity.Update(head.dump() + "\n");
  std::vector<char> buf(1 << 16);
  for (;;) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (in.gcount() > 0)
      identity.Update(buf.data(), static_cast<size_t>(in.gcount()));
    if (!in) break;
  }
  return identity.Hex();
}

[[noreturn]] void PlanClash(const std::string& dir, bool suggest_force) {
  throw InputError(
      "--out", "",
      dir +
          " holds a different sweep (its sweep.json is another plan than this "
          "one): use another --out" +
          std::string(suggest_force
                          ? ", or --force to replace that plan and its summary"
                          : ""));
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

struct PlanRow {
  int64_t index;
  std::string id;
  Json values;
};

// Streams a plan: the head, then each row, without holding them all.
class PlanReader {
 public:
  explicit PlanReader(const std::string& dir)
      : path_(PlanPath(dir)), in_(path_) {
    std::string line;
    if (!in_ || !std::getline(in_, line) || line.rfind("{\"head\": ", 0) != 0 ||
        line.back() != ',') {
      Bad();
    }
    head_ = ParsePlanLine(line.substr(9, line.size() - 10), path_);
    if (head_.is_discarded() || !head_.is_object() ||
        !head_.contains("paths") || !head_["paths"].is_array() ||
        !std::getline(in_, line) || line != "\"variants\": [")
      Bad();
  }
  const Json& head() const { return head_; }
  bool Next(PlanRow* row) {
    std::string line;
    if (!std::getline(in_, line)) Bad();
    if (line == "]}") return false;
    if (!line.empty() && line.back() == ',') line.pop_back();
    Json v = ParsePlanLine(line, path_);
    if (v.is_discarded() || !v.is_object() || !v.contains("id") ||
        !v["id"].is_string() || !v.contains("index") ||
        !v["index"].is_number_integer() || !v.contains("values") ||
        !v["values"].is_array())
      Bad();
    row->index = v["index"].get<int64_t>();
    row->id = v["id"].get<std::string>();
    row->values = v["values"];
    return true;
  }

 private:
  [[noreturn]] void Bad() const {
    throw InputError(path_, "",
                     "not a complete sweep plan written by ortholab sweep");
  }
  std::string path_;
  std::ifstream in_;
  Json head_;
};

// The error for variants that no folder holds a complete result of.
[[noreturn]] void MissingVariants(const std::string& where,
                                  const std::vector<std::string>& missing,
                                  const std::string& advice) {
  std::string list;
  for (size_t i = 0; i < missing.size() && i < 5; ++i)
    list += (i ? ", " : "") + missing[i];
  throw InputError(where, "",
                   std::to_string(missing.size()) +
                       " variant(s) have no result yet (" + list +
                       (missing.size() > 5 ? ", ..." : "") + "): " + advice);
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

// Flattens a result's metrics into "key" and "windows.<name>.<key>" scalars.
void FlattenMetrics(const Json& metrics, const std::string& prefix,
                    std::map<std::string, Json>* out) {
  if (!metrics.is_object()) return;
  for (auto it = metrics.begin(); it != metrics.end(); ++it) {
    const std::string key = prefix + it.key();
    if (it->is_object()) {
      FlattenMetrics(*it, key + ".", out);
    } else if (it->is_number() || it->is_boolean() || it->is_null() ||
               it->is_string()) {
      (*out)[key] = *it;
    }
  }
}

std::string CsvCell(const Json& v) {
  if (v.is_null()) return "";
  std::string s = v.is_string() ? v.get<std::string>() : v.dump();
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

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
  const std::vector<Json> values = VariantValues(plan.sweep, index);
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
  Json base_doc;
  if (doc.contains("base")) {
    // A sweep file: {"base": "EXP.json", "sweep": {...}}.
    JsonReader r(doc, file, "");
    std::string base = r.RequiredString("base");
    if (const Json* s = r.Optional("sweep"); s != nullptr) sweep_json = *s;
    if (const Json* p = r.Optional("pivot"); p != nullptr) plan.pivot = *p;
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
  if (plan.sweep.paths().empty()) {
    throw InputError(file, "sweep",
                     "no axis to sweep: add a `sweep` object or --grid/--zip");
  }
  if (!plan.pivot.is_null()) CheckPivotHint(plan.pivot, file, plan.sweep);
  return plan;
}

Json VariantDocument(const SweepPlan& plan, int64_t index) {
  Json doc = plan.document;
  std::vector<std::string> paths = plan.sweep.paths();
  std::vector<Json> values = VariantValues(plan.sweep, index);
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

  std::vector<int64_t> mine;
  for (int64_t i = o.shard_index; i < plan.sweep.size(); i += o.shard_count)
    mine.push_back(i);
  SweepOutcome outcome;
  outcome.total = static_cast<int64_t>(mine.size());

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
  };
  // A failed variant's line on stderr first clears a redrawn progress line.
  const std::string named_line = o.progress && o.progress_tty ? "\r\x1b[K" : "";
  size_t k = 0;
  // Checks variants until one must run (`next`); the reused and rejected
  // ones on the way are done here. While the workers run, so a worker that
  // finishes gets its next variant at once.
  auto prepare = [&]() {
    while (!next && k < mine.size()) {
      const int64_t index = mine[k++];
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

namespace {

// The verified result.json of variant `id`; else an InputError naming it.
Json VerifiedResult(const std::string& out_dir, const std::string& id) {
  Json r;
  std::string why;
  if (!VerifyResult((fs::path(out_dir) / id).string(), &r, &why))
    throw InputError(ResultPath(out_dir, id), "",
                     "not a verified result: " + why +
                         "; remove its folder and run the sweep again");
  return r;
}

}  // namespace

void WriteSweepSummary(const std::string& out_dir) {
  // Pass 1: which results exist, and the union of metric keys.
  std::set<std::string> metric_keys;
  std::vector<std::string> missing;
  int64_t rows = 0;
  Json plan_head;
  {
    PlanReader plan(out_dir);
    plan_head = plan.head();
    for (PlanRow row; plan.Next(&row); ++rows) {
      std::error_code ec;
      if (!fs::is_regular_file(ResultPath(out_dir, row.id), ec)) {
        missing.push_back(row.id);
        continue;
      }
      std::map<std::string, Json> flat;
      FlattenMetrics(
          VerifiedResult(out_dir, row.id).value("metrics", Json::object()), "",
          &flat);
      for (const auto& kv : flat) metric_keys.insert(kv.first);
    }
  }
  if (!missing.empty())
    MissingVariants(out_dir, missing,
                    "run the missing shards or merge them first");
  const std::vector<std::string> paths =
      plan_head["paths"].get<std::vector<std::string>>();
  const std::vector<std::string> keys(metric_keys.begin(), metric_keys.end());

  // Pass 2: one row per variant, in plan order, streamed to both files.
  // The pair is committed summary.json out first, summary.csv in, then
  // summary.json naming summary.csv's checksum: a summary.json present is
  // the pair, and readers verify it (VerifySummaryPair).
  const std::string csv_path = (fs::path(out_dir) / "summary.csv").string();
  const std::string json_path = (fs::path(out_dir) / "summary.json").string();
  AtomicFileWriter csv_file(csv_path);
  AtomicFileWriter json_file(json_path);
  std::ostream& csv = csv_file.stream();
  std::ostream& js = json_file.stream();
  csv << "index,id";
  for (const auto& p : paths) csv << "," << CsvCell(p);
  csv << ",status,message";
  for (const auto& k : keys) csv << "," << CsvCell(k);
  csv << "\n";
  Json head = {{"schema_version", kPlanSchema},
               {"experiment", plan_head["experiment"]},
               {"paths", paths},
               {"metrics", keys},
               {"size", rows}};
  if (plan_head.contains("pivot")) head["pivot"] = plan_head["pivot"];
  js << "{\"head\": " << head.dump() << ",\n\"variants\": [\n";
  PlanReader plan(out_dir);
  int64_t i = 0;
  for (PlanRow row; plan.Next(&row); ++i) {
    Json r = VerifiedResult(out_dir, row.id);
    std::map<std::string, Json> flat;
    FlattenMetrics(r.value("metrics", Json::object()), "", &flat);
    csv << row.index << "," << row.id;
    Json params = Json::object();
    for (size_t k = 0; k < paths.size(); ++k) {
      csv << "," << CsvCell(row.values[k]);
      params[paths[k]] = row.values[k];
    }
    csv << "," << CsvCell(r["status"]) << ","
        << CsvCell(r.value("message", ""));
    Json metrics = Json::object();
    for (const auto& k : keys) {
      auto it = flat.find(k);
      Json v = it == flat.end() ? Json(nullptr) : it->second;
      csv << "," << CsvCell(v);
      metrics[k] = v;
    }
    csv << "\n";
    Json line = {{"index", row.index},
                 {"id", row.id},
                 {"params", params},
                 {"status", r["status"]},
                 {"message", r.value("message", "")},
                 {"metrics", metrics}};
    js << line.dump() << (i + 1 < rows ? ",\n" : "\n");
  }
  csv_file.Flush();
  js << "],\n\"" << kSummaryCsvKey << "\": "
     << Json({{"bytes", csv_file.bytes()}, {"fnv1a64", csv_file.Fnv1a64Hex()}})
            .dump()
     << ",\n";
  // Last, the checksum of every byte before it (VerifySummaryPair).
  json_file.Flush();
  js << "\"" << kSummaryContentKey << "\": \"" << json_file.Fnv1a64Hex()
     << "\"}\n";
  if (::unlink(json_path.c_str()) != 0 && errno != ENOENT)
    throw std::runtime_error("cannot remove the stale " + json_path + ": " +
                             std::strerror(errno));
  csv_file.Commit();
  json_file.Commit();
}

namespace {

// Refuses results of one merge built from different inputs: every input an
// identity names (a file, a plugin, the build, MuJoCo) has one value across
// all results, and the results of one variant have one identity.
class SameInputs {
 public:
  void Add(const Json& result, const std::string& dir, const std::string& id) {
    const Json identity = result.value("identity", Json());
    if (auto it = variants_.find(id); it != variants_.end()) {
      if (it->second.first != identity) {
        const std::vector<std::string> why =
            IdentityDifferences(it->second.first, identity);
        Refuse(dir, it->second.second, "variant " + id + ": " + why.front());
      }
    } else {
      variants_.emplace(id, std::make_pair(identity, dir));
    }
    if (!identity.is_object()) {
      Input("the identity (a result of an older ortholab has none)", nullptr,
            dir);
      return;
    }
    for (const char* kind : {"files", "plugins"}) {
      const Json& map = identity.value(kind, Json::object());
      if (!map.is_object()) continue;
      for (auto it = map.begin(); it != map.end(); ++it)
        Input((kind[0] == 'p' ? "plugin " : "") + it.key(), *it, dir);
    }
    Input("the ortholab build", identity.value("ortholab", Json()), dir);
    Input("the MuJoCo version", identity.value("mujoco", Json()), dir);
  }

 private:
  void Input(const std::string& name, const Json& value,
             const std::string& dir) {
    auto [it, added] = inputs_.emplace(name, std::make_pair(value, dir));
    if (!added && it->second.first != value)
      Refuse(dir, it->second.second, name + " differs");
  }
  [[noreturn]] static void Refuse(const std::string& dir,
                                  const std::string& other,
                                  const std::string& what) {
    throw InputError(dir, "",
                     "built from different inputs than " + other + " (" + what +
                         "): the shards of one sweep must run on the same "
                         "files and build; rerun the stale one, nothing was "
                         "merged");
  }
  std::map<std::string, std::pair<Json, std::string>> inputs_;    // name
  std::map<std::string, std::pair<Json, std::string>> variants_;  // id
};

std::string WithoutTrailingSlashes(std::string path) {
  while (path.size() > 1 && path.back() == '/') path.pop_back();
  return path;
}

// Copies the variants `source` picks (input index per plan row, -1: none)
// into `dest`, then the plan and the summary.
void WriteMerged(const std::vector<std::string>& inputs,
                 const std::vector<int>& source, const std::string& plan_text,
                 bool plan_present, const std::string& dest) {
  RemoveOrphanTemporaries(dest);
  PlanReader plan(inputs[0]);
  size_t k = 0;
  for (PlanRow row; plan.Next(&row); ++k) {
    if (source[k] < 0) continue;
    CopyRunFolder((fs::path(inputs[source[k]]) / row.id).string(),
                  (fs::path(dest) / row.id).string());
  }
  if (!plan_present) WriteFileAtomic(PlanPath(dest), plan_text);
  WriteSweepSummary(dest);
}

}  // namespace

namespace {

// The staging folders (PREFIX + 6 characters of mkdtemp) of earlier merges
// into the same folder that were killed before their rename: hidden, so no
// reader lists them, and removed here so they do not pile up.
void RemoveStaleStaging(const fs::path& parent, const std::string& prefix) {
  std::error_code ec;
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end;
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() != prefix.size() + 6 || name.rfind(prefix, 0) != 0 ||
        !it->is_directory(ec) || it->is_symlink(ec))
      continue;
    std::error_code rm;
    fs::remove_all(it->path(), rm);
    if (rm)
      throw std::runtime_error("cannot remove the stale " +
                               it->path().string() + ": " + rm.message());
  }
}

}  // namespace

void MergeSweeps(const std::vector<std::string>& inputs,
                 const std::string& out_dir_arg) {
  if (inputs.empty())
    throw InputError("", "merge", "expected at least one input folder");
  const std::string out_dir = WithoutTrailingSlashes(out_dir_arg);
  // Every check before anything is written: one plan, a complete result of
  // every variant somewhere.
  const std::string plan_text = ReadTextFile(PlanPath(inputs[0]));
  PlanReader(inputs[0]).head();  // throws when it is not a plan
  const std::string identity = ExistingPlanIdentity(inputs[0]).value_or("");
  for (size_t i = 1; i < inputs.size(); ++i) {
    ReadTextFile(PlanPath(inputs[i]));  // a missing plan names its file
    if (ExistingPlanIdentity(inputs[i]).value_or("") != identity) {
      throw InputError(PlanPath(inputs[i]), "",
                       "a different sweep than " + PlanPath(inputs[0]) +
                           " (the shards of one sweep share one plan)");
    }
  }
  const std::optional<std::string> dest_plan = ExistingPlanIdentity(out_dir);
  if (dest_plan && *dest_plan != identity) PlanClash(out_dir, false);
  std::vector<int> source;
  std::vector<std::string> missing;
  {
    PlanReader plan(inputs[0]);
    SameInputs same;
    for (PlanRow row; plan.Next(&row);) {
      int from = -1;
      const std::string at_dest = (fs::path(out_dir) / row.id).string();
      const Json kept = ReadCompleteRunById(at_dest, row.id);
      const bool present = !kept.is_null();
      if (present) same.Add(kept, at_dest, row.id);
      for (size_t i = 0; i < inputs.size(); ++i) {
        const std::string dir = (fs::path(inputs[i]) / row.id).string();
        const Json r = ReadCompleteRunById(dir, row.id);
        if (r.is_null()) continue;
        same.Add(r, dir, row.id);
        if (!present && from < 0) from = static_cast<int>(i);
      }
      if (!present && from < 0) missing.push_back(row.id);
      source.push_back(from);
    }
  }
  if (!missing.empty())
    MissingVariants(out_dir, missing,
                    "run the missing shards first; nothing was merged");

  std::error_code ec;
  if (fs::exists(fs::symlink_status(out_dir, ec))) {
    // Into an existing folder (or in place): only complete run folders are
    // added, each in the run-folder order, then the plan and the summary.
    WriteMerged(inputs, source, plan_text, dest_plan.has_value(), out_dir);
    return;
  }
  // Into a new folder: built beside it and renamed into place at the end,
  // so a failed merge leaves nothing.
  fs::path parent = fs::path(out_dir).parent_path();
  if (parent.empty()) parent = ".";
  fs::create_directories(parent, ec);
  if (ec)
    throw std::runtime_error("cannot create " + parent.string() + ": " +
                             ec.message());
  const std::string prefix =
      "." + fs::path(out_dir).filename().string() + ".merge.";
  RemoveStaleStaging(parent, prefix);
  std::string staging = (parent / (prefix + "XXXXXX")).string();
  if (::mkdtemp(staging.data()) == nullptr)
    throw std::runtime_error("cannot create a folder in " + parent.string() +
                             ": " + std::strerror(errno));
  // mkdtemp makes it 0700; a merged folder gets the mode mkdir would give.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::chmod(staging.c_str(), 0777 & ~mask);
  try {
    WriteMerged(inputs, source, plan_text, false, staging);
    if (std::rename(staging.c_str(), out_dir.c_str()) != 0)
      throw std::runtime_error("cannot rename into " + out_dir + ": " +
                               std::strerror(errno));
  } catch (...) {
    fs::remove_all(staging, ec);
    throw;
  }
}

}  // namespace ortholab
