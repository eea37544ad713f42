// Test helper: edits a row of a results store in place (its result bytes
// changed, the checksum kept), as a user or a disk might.
#pragma once

#include <gtest/gtest.h>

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

}  // namespace ortholab::testing
