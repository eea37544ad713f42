#include "report/results_store.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "report/result.h"
#include "sealed_result.h"
#include "store_edit_util.h"
#include "store_test_util.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::TempDir;

Json Meta(const std::string& plan) {
  return {{"plan_identity", plan},
          {"plan_size", 10},
          {"paths", Json::array({"controller.k"})},
          {"shard", "0/1"}};
}

// A row as a sweep stores it: a sealed result with metrics.
StoredRun Row(int64_t index, double ah, const std::string& status = "ok") {
  const Json result = testing::SealResult(
      {{"schema_version", 1},
       {"experiment", "e"},
       {"status", status},
       {"message", ""},
       {"spec", {{"name", "e"}, {"k", index}}},
       {"identity", {{"files", Json::object()}}},
       {"metrics",
        {{"ah", ah},
         {"none", nullptr},
         {"label", "text"},
         {"windows", {{"approach", {{"overshoot_pct", 2.5}}}}}}}});
  StoredRun r;
  r.index = index;
  r.id = result["spec_fnv1a64"].get<std::string>();
  r.status = status;
  r.params = Json::array({index}).dump();
  r.identity = result["identity"].dump();
  r.result = DumpJson(result);
  r.timing = "{\"wall_time_s\": 0.1}\n";
  return r;
}

std::vector<std::pair<std::string, std::string>> Metrics(
    const ResultsStore& store, int64_t index) {
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(store.handle(),
                               "SELECT n.name, quote(CASE WHEN d.idx IS NULL "
                               "THEN n.usual ELSE d.value END) FROM runs r "
                               "JOIN metric_sets s ON s.set_id = r.mset "
                               "JOIN metric_names n USING (name_id) "
                               "LEFT JOIN metric_deltas d ON d.idx = r.idx "
                               "AND d.name_id = s.name_id WHERE r.idx = ? "
                               "ORDER BY n.name",
                               -1, &s, nullptr),
            SQLITE_OK);
  sqlite3_bind_int64(s, 1, index);
  std::vector<std::pair<std::string, std::string>> out;
  while (sqlite3_step(s) == SQLITE_ROW)
    out.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)),
                     reinterpret_cast<const char*>(sqlite3_column_text(s, 1)));
  sqlite3_finalize(s);
  return out;
}

TEST(ResultsStoreTest, CreatesTheSchemaAndMeta) {
  TempDir dir;
  EXPECT_FALSE(ResultsStore::Exists(dir.path()));
  { ResultsStore::OpenForWriting(dir.path(), Meta("abc")); }
  EXPECT_TRUE(ResultsStore::Exists(dir.path()));
  const ResultsStore store = ResultsStore::OpenReadOnly(dir.path());
  const auto meta = store.Meta();
  EXPECT_EQ(meta.at("store_schema"), std::to_string(kStoreSchema));
  EXPECT_EQ(meta.at("result_schema"), std::to_string(kResultSchemaVersion));
  EXPECT_EQ(meta.at("plan_identity"), "abc");
  EXPECT_EQ(meta.at("plan_size"), "10");
  EXPECT_EQ(meta.at("paths"), "[\"controller.k\"]");
  EXPECT_EQ(meta.at("shard"), "0/1");
  EXPECT_FALSE(meta.at("ortholab_version").empty());
  EXPECT_EQ(store.Count(), 0);
  sqlite3_stmt* s = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(store.handle(), "PRAGMA journal_mode", -1, &s,
                               nullptr),
            SQLITE_OK);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  EXPECT_EQ(
      std::string(reinterpret_cast<const char*>(sqlite3_column_text(s, 0))),
      "wal");
  sqlite3_finalize(s);
}

TEST(ResultsStoreTest, StreamsRowsInIndexOrderWithTheirBytes) {
  TempDir dir;
  const StoredRun a = Row(2, 1.5), b = Row(0, 0.5), c = Row(1, 1.0, "diverged");
  {
    ResultsStore store = ResultsStore::OpenForWriting(dir.path(), Meta("p"));
    store.Put(a);
    store.Put(b);
    EXPECT_EQ(store.pending(), 2);
    store.Commit();
    EXPECT_EQ(store.pending(), 0);
    store.Put(c);
    store.Commit();
  }
  const ResultsStore store = ResultsStore::OpenReadOnly(dir.path());
  std::vector<int64_t> order;
  store.ForEach([&](const StoredRun& r) {
    order.push_back(r.index);
    if (r.index == 2) {
      EXPECT_EQ(r.result, a.result);  // the exact bytes
      EXPECT_EQ(r.timing, a.timing);
      EXPECT_EQ(r.params, "[2]");
      EXPECT_EQ(r.id, a.id);
    }
  });
  EXPECT_EQ(order, (std::vector<int64_t>{0, 1, 2}));
  EXPECT_EQ(store.Count(), 3);
  ASSERT_TRUE(store.FindById(c.id).has_value());
  EXPECT_EQ(store.FindById(c.id)->status, "diverged");
  EXPECT_EQ(store.FindByIndex(0)->id, b.id);
  EXPECT_FALSE(store.FindByIndex(7).has_value());
  EXPECT_FALSE(store.FindById("0000000000000000").has_value());
  // Every scalar under metrics by dotted key, numbers with their value.
  EXPECT_EQ(Metrics(store, 2),
            (std::vector<std::pair<std::string, std::string>>{
                {"ah", "1.5"},
                {"label", "NULL"},
                {"none", "NULL"},
                {"windows.approach.overshoot_pct", "2.5"}}));
}

TEST(ResultsStoreTest, PutReplacesTheRowOfItsIndexAndItsMetrics) {
  TempDir dir;
  ResultsStore store = ResultsStore::OpenForWriting(dir.path(), Meta("p"));
  store.Put(Row(0, 1.0));
  store.Commit();
  StoredRun again = Row(0, 3.0);
  store.Put(again);
  store.Commit();
  EXPECT_EQ(store.Count(), 1);
  EXPECT_EQ(store.FindByIndex(0)->result, again.result);
  EXPECT_EQ(Metrics(store, 0).front(),
            (std::pair<std::string, std::string>{"ah", "3.0"}));
}

TEST(ResultsStoreTest, AKilledWriterLosesOnlyItsOpenTransaction) {
  TempDir dir;
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ResultsStore store = ResultsStore::OpenForWriting(dir.path(), Meta("p"));
    store.Put(Row(0, 1.0));
    store.Put(Row(1, 2.0));
    store.Commit();
    store.Put(Row(2, 3.0));  // never committed
    ::kill(::getpid(), SIGKILL);
    _exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status));
  {
    const ResultsStore store = ResultsStore::OpenReadOnly(dir.path());
    EXPECT_EQ(store.Count(), 2);
    EXPECT_EQ(store.FindByIndex(1)->result, Row(1, 2.0).result);
    EXPECT_FALSE(store.FindByIndex(2).has_value());
  }
  // The lock died with the writer: the next sweep writes on.
  ResultsStore store = ResultsStore::OpenForWriting(dir.path(), Meta("p"));
  store.Put(Row(2, 3.0));
  store.Commit();
  EXPECT_EQ(store.Count(), 3);
}

TEST(ResultsStoreTest, OneWriterPerStore) {
  TempDir dir;
  ResultsStore first = ResultsStore::OpenForWriting(dir.path(), Meta("p"));
  const InputError e = testing::ErrorOf(
      [&] { ResultsStore::OpenForWriting(dir.path(), Meta("p")); });
  EXPECT_EQ(e.file(), "--out");
  EXPECT_TRUE(testing::Contains(e.message(), "being written by another sweep"))
      << e.what();
  // A reader is fine beside the writer, and sees what it committed.
  first.Put(Row(0, 1.0));
  first.Commit();
  EXPECT_EQ(ResultsStore::OpenReadOnly(dir.path()).Count(), 1);
}

TEST(ResultsStoreTest, AnotherPlanIsRefusedUnlessReplaced) {
  TempDir dir;
  {
    ResultsStore store = ResultsStore::OpenForWriting(dir.path(), Meta("p1"));
    store.Put(Row(0, 1.0));
    store.Commit();
  }
  const InputError e = testing::ErrorOf(
      [&] { ResultsStore::OpenForWriting(dir.path(), Meta("p2")); });
  EXPECT_TRUE(testing::Contains(e.message(), "of another plan")) << e.what();
  EXPECT_TRUE(testing::Contains(e.message(), "p1")) << e.what();
  { ResultsStore::OpenForWriting(dir.path(), Meta("p1")); }  // the same: fine
  EXPECT_EQ(ResultsStore::OpenReadOnly(dir.path()).Count(), 1);
  { ResultsStore::OpenForWriting(dir.path(), Meta("p2"), true); }
  const ResultsStore store = ResultsStore::OpenReadOnly(dir.path());
  EXPECT_EQ(store.Count(), 0);
  EXPECT_EQ(store.Meta().at("plan_identity"), "p2");
}

TEST(ResultsStoreTest, ReadOnlyRefusesWhatIsNotAStoreOfThisSchema) {
  TempDir dir;
  EXPECT_TRUE(testing::Contains(
      testing::WhatOf([&] { ResultsStore::OpenReadOnly(dir.path()); }),
      "no results store"));
  dir.Write(kStoreFileName, "not a database, just text long enough to be read");
  const InputError e =
      testing::ErrorOf([&] { ResultsStore::OpenReadOnly(dir.path()); });
  EXPECT_EQ(e.file(), dir.File(kStoreFileName));
  EXPECT_TRUE(testing::Contains(e.message(), "not a results store"))
      << e.what();
  TempDir other;
  {
    ResultsStore::OpenForWriting(other.path(), Meta("p"));
    testing::ExecOnStore(other.path(),
                         "UPDATE meta SET value = '99' WHERE key = "
                         "'store_schema'");
  }
  const InputError old =
      testing::ErrorOf([&] { ResultsStore::OpenReadOnly(other.path()); });
  EXPECT_TRUE(testing::Contains(old.message(), "store_schema 2, got 99"))
      << old.what();
  // A writer refuses it as well, unless it replaces it.
  EXPECT_TRUE(testing::Contains(testing::WhatOf([&] {
                                  ResultsStore::OpenForWriting(other.path(),
                                                               Meta("p"));
                                }),
                                "store_schema 99"));
}

// Rows of store_schema 2: the fields compressed against the store's
// dictionaries (each field's first value), the metrics as deltas from
// each name's first value.
TEST(ResultsStoreTest, RowsAreCompressedAgainstTheStoresDictionaries) {
  TempDir dir;
  {
    ResultsStore store = ResultsStore::OpenForWriting(dir.path(), Meta("p"));
    for (int64_t i = 0; i < 4; ++i) store.Put(Row(i, 1.0 + i));
    store.Commit();
  }
  const ResultsStore store = ResultsStore::OpenReadOnly(dir.path());
  auto one = [&](const std::string& sql) {
    sqlite3_stmt* s = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(store.handle(), sql.c_str(), -1, &s, nullptr),
              SQLITE_OK);
    EXPECT_EQ(sqlite3_step(s), SQLITE_ROW) << sql;
    const int64_t v = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return v;
  };
  EXPECT_EQ(one("SELECT count(*) FROM dicts"), 3);
  const int64_t text = static_cast<int64_t>(Row(2, 3.0).result.size());
  EXPECT_LT(one("SELECT length(result) FROM runs WHERE idx = 2") * 3, text);
  EXPECT_EQ(one("SELECT length(result) FROM runs WHERE idx = 0"), 0);
  EXPECT_EQ(one("SELECT length(identity) FROM runs WHERE idx = 3"), 0);
  // Only ah differs from its first value; the windows metric does not.
  EXPECT_EQ(one("SELECT count(*) FROM metric_deltas"), 3);
  EXPECT_EQ(one("SELECT count(*) FROM metric_names"), 4);
  EXPECT_EQ(store.FindByIndex(3)->result, Row(3, 4.0).result);
  EXPECT_EQ(store.FindByIndex(3)->identity, Row(3, 4.0).identity);
  EXPECT_EQ(store.FindByIndex(3)->timing, Row(3, 4.0).timing);
  EXPECT_EQ(Metrics(store, 3).front(),
            (std::pair<std::string, std::string>{"ah", "4.0"}));
  EXPECT_EQ(store.MetricKeys(),
            (std::vector<std::string>{"ah", "label", "none",
                                      "windows.approach.overshoot_pct"}));
  EXPECT_EQ(store.VerifyRows(), 4);
}

// VerifyRows: an edited row names its store, variant and field.
TEST(ResultsStoreTest, VerifyRowsNamesTheEditedVariantAndField) {
  // The store's file and the error's path, once `edit` has edited it.
  auto edited = [](const std::function<void(const std::string&)>& edit) {
    TempDir dir;
    {
      ResultsStore store = ResultsStore::OpenForWriting(dir.path(), Meta("p"));
      for (int64_t i = 0; i < 3; ++i) store.Put(Row(i, 1.0 + i));
      store.Commit();
    }
    EXPECT_EQ(ResultsStore::OpenReadOnly(dir.path()).VerifyRows(), 3);
    edit(dir.path());
    const InputError e = testing::ErrorOf(
        [&] { ResultsStore::OpenReadOnly(dir.path()).VerifyRows(); });
    const std::string file = dir.File(kStoreFileName);
    EXPECT_EQ(e.file().substr(0, file.size()), file) << e.what();
    return e.file().substr(std::min(file.size(), e.file().size())) + " | " +
           e.path();
  };
  auto sql = [](const std::string& statement) {
    return [statement](const std::string& dir) {
      testing::ExecOnStore(dir, statement);
    };
  };
  const std::string id1 = " (variant " + Row(1, 2.0).id + ")";
  EXPECT_EQ(edited(sql("UPDATE metric_deltas SET value = 7 WHERE idx = 1")),
            id1 + " | metric ah");
  EXPECT_EQ(edited(sql("UPDATE runs SET status = 'diverged' WHERE idx = 1")),
            id1 + " | status");
  EXPECT_EQ(edited(sql("UPDATE runs SET params = '[9]' WHERE idx = 1")),
            id1 + " | timing, params, id or folder");
  EXPECT_EQ(edited([](const std::string& dir) {
              testing::EditStoredField(dir, 1, "timing", [](std::string t) {
                return t.replace(t.find("0.1"), 3, "0.2");
              });
            }),
            id1 + " | timing, params, id or folder");
  EXPECT_EQ(edited([](const std::string& dir) {
              testing::EditStoredField(dir, 1, "identity", [](std::string t) {
                return t.replace(t.find("files"), 5, "filez");
              });
            }),
            id1 + " | identity");
  const std::string result = edited([](const std::string& dir) {
    testing::EditStoredField(dir, 1, "result", [](std::string t) {
      return t.replace(t.find("2.0"), 3, "2.5");
    });
  });
  EXPECT_EQ(result.substr(0, id1.size() + 11), id1 + " | result (") << result;
  EXPECT_EQ(edited(sql("UPDATE metric_names SET usual = 5 WHERE name = 'ah'")),
            " | meta.shared_fnv1a64");
}

TEST(ResultsStoreTest, AStoredResultIsVerifiedLikeAFile) {
  TempDir dir;
  const StoredRun r = Row(0, 1.0);
  Json parsed;
  std::string why;
  EXPECT_TRUE(VerifyResultText(r.result, dir.path(), &parsed, &why)) << why;
  EXPECT_EQ(parsed["metrics"]["ah"], 1.0);
  std::string edited = r.result;
  edited.replace(edited.find("1.0"), 3, "9.0");
  EXPECT_FALSE(VerifyResultText(edited, dir.path(), &parsed, &why));
  EXPECT_TRUE(testing::Contains(why, "content_fnv1a64 does not match")) << why;
  const Json spec = {{"name", "e"}, {"k", 0}};
  const Json identity = {{"files", Json::object()}};
  EXPECT_FALSE(
      ReadCompleteRunText(r.result, dir.path(), spec, identity).is_null());
  std::vector<std::string> rerun;
  EXPECT_TRUE(ReadCompleteRunText(r.result, dir.path(), spec,
                                  {{"files", {{"m.xml", "x"}}}}, &rerun)
                  .is_null());
  EXPECT_FALSE(rerun.empty());
}

}  // namespace
}  // namespace ortholab
