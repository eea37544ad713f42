// `query` (report/store_query.h): read-only SQL over one or several results
// stores through the views variants, metrics and windows; errors naming the
// query position.
#include "report/store_query.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <sstream>
#include <string>

#include "core/error.h"
#include "core/text.h"
#include "store_test_util.h"
#include "sweep_test_fixture.h"
#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using testing::Contains;
using testing::ReadAll;
using testing::StoreFromFolders;
using testing::TestStoreMeta;
using testing::TestStoreRuns;
using testing::WhatOf;
using testing::WriteTestStore;

// One sweep (with a store) for every test of the suite.
class StoreQueryTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    dir_->Write("spring.xml", kSpringExampleMjcf);
    const std::string spec = dir_->Write("sweep.json", testing::kSweepSpec);
    RunSweep(LoadSweepPlan(spec, {}, {}, {}),
             testing::ShardOptions(dir_->File("s")));
    WriteSweepSummary(dir_->File("s"));
    StoreFromFolders(dir_->File("s"));
  }
  static void TearDownTestSuite() { delete dir_; }
  void SetUp() override {
    summary_ = Json::parse(ReadAll(dir_->File("s/summary.json")));
  }
  std::string Query(const std::vector<std::string>& dirs,
                    const std::string& sql,
                    QueryFormat format = QueryFormat::kCsv) {
    std::ostringstream out;
    QueryStores(dirs, sql, format, out);
    return out.str();
  }
  // A shard's store holding the plan indices of `s` with i % 2 == k.
  std::string Shard(int k) {
    const std::string dir = dir_->File("shard" + std::to_string(k));
    fs::create_directories(dir);
    WriteTestStore(
        dir, TestStoreMeta(dir_->File("s"), std::to_string(k) + "/2"),
        TestStoreRuns(dir_->File("s"), [k](int64_t i) { return i % 2 == k; }));
    return dir;
  }
  static testing::TempDir* dir_;
  Json summary_;
};
testing::TempDir* StoreQueryTest::dir_ = nullptr;

TEST_F(StoreQueryTest, VariantsHaveAColumnPerSweptPath) {
  const Json rows = Json::parse(Query({dir_->File("s")},
                                      "SELECT * FROM variants ORDER BY idx",
                                      QueryFormat::kJson));
  const Json& variants = summary_["variants"];
  ASSERT_EQ(rows.size(), variants.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i]["idx"], variants[i]["index"]);
    EXPECT_EQ(rows[i]["id"], variants[i]["id"]);
    EXPECT_EQ(rows[i]["status"], "ok");
    EXPECT_EQ(rows[i]["message"], "");
    EXPECT_EQ(rows[i]["controller.kd"], variants[i]["params"]["controller.kd"]);
    EXPECT_EQ(rows[i]["controller.bd"], variants[i]["params"]["controller.bd"]);
    EXPECT_EQ(rows[i].size(), 6u);
  }
}

TEST_F(StoreQueryTest, MetricsAndWindowsSplitTheFlattenedKeys) {
  const Json first = summary_["variants"][0];
  const std::string id = first["id"];
  const Json result =
      Json::parse(ReadAll(dir_->File("s/" + id + "/result.json")));
  const Json windows = Json::parse(
      Query({dir_->File("s")},
            "SELECT window, key, value FROM windows WHERE idx = 0 ORDER BY key",
            QueryFormat::kJson));
  // Every scalar of the window, by key, as the store holds it (booleans
  // 0/1, strings NULL).
  std::map<std::string, Json> late;
  for (const auto& [key, v] : result["metrics"]["windows"]["late"].items()) {
    if (v.is_boolean())
      late[key] = v.get<bool>() ? 1 : 0;
    else if (!v.is_structured())
      late[key] = v.is_number() ? v : Json();
  }
  ASSERT_EQ(windows.size(), late.size());
  for (const auto& w : windows) {
    EXPECT_EQ(w["window"], "late");
    const Json& want = late[w["key"].get<std::string>()];
    if (want.is_null())
      EXPECT_TRUE(w["value"].is_null()) << w;
    else
      EXPECT_DOUBLE_EQ(w["value"].get<double>(), want.get<double>()) << w;
  }
  EXPECT_EQ(Query({dir_->File("s")},
                  "SELECT count(*) FROM metrics WHERE key LIKE 'windows.%'"),
            "count(*)\n0\n");
  EXPECT_EQ(
      Query({dir_->File("s")},
            "SELECT id, value FROM metrics WHERE idx = 0 AND key = 'ah'"),
      "id,value\n" + id + "," +
          FormatNumber(result["metrics"]["ah"].get<double>(), kShortestDigits) +
          "\n");
}

TEST_F(StoreQueryTest, ShardStoresAreUnioned) {
  const std::string a = Shard(0), b = Shard(1);
  EXPECT_EQ(Query({a}, "SELECT count(*) AS n FROM variants"), "n\n3\n");
  EXPECT_EQ(Query({a, b}, "SELECT count(*) AS n FROM variants"), "n\n6\n");
  EXPECT_EQ(Query({a, b},
                  "SELECT group_concat(idx, ' ') AS i FROM "
                  "(SELECT idx FROM runs ORDER BY idx)"),
            "i\n0 1 2 3 4 5\n");
  EXPECT_EQ(Query({a, b}, "SELECT count(DISTINCT idx) AS n FROM windows"),
            "n\n6\n");
  // Each store is also there by itself.
  EXPECT_EQ(Query({a, b}, "SELECT value FROM s1.meta WHERE key = 'shard'"),
            "value\n1/2\n");
}

TEST_F(StoreQueryTest, RefusesAStoreOfAnotherPlanTheSameStoreTwiceAndNone) {
  const std::string a = Shard(0);
  std::map<std::string, std::string> other = TestStoreMeta(dir_->File("s"));
  other["plan_identity"] = "0123456789abcdef";
  fs::create_directories(dir_->File("other"));
  WriteTestStore(dir_->File("other"), other, {});
  const std::string what = WhatOf([&] {
    Query({a, dir_->File("other")}, "SELECT 1");
  });
  EXPECT_TRUE(Contains(what, dir_->File("other") + "/results.sqlite")) << what;
  EXPECT_TRUE(Contains(what, "another sweep")) << what;
  EXPECT_TRUE(Contains(WhatOf([&] { Query({a, a}, "SELECT 1"); }), "twice"));
  fs::create_directories(dir_->File("empty"));
  EXPECT_TRUE(
      Contains(WhatOf([&] { Query({dir_->File("empty")}, "SELECT 1"); }),
               "no results store"));
  dir_->Write("bad/results.sqlite", "not a database");
  EXPECT_TRUE(Contains(WhatOf([&] { Query({dir_->File("bad")}, "SELECT 1"); }),
                       "results.sqlite"));
}

// Every row of every store is verified before the query answers: an edited
// one names its store, variant and field.
TEST_F(StoreQueryTest, RefusesATamperedRowNamingTheStoreVariantAndField) {
  const std::string t = dir_->File("tampered");
  fs::create_directories(t);
  WriteTestStore(t, TestStoreMeta(dir_->File("s")),
                 TestStoreRuns(dir_->File("s")));
  EXPECT_EQ(Query({t}, "SELECT count(*) AS n FROM variants"), "n\n6\n");
  const std::string id = ResultsStore::OpenReadOnly(t).FindByIndex(2)->id;
  testing::EditStoredField(t, 2, "result", [&](const std::string& text) {
    std::string edited = text;
    edited.replace(edited.find("\"status\": \"ok\""), 14, "\"status\": \"no\"");
    return edited;
  });
  const InputError e = testing::ErrorOf([&] {
    Query({dir_->File("s"), t}, "SELECT count(*) FROM variants");
  });
  EXPECT_EQ(e.file(), t + "/results.sqlite (variant " + id + ")") << e.what();
  EXPECT_EQ(e.path().substr(0, 8), "result (") << e.what();
}

TEST_F(StoreQueryTest, ErrorsNameTheQueryPosition) {
  const std::string s = dir_->File("s");
  std::string what =
      WhatOf([&] { Query({s}, "SELECT idx, nope FROM variants"); });
  EXPECT_TRUE(Contains(what,
                       "SQL: at character 13 (line 1, column 13, at "
                       "'nope FROM variants')"))
      << what;
  EXPECT_TRUE(Contains(what, "no such column: nope")) << what;
  what = WhatOf([&] { Query({s}, "SELECT idx\nFROM variants\nWHERE"); });
  EXPECT_TRUE(Contains(what, "(line 3, column 6, at the end)")) << what;
  what = WhatOf([&] { Query({s}, "SELECT 1; SELECT 2"); });
  EXPECT_TRUE(Contains(what, "at character 10")) << what;
  EXPECT_TRUE(Contains(what, "one SQL statement")) << what;
  EXPECT_EQ(Query({s}, "SELECT 1 AS one; -- done\n"), "one\n1\n");
  EXPECT_TRUE(Contains(WhatOf([&] { Query({s}, "  "); }), "expected an SQL"));
}

TEST_F(StoreQueryTest, NeverWrites) {
  const std::string s = dir_->File("s");
  const std::string before = ReadAll(s + "/results.sqlite");
  for (const char* sql :
       {"DELETE FROM s0.runs", "UPDATE s0.meta SET value = 'x'",
        "CREATE TABLE s0.t(x)", "CREATE TEMP TABLE t(x)",
        "PRAGMA s0.journal_mode = DELETE", "DROP VIEW variants",
        "ATTACH 'x.sqlite' AS x"}) {
    EXPECT_THROW(Query({s}, sql), InputError) << sql;
  }
  EXPECT_EQ(ReadAll(s + "/results.sqlite"), before);
  EXPECT_EQ(Query({s}, "SELECT count(*) AS n FROM s0.runs"), "n\n6\n");
  EXPECT_FALSE(fs::exists("x.sqlite"));
}

TEST_F(StoreQueryTest, Formats) {
  const std::string s = dir_->File("s");
  const std::string sql = "SELECT 'a,\"b\"' AS t, 1.5 AS x, NULL AS n, 2 AS i";
  EXPECT_EQ(Query({s}, sql), "t,x,n,i\n\"a,\"\"b\"\"\",1.5,,2\n");
  EXPECT_EQ(
      Query({s}, sql, QueryFormat::kJson),
      "[\n{\"t\": \"a,\\\"b\\\"\", \"x\": 1.5, \"n\": null, \"i\": 2}\n]\n");
  EXPECT_EQ(Query({s}, "SELECT 1 AS x WHERE 0", QueryFormat::kJson), "[]\n");
  const std::string md =
      Query({s}, "SELECT 'a|b' AS t, 2 AS i", QueryFormat::kMarkdown);
  EXPECT_TRUE(Contains(md, "a\\|b")) << md;
  EXPECT_EQ(testing::Lines(md).size(), 3u) << md;
  EXPECT_EQ(ParseQueryFormat("md"), QueryFormat::kMarkdown);
  EXPECT_EQ(ParseQueryFormat("json"), QueryFormat::kJson);
  EXPECT_THROW(ParseQueryFormat("latex"), InputError);
}

}  // namespace
}  // namespace ortholab
