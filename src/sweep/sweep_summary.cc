// The summary (WriteSweepSummary) of sweep/sweep_runner.h.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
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
#include "sweep/sweep_plan_io.h"
#include "sweep/sweep_runner.h"

namespace ortholab {

using internal::kPlanSchema;
using internal::MissingVariants;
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

}  // namespace ortholab
