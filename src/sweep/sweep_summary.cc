// The summary (WriteSweepSummary) of sweep/sweep_runner.h.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/input.h"
#include "report/identity.h"
#include "report/result.h"
#include "report/results_dir.h"
#include "report/results_store.h"
#include "sweep/sweep_plan_io.h"
#include "sweep/sweep_runner.h"

namespace ortholab {

using internal::ExistingPlanIdentity;
using internal::kSummarySchema;
using internal::MissingVariants;
using internal::PlanClash;
using internal::PlanPath;
using internal::PlanReader;
using internal::PlanRow;
using internal::ResultPath;

namespace internal {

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

}  // namespace internal

namespace {

namespace fs = std::filesystem;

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

namespace {

// One summary row: the variant's index, id, swept values and verified
// result.
struct SummaryRow {
  int64_t index = 0;
  std::string id;
  Json values;
  Json result;
};
using SummaryRows =
    std::function<void(const std::function<void(const SummaryRow&)>&)>;

// Streams `rows` (in plan order, `count` of them) into summary.csv and
// summary.json with the metric columns `keys`.
void WriteSummaryFiles(const std::string& out_dir, const Json& plan_head,
                       const std::vector<std::string>& keys, int64_t count,
                       const SummaryRows& rows) {
  const std::vector<std::string> paths =
      plan_head["paths"].get<std::vector<std::string>>();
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
  Json head = {{"schema_version", kSummarySchema},
               {"experiment", plan_head["experiment"]},
               {"paths", paths},
               {"metrics", keys},
               {"size", count}};
  if (plan_head.contains("pivot")) head["pivot"] = plan_head["pivot"];
  js << "{\"head\": " << head.dump() << ",\n\"variants\": [\n";
  int64_t i = 0;
  rows([&](const SummaryRow& row) {
    const Json& r = row.result;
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
    js << line.dump() << (++i < count ? ",\n" : "\n");
  });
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

// The summary of a folder without a store (today's layout: a result.json
// per variant, ids from the plan's rows).
// TODO(plan): goes when sweep.json has no rows; a merge then writes a store.
void WriteSummaryFromFolders(const std::string& out_dir,
                             const std::string& dest) {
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
  const std::vector<std::string> keys(metric_keys.begin(), metric_keys.end());
  // Pass 2: one row per variant, in plan order, streamed to both files.
  WriteSummaryFiles(dest, plan_head, keys, rows, [&](const auto& each) {
    PlanReader plan(out_dir);
    for (PlanRow row; plan.Next(&row);)
      each(SummaryRow{row.index, row.id, row.values,
                      VerifiedResult(out_dir, row.id)});
  });
}

}  // namespace

void WriteSweepSummary(const std::string& out_dir,
                       const std::string& dest_dir) {
  const std::string dest = dest_dir.empty() ? out_dir : dest_dir;
  if (!dest_dir.empty()) {
    std::error_code ec;
    fs::create_directories(dest, ec);
    if (ec) throw WriteError("cannot create " + dest + ": " + ec.message());
  }
  if (!ResultsStore::Exists(out_dir))
    return WriteSummaryFromFolders(out_dir, dest);
  // The plan's head (its size, paths, experiment, pivot), the rows from
  // the store: the metric columns are the union of its metric keys.
  const Json plan_head = PlanReader(out_dir).head();
  const int64_t size = plan_head.value("size", int64_t{0});
  const ResultsStore store = ResultsStore::OpenReadOnly(out_dir);
  // Every row is checked against its checksum first: a row's params or
  // status are exported as they are stored.
  store.VerifyRows();
  // Every index of the plan has its row (a shard's store alone has not).
  std::vector<std::string> missing;
  int64_t gaps = 0, at = 0;
  auto gap = [&](int64_t from, int64_t to) {
    gaps += to - from;
    for (int64_t i = from; i < to && missing.size() < 5; ++i)
      missing.push_back("index " + std::to_string(i));
  };
  store.ForEachIndex([&](int64_t i) {
    if (i >= size) return;
    gap(at, i);
    at = i + 1;
  });
  gap(at, size);
  if (gaps > 0) {
    std::string list;
    for (size_t i = 0; i < missing.size(); ++i)
      list += (i ? ", " : "") + missing[i];
    throw InputError(out_dir, "",
                     std::to_string(gaps) + " variant(s) have no result yet (" +
                         list + (gaps > 5 ? ", ..." : "") +
                         "): run the missing shards or merge them first");
  }
  const std::vector<std::string> keys = store.MetricKeys();
  WriteSummaryFiles(dest, plan_head, keys, size, [&](const auto& each) {
    store.ForEach([&](const StoredRun& run) {
      if (run.index >= size) return;
      SummaryRow row;
      row.index = run.index;
      row.id = run.id;
      row.values = Json::parse(run.params, nullptr, false);
      std::string why;
      if (!VerifyResultText(run.result, (fs::path(out_dir) / run.id).string(),
                            &row.result, &why))
        throw InputError(store.path(), "variant " + run.id,
                         "not a verified result: " + why +
                             "; run the sweep again (--force replaces it)");
      each(row);
    });
  });
}

SummaryPolicy ParseSummaryPolicy(const std::string& name) {
  if (name == "auto") return SummaryPolicy::kAuto;
  if (name == "always") return SummaryPolicy::kAlways;
  if (name == "never") return SummaryPolicy::kNever;
  throw InputError("--summaries", "",
                   "expected auto, always or never, got '" + name + "'");
}

bool WritesSummaries(SummaryPolicy policy, int64_t plan_size) {
  return policy == SummaryPolicy::kAlways ||
         (policy == SummaryPolicy::kAuto &&
          plan_size <= kAutoSummaryMaxVariants);
}

void RemoveSummaries(const std::string& out_dir) {
  for (const char* name : {"summary.json", "summary.csv"}) {
    const std::string file = (fs::path(out_dir) / name).string();
    if (::unlink(file.c_str()) != 0 && errno != ENOENT)
      throw std::runtime_error("cannot remove the stale " + file + ": " +
                               std::strerror(errno));
  }
}

}  // namespace ortholab
