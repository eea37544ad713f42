// Results stores (results.sqlite, report/results_store.h) for the readers'
// tests: from a sweep folder of today's layout (its summary.json and run
// folders), or row by row.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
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
  return {{"store_schema", "1"},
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

}  // namespace ortholab::testing
