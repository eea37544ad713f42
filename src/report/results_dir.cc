#include "report/results_dir.h"

#include <algorithm>
#include <filesystem>
#include <set>
#include <system_error>
#include <utility>

#include "core/error.h"
#include "core/files.h"
#include "core/input.h"
#include "experiment/runner.h"
#include "report/result.h"
#include "report/results_store.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

constexpr const char* kResultFile = "result.json";

// The fields CollectResults insists on; anything else is left to readers.
void ValidateResult(const Json& doc, const std::string& file) {
  if (!doc.is_object()) {
    throw InputError(file, "(top level)",
                     "expected a result object, got " + DescribeJson(doc));
  }
  auto experiment = doc.find("experiment");
  if (experiment == doc.end() || !experiment->is_string()) {
    throw InputError(file, "experiment",
                     experiment == doc.end() ? "missing required field"
                                             : "expected a string, got " +
                                                   DescribeJson(*experiment));
  }
  auto status = doc.find("status");
  if (status == doc.end()) {
    throw InputError(file, "status", "missing required field");
  }
  if (!status->is_string() || !IsRunStatusName(status->get<std::string>())) {
    std::string names;
    for (const auto& n : RunStatusNames())
      names += (names.empty() ? "" : ", ") + n;
    throw InputError(
        file, "status",
        "expected one of " + names + ", got " + DescribeJson(*status));
  }
  auto metrics = doc.find("metrics");
  if (metrics == doc.end()) {
    throw InputError(file, "metrics", "missing required field");
  }
  if (!metrics->is_object()) {
    throw InputError(file, "metrics",
                     "expected an object, got " + DescribeJson(*metrics));
  }
}

bool IsResultFile(const fs::path& p, std::error_code& ec) {
  return p.filename() == kResultFile && fs::is_regular_file(p, ec);
}

// Adds the run folder `dir` (holding result.json) found under a root, once
// VerifyResult holds: a result that fails is refused, naming the file.
void AddRecord(const fs::path& dir, std::string id,
               const CollectOptions& options, std::vector<ResultRecord>& out) {
  std::string file = (dir / kResultFile).generic_string();
  ValidateResult(ReadJsonFile(file), file);  // names the JSON path
  Json doc;
  std::string why;
  VerifyOptions verify;
  verify.trace_checksum = options.verify_traces;
  if (!VerifyResult(dir.string(), &doc, &why, verify)) {
    throw InputError(
        file, "",
        "not a verified result: " + why + "; rerun it, or remove the folder");
  }
  out.push_back({std::move(id), dir.generic_string(), std::move(doc)});
}

// Adds a record per row of the store in `dir` (a sweep folder): id
// "<prefix>/<variant id>", dir DIR/<id> (where its files are, if any).
void AddStoreRecords(const fs::path& dir, const std::string& prefix,
                     const CollectOptions& options,
                     std::vector<ResultRecord>& out) {
  ForEachVerifiedStoreRun(
      dir.string(), options, [&](const StoredRun& row, Json&& result) {
        ResultRecord record{prefix + "/" + row.id,
                            (dir / row.id).generic_string(), std::move(result)};
        const Json timing = Json::parse(row.timing, nullptr, false);
        if (timing.is_object() &&
            timing.value("result_content_fnv1a64", Json()) ==
                record.result.value("content_fnv1a64", Json()))
          record.timing = timing;
        out.push_back(std::move(record));
      });
}

void CollectRoot(const std::string& root, const CollectOptions& options,
                 std::vector<ResultRecord>& out) {
  const fs::path root_path(root);
  std::error_code ec;
  fs::file_status st = fs::status(root_path, ec);
  if (!fs::exists(st)) {
    throw InputError(root, "", "no such file or folder");
  }
  if (ec) throw InputError(root, "", "cannot read: " + ec.message());
  if (fs::is_regular_file(st)) {
    if (root_path.filename() != kResultFile) {
      throw InputError(root, "",
                       "expected a results folder or a result.json file");
    }
    fs::path dir = root_path.parent_path();
    if (dir.empty()) dir = ".";
    AddRecord(dir, fs::weakly_canonical(fs::absolute(dir)).filename().string(),
              options, out);
    return;
  }
  if (!fs::is_directory(st)) {
    throw InputError(root, "", "expected a results folder");
  }
  // The root itself is a sweep folder with a store: its rows (the run
  // folders beside it are its own variants').
  if (ResultsStore::Exists(root)) {
    AddStoreRecords(
        root_path,
        fs::weakly_canonical(fs::absolute(root_path)).filename().string(),
        options, out);
    return;
  }
  // The root itself is a run folder.
  if (IsResultFile(root_path / kResultFile, ec)) {
    fs::path name = fs::weakly_canonical(fs::absolute(root_path)).filename();
    AddRecord(root_path, name.string(), options, out);
  }
  fs::recursive_directory_iterator it(root_path, ec), end;
  if (ec) throw InputError(root, "", "cannot read folder: " + ec.message());
  for (; it != end; it.increment(ec)) {
    if (ec) break;
    const fs::path& p = it->path();
    // Hidden entries are not results: a merge's staging folder
    // (.<name>.merge.XXXXXX) and the like.
    if (p.filename().string().rfind('.', 0) == 0) {
      it.disable_recursion_pending();
      continue;
    }
    if (it.depth() == 0 && p.filename() == kResultFile) continue;  // above
    std::error_code dir_ec;
    if (it->is_directory(dir_ec) && ResultsStore::Exists(p.string())) {
      AddStoreRecords(p, p.lexically_relative(root_path).generic_string(),
                      options, out);
      it.disable_recursion_pending();
      continue;
    }
    std::error_code file_ec;
    if (!IsResultFile(p, file_ec)) continue;
    fs::path dir = p.parent_path();
    AddRecord(dir, dir.lexically_relative(root_path).generic_string(), options,
              out);
  }
  if (ec) throw InputError(root, "", "cannot read folder: " + ec.message());
}

}  // namespace

std::map<std::string, std::string> ForEachVerifiedStoreRun(
    const std::string& dir, const CollectOptions& options,
    const std::function<void(const StoredRun&, Json&&)>& each) {
  const std::string file = (fs::path(dir) / kStoreFileName).generic_string();
  VerifyOptions verify;
  verify.trace_checksum = options.verify_traces;
  const ResultsStore store = ResultsStore::OpenReadOnly(dir);
  store.ForEach([&](const StoredRun& row) {
    const std::string where = file + " (variant " + row.id + ")";
    Json doc = ParseJsonText(row.result, where);
    ValidateResult(doc, where);  // names the JSON path
    std::string why;
    const std::string run = (fs::path(dir) / row.id).string();
    if (!VerifyResultText(row.result, run, &doc, &why, verify) ||
        doc.value("spec_fnv1a64", Json()) != row.id)
      throw InputError(
          where, "",
          "not a verified result: " +
              (why.empty() ? "its spec is not variant " + row.id : why) +
              "; rerun the sweep (it replaces the row)");
    each(row, std::move(doc));
  });
  return store.Meta();
}

std::vector<ResultRecord> CollectResults(const std::vector<std::string>& roots,
                                         const CollectOptions& options) {
  std::vector<ResultRecord> out;
  for (const auto& root : roots) CollectRoot(root, options, out);
  // A folder reached through two roots under the same id is listed once.
  auto canonical = [](const ResultRecord& r) {
    std::error_code ec;
    fs::path p = fs::weakly_canonical(fs::absolute(r.dir), ec);
    return ec ? r.dir : p.generic_string();
  };
  std::set<std::pair<std::string, std::string>> seen;
  std::vector<ResultRecord> unique;
  for (auto& r : out) {
    if (seen.insert({r.id, canonical(r)}).second)
      unique.push_back(std::move(r));
  }
  std::sort(unique.begin(), unique.end(),
            [](const ResultRecord& a, const ResultRecord& b) {
              return a.id != b.id ? a.id < b.id : a.dir < b.dir;
            });
  return unique;
}

Json RecordTiming(const ResultRecord& record) {
  return record.timing.is_null() ? ReadRunTiming(record.dir, record.result)
                                 : record.timing;
}

void VerifySummaryPair(const std::string& summary_json_file,
                       const Json& summary) {
  const std::string text = ReadTextFile(summary_json_file, kMaxJsonBytes);
  const std::string tail = std::string("\"") + kSummaryContentKey + "\": \"";
  const size_t at = text.rfind("\n" + tail);
  const Json* own = summary.is_object() && summary.contains(kSummaryContentKey)
                        ? &summary[kSummaryContentKey]
                        : nullptr;
  if (at == std::string::npos || own == nullptr || !own->is_string() ||
      *own != Fnv1a64Hex(text.substr(0, at + 1))) {
    throw InputError(summary_json_file, kSummaryContentKey,
                     at == std::string::npos || own == nullptr
                         ? "missing: not a summary written by this version of "
                           "ortholab (run `sweep` or `merge` again to rewrite "
                           "it)"
                         : "does not match the file (edited after the "
                           "sweep?)");
  }
  const Json* named = summary.is_object() && summary.contains(kSummaryCsvKey)
                          ? &summary[kSummaryCsvKey]
                          : nullptr;
  if (named == nullptr || !named->is_object() ||
      !named->value("bytes", Json()).is_number_unsigned() ||
      !named->value("fnv1a64", Json()).is_string()) {
    throw InputError(summary_json_file, kSummaryCsvKey,
                     "missing: not a summary written by this version of "
                     "ortholab (run `sweep` or `merge` again to rewrite it)");
  }
  const std::string csv =
      (fs::path(summary_json_file).parent_path() / "summary.csv").string();
  uint64_t bytes = 0;
  const std::string hash = FileFnv1a64Hex(csv, &bytes);
  if (hash != (*named)["fnv1a64"] || bytes != (*named)["bytes"]) {
    throw InputError(summary_json_file, kSummaryCsvKey,
                     hash.empty() ? csv + " is missing"
                                  : csv +
                                        " is not the one this summary "
                                        "names (changed after the sweep)");
  }
}

const Json* FindResultValue(const Json& result, const std::string& key) {
  auto walk = [&key](const Json* node) -> const Json* {
    size_t start = 0;
    while (node != nullptr) {
      size_t dot = key.find('.', start);
      std::string part = key.substr(start, dot - start);
      if (node->is_object()) {
        auto it = node->find(part);
        node = it == node->end() ? nullptr : &*it;
      } else if (node->is_array() && !part.empty() &&
                 part.find_first_not_of("0123456789") == std::string::npos &&
                 part.size() < 10 && std::stoul(part) < node->size()) {
        node = &(*node)[std::stoul(part)];
      } else {
        node = nullptr;
      }
      if (dot == std::string::npos) break;
      start = dot + 1;
    }
    return node;
  };
  if (key.empty() || !result.is_object()) return nullptr;
  auto metrics = result.find("metrics");
  if (metrics != result.end()) {
    if (const Json* v = walk(&*metrics)) return v;
  }
  return walk(&result);
}

void ValidateResultKey(const std::string& key, const std::string& file,
                       const std::string& path) {
  bool ok = !key.empty() && key.front() != '.' && key.back() != '.' &&
            key.find("..") == std::string::npos;
  if (!ok) {
    throw InputError(file, path,
                     "expected a dotted metric key like ah or "
                     "windows.after_step.ah, got \"" +
                         key + "\"");
  }
}

}  // namespace ortholab
