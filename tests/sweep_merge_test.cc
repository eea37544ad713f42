// The merge of shard stores (sweep/sweep_merge.cc): their rows combined
// into the output's store; a store of another plan or built from other
// inputs refused, named, nothing written. (The merge of run folders:
// sweep_summary_test.cc.)
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"
#include "report/result.h"
#include "report/results_store.h"
#include "store_test_util.h"
#include "sweep/sweep_runner.h"
#include "sweep_test_fixture.h"
#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using testing::Contains;
using testing::ReadAll;
using testing::TestStoreMeta;
using testing::TestStoreRun;
using testing::TestStoreRuns;
using testing::WhatOf;
using testing::WriteTestStore;

class SweepMergeTest : public testing::SweepRunnerTest {
 protected:
  void SetUp() override {
    SweepRunnerTest::SetUp();
    Run("s", 2);
    testing::StoreFromFolders(dir_.File("s"));
  }
  // Shard k of 2 of `s`: its plan, store and run folders (--layout
  // folders); `edit` changes its rows before they are stored.
  std::string Shard(
      int k, const std::function<void(std::vector<TestStoreRun>&)>& edit =
                 [](std::vector<TestStoreRun>&) {}) {
    const std::string dir = dir_.File("shard" + std::to_string(k));
    fs::create_directories(dir);
    fs::copy_file(dir_.File("s/sweep.json"), dir + "/sweep.json",
                  fs::copy_options::overwrite_existing);
    std::vector<TestStoreRun> runs =
        TestStoreRuns(dir_.File("s"), [k](int64_t i) { return i % 2 == k; });
    for (const auto& r : runs)
      fs::copy(
          dir_.File("s/" + r.id), dir + "/" + r.id,
          fs::copy_options::recursive | fs::copy_options::overwrite_existing);
    edit(runs);
    WriteTestStore(dir, TestStoreMeta(dir_.File("s"), std::to_string(k) + "/2"),
                   runs);
    return dir;
  }
  // Every row of DIR's store: (index, id, result bytes).
  static std::vector<std::string> Rows(const std::string& dir) {
    std::vector<std::string> rows;
    ResultsStore::OpenReadOnly(dir).ForEach([&](const StoredRun& r) {
      rows.push_back(std::to_string(r.index) + " " + r.id + " " + r.result);
    });
    return rows;
  }
};

TEST_F(SweepMergeTest, ShardStoresMergeIntoTheWholeSweepsStore) {
  const std::string a = Shard(0), b = Shard(1);
  MergeSweeps({a, b}, dir_.File("m"));
  EXPECT_EQ(Rows(dir_.File("m")), Rows(dir_.File("s")));
  EXPECT_EQ(ResultsStore::OpenReadOnly(dir_.File("m")).Meta().at("shard"),
            "0/1");
  EXPECT_EQ(ReadAll(dir_.File("m/summary.csv")),
            ReadAll(dir_.File("s/summary.csv")));
  // Merging again in place adds nothing and changes nothing.
  MergeSweeps({a, b, dir_.File("m")}, dir_.File("m"));
  EXPECT_EQ(Rows(dir_.File("m")), Rows(dir_.File("s")));
}

TEST_F(SweepMergeTest, RefusesAStoreOfAnotherPlanNamingIt) {
  const std::string a = Shard(0), b = Shard(1);
  std::map<std::string, std::string> meta = TestStoreMeta(dir_.File("s"));
  meta["plan_identity"] = "0123456789abcdef";
  WriteTestStore(b, meta, TestStoreRuns(dir_.File("s"), [](int64_t i) {
                   return i % 2 == 1;
                 }));
  const std::string what = WhatOf([&] { MergeSweeps({a, b}, dir_.File("m")); });
  EXPECT_TRUE(Contains(what, b + "/results.sqlite: meta.plan_identity"))
      << what;
  EXPECT_TRUE(Contains(what, "another sweep")) << what;
  EXPECT_FALSE(fs::exists(dir_.File("m")));
}

TEST_F(SweepMergeTest, RefusesAStoreBuiltFromAnotherIdentityNamingIt) {
  const std::string a = Shard(0);
  std::string id;
  const std::string b = Shard(1, [&id](std::vector<TestStoreRun>& runs) {
    // One row as another build would have written it, sealed again.
    Json r = Json::parse(runs[0].result);
    r["identity"]["ortholab"] = "another build";
    r.erase("content_fnv1a64");
    runs[0].result = SealRunTexts(r, nullptr).result;
    runs[0].identity = r["identity"].dump();
    id = runs[0].id;
  });
  const std::string what = WhatOf([&] { MergeSweeps({a, b}, dir_.File("m")); });
  EXPECT_TRUE(Contains(what, b + "/results.sqlite (variant " + id + ")"))
      << what;
  EXPECT_TRUE(Contains(what, "the ortholab build differs")) << what;
  EXPECT_FALSE(fs::exists(dir_.File("m")));
}

TEST_F(SweepMergeTest, RefusesShardsThatMissAVariant) {
  const std::string a = Shard(0);
  const std::string b =
      Shard(1, [](std::vector<TestStoreRun>& runs) { runs.pop_back(); });
  const std::string what = WhatOf([&] { MergeSweeps({a, b}, dir_.File("m")); });
  EXPECT_TRUE(Contains(what, "1 variant(s) have no result yet (plan index 5)"))
      << what;
  EXPECT_FALSE(fs::exists(dir_.File("m")));
  // A shard without a store beside shards with one is refused, named.
  fs::remove(b + "/results.sqlite");
  EXPECT_TRUE(Contains(WhatOf([&] {
                         MergeSweeps({a, b}, dir_.File("m"));
                       }),
                       b + ": no results store"));
}

}  // namespace
}  // namespace ortholab
