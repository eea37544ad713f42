#include "sweep/sweep_runner.h"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "core/files.h"
#include "core/json_path.h"
#include "core/paths.h"
#include "experiment/runner.h"
#include "report/result.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

constexpr int kPlanSchema = 1;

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
void WritePlan(const SweepPlan& plan, const std::string& dir) {
  AtomicFileWriter file(PlanPath(dir));
  std::ostream& os = file.stream();
  Json head = {{"schema_version", kPlanSchema},
               {"experiment", plan.base.value("name", "")},
               {"source", plan.file},
               {"paths", plan.sweep.paths()},
               {"size", plan.sweep.size()},
               {"base", plan.base}};
  os << "{\"head\": " << head.dump() << ",\n\"variants\": [\n";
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
    os << row.dump() << (i + 1 < n ? ",\n" : "\n");
  }
  os << "]}\n";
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
    head_ = Json::parse(line.substr(9, line.size() - 10), nullptr, false);
    if (head_.is_discarded() || !std::getline(in_, line) ||
        line != "\"variants\": [")
      Bad();
  }
  const Json& head() const { return head_; }
  bool Next(PlanRow* row) {
    std::string line;
    if (!std::getline(in_, line)) Bad();
    if (line == "]}") return false;
    if (!line.empty() && line.back() == ',') line.pop_back();
    Json v = Json::parse(line, nullptr, false);
    if (v.is_discarded() || !v.contains("id")) Bad();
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

// A complete result of exactly this spec, or nothing.
bool HasCompleteResult(const std::string& path, const Json& resolved_spec) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return false;
  Json r = Json::parse(ReadTextFile(path), nullptr, false);
  return !r.is_discarded() && r.contains("status") &&
         r.value("spec", Json()) == resolved_spec;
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

// Models by file, loaded once and shared read-only by every run.
class ModelCache {
 public:
  const mjModel* Get(const ExperimentSpec& spec) {
    std::lock_guard<std::mutex> lock(mu_);
    ModelPtr& m = models_[spec.model_path];
    if (!m) m = LoadExperimentModel(spec);
    return m.get();
  }

 private:
  std::mutex mu_;
  std::map<std::string, ModelPtr> models_;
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
      ApplyOverrides(ParseExperiment(base_doc, plan.spec_file), assignments);
  plan.base = ExperimentToJson(base);
  if (!plan.sweep.paths().empty())
    ValidateSweepPaths(plan.sweep, plan.base, file);
  if (!shell.paths().empty()) ValidateSweepPaths(shell, plan.base, "--grid");
  for (const auto& g : grid) AddShellAxis(g, "--grid", false, &plan.sweep);
  for (const auto& z : zip) AddShellAxis(z, "--zip", true, &plan.sweep);
  if (plan.sweep.paths().empty()) {
    throw InputError(file, "sweep",
                     "no axis to sweep: add a `sweep` object or --grid/--zip");
  }
  return plan;
}

Json VariantDocument(const SweepPlan& plan, int64_t index) {
  Json doc = plan.base;
  std::vector<std::string> paths = plan.sweep.paths();
  std::vector<Json> values = VariantValues(plan.sweep, index);
  for (size_t k = 0; k < paths.size(); ++k)
    SetSpecAtPath(doc, paths[k], values[k], "sweep");
  return doc;
}

SweepOutcome RunSweep(const SweepPlan& plan, const SweepOptions& o) {
  if (o.shard_count < 1 || o.shard_index < 0 ||
      o.shard_index >= o.shard_count) {
    throw InputError("", "--shard", "expected K/N with 0 <= K < N");
  }
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec)
    throw std::runtime_error("cannot create " + o.out_dir + ": " +
                             ec.message());
  WritePlan(plan, o.out_dir);

  std::vector<int64_t> mine;
  for (int64_t i = o.shard_index; i < plan.sweep.size(); i += o.shard_count)
    mine.push_back(i);
  SweepOutcome outcome;
  outcome.total = static_cast<int64_t>(mine.size());

  int jobs = o.jobs > 0 ? o.jobs
                        : static_cast<int>(std::thread::hardware_concurrency());
  jobs = std::max(1, std::min<int>(jobs, std::max<int64_t>(1, outcome.total)));
  Progress progress(outcome.total, o.progress, o.progress_tty);
  ModelCache models;
  std::atomic<size_t> next{0};
  std::atomic<int64_t> ran{0}, skipped{0}, not_ok{0};
  std::mutex error_mu;
  std::string fatal;

  auto work = [&]() {
    for (size_t k = next++; k < mine.size(); k = next++) {
      const int64_t index = mine[k];
      Json doc = VariantDocument(plan, index);
      bool ok = false;
      try {
        ExperimentSpec spec;
        std::string id;
        std::optional<InputError> bad;
        try {
          spec = ParseExperiment(doc, plan.spec_file);
          id = VariantId(ExperimentToJson(spec));
        } catch (const InputError& e) {
          bad = e;
          id = VariantId(doc);
        }
        const std::string dir = (fs::path(o.out_dir) / id).string();
        const std::string result_path = ResultPath(o.out_dir, id);
        if (!bad && HasCompleteResult(result_path, ExperimentToJson(spec))) {
          Json r = Json::parse(ReadTextFile(result_path));
          ok = r["status"] == "ok";
          ++skipped;
          if (!ok) ++not_ok;
          progress.Done(ok);
          continue;
        }
        fs::create_directories(dir);
        if (bad) {
          // A variant whose values the spec rejects is a row, not an abort.
          Json r = {{"schema_version", kResultSchemaVersion},
                    {"experiment", doc.value("name", "")},
                    {"spec", doc},
                    {"status", "error"},
                    {"message", bad->what()},
                    {"metrics", Json::object()},
                    {"steps", 0},
                    {"sim_time_s", 0.0},
                    {"versions", VersionsJson()}};
          WriteFileAtomic(result_path, DumpJson(r));
        } else {
          RunOutput out;
          try {
            out = RunExperiment(spec, models.Get(spec));
          } catch (const InputError& e) {
            out.status = RunStatus::kError;
            out.message = e.what();
            out.metrics = Json::object();
          }
          if (o.trace)
            WriteFileAtomic((fs::path(dir) / "trace.csv").string(),
                            TraceCsv(out.trace));
          WriteFileAtomic((fs::path(dir) / "timing.json").string(),
                          DumpJson(TimingJson(out)));
          WriteFileAtomic(result_path, DumpJson(ResultJson(spec, out)));
          ok = out.status == RunStatus::kOk;
        }
        ++ran;
        if (!ok) ++not_ok;
        progress.Done(ok);
      } catch (const std::exception& e) {
        // I/O failure: stop every worker, report once.
        std::lock_guard<std::mutex> lock(error_mu);
        if (fatal.empty()) fatal = e.what();
        next = mine.size();
      }
    }
  };
  std::vector<std::thread> threads;
  for (int t = 1; t < jobs; ++t) threads.emplace_back(work);
  work();
  for (auto& t : threads) t.join();
  if (!fatal.empty()) throw std::runtime_error(fatal);
  outcome.ran = ran;
  outcome.skipped = skipped;
  outcome.not_ok = not_ok;
  return outcome;
}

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
      std::string path = ResultPath(out_dir, row.id);
      std::error_code ec;
      if (!fs::is_regular_file(path, ec)) {
        missing.push_back(row.id);
        continue;
      }
      std::map<std::string, Json> flat;
      FlattenMetrics(ReadJsonFile(path).value("metrics", Json::object()), "",
                     &flat);
      for (const auto& kv : flat) metric_keys.insert(kv.first);
    }
  }
  if (!missing.empty()) {
    std::string list;
    for (size_t i = 0; i < missing.size() && i < 5; ++i)
      list += (i ? ", " : "") + missing[i];
    throw InputError(out_dir, "",
                     std::to_string(missing.size()) +
                         " variant(s) have no result yet (" + list +
                         (missing.size() > 5 ? ", ..." : "") +
                         "): run the missing shards or merge them first");
  }
  const std::vector<std::string> paths =
      plan_head["paths"].get<std::vector<std::string>>();
  const std::vector<std::string> keys(metric_keys.begin(), metric_keys.end());

  // Pass 2: one row per variant, in plan order, streamed to both files.
  AtomicFileWriter csv_file((fs::path(out_dir) / "summary.csv").string());
  AtomicFileWriter json_file((fs::path(out_dir) / "summary.json").string());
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
  js << "{\"head\": " << head.dump() << ",\n\"variants\": [\n";
  PlanReader plan(out_dir);
  int64_t i = 0;
  for (PlanRow row; plan.Next(&row); ++i) {
    Json r = ReadJsonFile(ResultPath(out_dir, row.id));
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
  js << "]}\n";
  csv_file.Commit();
  json_file.Commit();
}

void MergeSweeps(const std::vector<std::string>& inputs,
                 const std::string& out_dir) {
  if (inputs.empty())
    throw InputError("", "merge", "expected at least one input folder");
  const std::string plan_text = ReadTextFile(PlanPath(inputs[0]));
  for (size_t i = 1; i < inputs.size(); ++i) {
    if (ReadTextFile(PlanPath(inputs[i])) != plan_text) {
      throw InputError(PlanPath(inputs[i]), "",
                       "a different sweep than " + PlanPath(inputs[0]) +
                           " (the shards of one sweep share one plan)");
    }
  }
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec)
    throw std::runtime_error("cannot create " + out_dir + ": " + ec.message());
  PlanReader plan(inputs[0]);
  for (PlanRow row; plan.Next(&row);) {
    const std::string dest = ResultPath(out_dir, row.id);
    if (fs::is_regular_file(dest, ec))
      continue;  // already here (or merging in place)
    for (const auto& in : inputs) {
      const std::string src = ResultPath(in, row.id);
      if (!fs::is_regular_file(src, ec)) continue;
      fs::create_directories(fs::path(dest).parent_path());
      WriteFileAtomic(dest, ReadTextFile(src));
      break;
    }
  }
  WriteFileAtomic(PlanPath(out_dir), plan_text);
  WriteSweepSummary(out_dir);
}

}  // namespace ortholab
