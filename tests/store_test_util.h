// Results stores (results.sqlite, report/results_store.h) for the readers'
// tests: from a sweep folder of today's layout (its summary.json and run
// folders), or row by row.
#pragma once

#include <sqlite3.h>

#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "report/results_store.h"
#include "sweep/sweep_plan_io.h"
#include "test_util.h"

namespace ortholab::testing {

using TestStoreRun = StoredRun;

// Writes DIR/results.sqlite holding `runs` (replacing one there) with the
// store's own writer.
inline void WriteTestStore(const std::string& dir,
                           const std::map<std::string, std::string>& meta,
                           const std::vector<TestStoreRun>& runs) {
  Json m = Json::object();
  for (const auto& [k, v] : meta) m[k] = v;
  ResultsStore store = ResultsStore::OpenForWriting(dir, m, true);
  for (const auto& r : runs) store.Put(r);
  store.Commit();
}

// The meta a store of the sweep folder DIR (with its summary.json) has.
inline std::map<std::string, std::string> TestStoreMeta(
    const std::string& dir, const std::string& shard = "0/1") {
  const Json summary = Json::parse(ReadAll(dir + "/summary.json"));
  return {{"store_schema", "2"},
          {"result_schema", "1"},
          {"plan_identity", internal::ExistingPlanIdentity(dir).value_or("")},
          {"plan_size", summary["head"]["size"].dump()},
          {"paths", summary["head"]["paths"].dump()},
          {"shard", shard},
          {"ortholab_version", "test"}};
}

// The runs of the sweep folder DIR (today's layout, summarised), in plan
// order; `keep(index)` picks some (a shard's).
inline std::vector<TestStoreRun> TestStoreRuns(
    const std::string& dir,
    const std::function<bool(int64_t)>& keep = [](int64_t) { return true; }) {
  const Json summary = Json::parse(ReadAll(dir + "/summary.json"));
  std::vector<TestStoreRun> runs;
  for (const auto& v : summary["variants"]) {
    if (!keep(v["index"].get<int64_t>())) continue;
    TestStoreRun r;
    r.index = v["index"];
    r.id = v["id"];
    r.status = v["status"];
    r.message = v["message"];
    Json params = Json::array();
    for (const auto& p : summary["head"]["paths"])
      params.push_back(v["params"][p.get<std::string>()]);
    r.params = params.dump();
    const std::string run = dir + "/" + r.id;
    r.result = ReadAll(run + "/result.json");
    r.identity = Json::parse(r.result)["identity"].dump();
    if (std::filesystem::exists(run + "/timing.json"))
      r.timing = ReadAll(run + "/timing.json");
    r.folder = std::filesystem::exists(run + "/trace.csv");
    runs.push_back(std::move(r));
  }
  return runs;
}

// A store beside today's layout in DIR: what a sweep with a store writes.
inline void StoreFromFolders(const std::string& dir) {
  WriteTestStore(dir, TestStoreMeta(dir), TestStoreRuns(dir));
}

// Edits the compressed field (identity, result, timing) of the row of plan
// index `index` in DIR/results.sqlite by hand: `edit` gets its text and
// returns the new one, stored compressed as the writer would (the row's
// checksum then no longer matches).
inline void EditStoredField(
    const std::string& dir, int64_t index, const std::string& field,
    const std::function<std::string(const std::string&)>& edit) {
  std::string text, dict;
  {
    const ResultsStore store = ResultsStore::OpenReadOnly(dir);
    const std::optional<StoredRun> row = store.FindByIndex(index);
    ASSERT_TRUE(row.has_value());
    text = field == "result"   ? row->result
           : field == "timing" ? row->timing
                               : row->identity;
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir + "/results.sqlite").c_str(), &db), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT data FROM dicts WHERE field = ?", -1,
                               &s, nullptr),
            SQLITE_OK);
  sqlite3_bind_text(s, 1, field.c_str(), -1, SQLITE_TRANSIENT);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  dict.assign(static_cast<const char*>(sqlite3_column_blob(s, 0)),
              static_cast<size_t>(sqlite3_column_bytes(s, 0)));
  sqlite3_finalize(s);
  const std::string bytes = StoreDeflate(dict, edit(text));
  const std::string sql = "UPDATE runs SET " + field + " = ? WHERE idx = ?";
  ASSERT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr), SQLITE_OK);
  sqlite3_bind_blob(s, 1, bytes.data(), static_cast<int>(bytes.size()),
                    SQLITE_TRANSIENT);
  sqlite3_bind_int64(s, 2, index);
  ASSERT_EQ(sqlite3_step(s), SQLITE_DONE);
  ASSERT_EQ(sqlite3_changes(db), 1);
  sqlite3_finalize(s);
  sqlite3_close(db);
}

}  // namespace ortholab::testing
