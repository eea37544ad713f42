// Test helper: edits a row of a results store in place (its result bytes
// changed, the checksum kept), as a user or a disk might.
#pragma once

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <string>

#include "report/results_store.h"

namespace ortholab::testing {

// Inserts "1" before the value of the first `"KEY": ` in the result.json
// bytes of row `id` of the store in `dir` (its meta kept).
inline void EditStoredMetric(const std::string& dir, const std::string& id,
                             const std::string& key) {
  Json meta = Json::object();
  for (const auto& [k, v] : ResultsStore::OpenReadOnly(dir).Meta()) meta[k] = v;
  ResultsStore store = ResultsStore::OpenForWriting(dir, meta);
  std::optional<StoredRun> row = store.FindById(id);
  ASSERT_TRUE(row.has_value()) << id;
  const std::string field = "\"" + key + "\": ";
  const size_t at = row->result.find(field);
  ASSERT_NE(at, std::string::npos) << key;
  row->result.insert(at + field.size(), "1");
  store.Put(*row);
  store.Commit();
}

// Runs one SQL statement on the store in `dir` behind the store's back (no
// checksum updated) and expects it to change exactly one row.
inline void ExecOnStore(const std::string& dir, const std::string& statement) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir + "/" + kStoreFileName).c_str(), &db), SQLITE_OK);
  const int rc = sqlite3_exec(db, statement.c_str(), nullptr, nullptr, nullptr);
  const int changed = sqlite3_changes(db);
  sqlite3_close(db);
  ASSERT_EQ(rc, SQLITE_OK) << statement;
  ASSERT_EQ(changed, 1) << statement;
}

}  // namespace ortholab::testing
