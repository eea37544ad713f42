// Finding and loading the result.json files under one or more results
// folders, for `table` and `check`. Deterministic: the same folders give the
// same records in the same order.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "report/results_store.h"

namespace ortholab {

struct ResultRecord {
  // Path of the run folder relative to the root it was found under, with '/'
  // separators: "paper_a/t1_adaptive", "spring_1dof_impedance". When the root
  // is itself a run folder, its own folder name.
  std::string id;
  // The run folder as found: the root joined with the relative path.
  std::string dir;
  // The parsed result.json (schema in report/result.h).
  Json result;
  // A store's timing.json document when it belongs to the result; null
  // otherwise (a run folder's timing.json is read from `dir`: RecordTiming).
  Json timing = Json();
};

// Every result.json under each root, recursively, at any depth; a root may be
// a run folder itself, a folder of run folders, or a result.json file. Only
// regular files named exactly "result.json" count, so the temporaries of an
// atomic write (result.json.tmp.<host>.<pid>.<random>, core/files.h) and
// other *.tmp.* files are ignored. Sorted by id, then dir; a run folder reached
// through two roots under the same id is listed once.
//
// Hidden folders and files (a name starting with '.') below a root are
// skipped: a killed merge's staging folder holds no rows.
//
// Throws InputError naming the root if it does not exist or cannot be read,
// and naming the file (and JSON path, e.g. "status") if a result.json is not
// valid JSON or lacks the fields every result has: an object with a string
// "experiment", a "status" of RunStatusNames() (experiment/runner.h) and a
// "metrics" object; and naming the file and why when VerifyResult fails on
// it (a checksum that does not match, a missing or changed trace): such a
// result is never shown (exit 2).
// A folder holding a results store (results.sqlite: a sweep or shard
// folder) yields one record per row instead, in index order: id
// "<relative dir>/<variant id>" (the root's own name when the root is the
// sweep folder), dir the variant's folder DIR/<id> (its trace, if any), each
// result verified as a result.json is (InputError naming the store and the
// variant otherwise); the folders below it are not searched.
struct CollectOptions {
  bool verify_traces = false;  // hash each trace.csv (readers that plot it)
};
std::vector<ResultRecord> CollectResults(const std::vector<std::string>& roots,
                                         const CollectOptions& options = {});

// Calls `each` with every row of DIR's results store, in index order (one
// row in memory at a time), and its result verified as CollectResults
// verifies a result.json (the trace it names looked for in DIR/<id>/; its
// spec is the row's variant id); returns the store's meta. Throws
// InputError naming the store and the variant for a row that fails, and as
// ResultsStore::OpenReadOnly for a file that is not a store.
std::map<std::string, std::string> ForEachVerifiedStoreRun(
    const std::string& dir, const CollectOptions& options,
    const std::function<void(const StoredRun&, Json&&)>& each);

// A sweep's summary.json names the summary.csv beside it under this key:
// {"bytes": N, "fnv1a64": H}; then, on the last line, its own checksum:
// "content_fnv1a64": FNV-1a 64 of every byte of the file before that line
// (docs/sweep.md).
inline constexpr const char* kSummaryCsvKey = "summary_csv";
inline constexpr const char* kSummaryContentKey = "content_fnv1a64";

// Throws InputError(summary_json_file, "content_fnv1a64" or "summary_csv",
// ...) unless the file's bytes match its own checksum (not edited) and the
// summary.csv beside it is the one `summary` (its parsed document) names:
// the pair is read together or not at all.
// The record's timing.json document: its store row's, else the run
// folder's when it belongs to the result (ReadRunTiming); null if none.
Json RecordTiming(const ResultRecord& record);

void VerifySummaryPair(const std::string& summary_json_file,
                       const Json& summary);

// The value at the dotted key `key` ("ah", "windows.after_step.ah"; array
// elements by index) in the result's "metrics" object or, if it is not there,
// in the result itself ("status", "steps", "spec.controller.kd"). nullptr when
// neither has it. A JSON null is returned as a pointer to null.
const Json* FindResultValue(const Json& result, const std::string& key);

// Checks that `key` is a dotted key with non-empty components; throws
// InputError(file, path, ...) otherwise.
void ValidateResultKey(const std::string& key, const std::string& file,
                       const std::string& path);

}  // namespace ortholab
