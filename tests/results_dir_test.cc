#include "report/results_dir.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "sealed_result.h"
#include "store_test_util.h"
#include "sweep_test_fixture.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

// A scratch folder per test, removed afterwards; the pid keeps parallel
// ctest runs apart.
class ResultsDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    root_ = fs::temp_directory_path() /
            ("ortholab_results_dir_" + std::to_string(::getpid()) + "_" +
             info->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }

  static Json Result(const std::string& experiment, const std::string& status,
                     double ah) {
    return {{"schema_version", 1},
            {"experiment", experiment},
            {"status", status},
            {"message", ""},
            {"metrics", {{"ah", ah}, {"windows", Json::object()}}},
            {"steps", 10},
            {"sim_time_s", 1.0}};
  }

  void WriteText(const std::string& rel, const std::string& text) {
    fs::path p = root_ / rel;
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
  }

  void WriteResult(const std::string& rel_dir, const Json& result) {
    testing::WriteSealedResult((root_ / rel_dir).string(), result);
  }

  // The InputError CollectResults throws for `roots`.
  static InputError CollectError(const std::vector<std::string>& roots) {
    try {
      CollectResults(roots);
    } catch (const InputError& e) {
      return e;
    }
    ADD_FAILURE() << "CollectResults did not throw";
    return InputError("", "", "");
  }

  static std::vector<std::string> Ids(const std::vector<ResultRecord>& v) {
    std::vector<std::string> ids;
    for (const auto& r : v) ids.push_back(r.id);
    return ids;
  }

  fs::path root_;
};

TEST_F(ResultsDirTest, FindsResultsAtEveryDepthSortedById) {
  WriteResult("spring", Result("spring", "ok", 1.0));
  WriteResult("paper_a/t1_impedance", Result("t1_impedance", "ok", 2.0));
  WriteResult("paper_a/t1_adaptive", Result("t1_adaptive", "diverged", 3.0));
  WriteResult("paper_a/sweep/kd_10/deep", Result("deep", "ok", 4.0));
  WriteResult("B_upper", Result("upper", "ok", 5.0));
  // Not results: temporaries of an atomic write, other files, empty folders.
  WriteText("paper_a/t1_adaptive/result.json.tmp.123.0", "{ half written");
  WriteText("half/result.json.tmp.9.1", "{");
  WriteText("paper_a/notes.json", "not json");
  WriteText("paper_a/t1_adaptive/timing.json", "{}");
  fs::create_directories(root_ / "empty/inner");

  const auto records = CollectResults({root_.string()});
  EXPECT_EQ(Ids(records),
            (std::vector<std::string>{"B_upper", "paper_a/sweep/kd_10/deep",
                                      "paper_a/t1_adaptive",
                                      "paper_a/t1_impedance", "spring"}));
  ASSERT_EQ(records.size(), 5u);
  EXPECT_EQ(fs::path(records[2].dir), root_ / "paper_a/t1_adaptive");
  EXPECT_EQ(records[2].result["experiment"], "t1_adaptive");
  EXPECT_EQ(records[2].result["status"], "diverged");
  EXPECT_EQ(records[1].result["metrics"]["ah"], 4.0);
  EXPECT_TRUE(fs::exists(fs::path(records[4].dir) / "result.json"));

  // Deterministic: the same folders give the same records.
  const auto again = CollectResults({root_.string()});
  EXPECT_EQ(Ids(again), Ids(records));
}

TEST_F(ResultsDirTest, RootMayBeARunFolderOrAResultFile) {
  WriteResult("paper_a/t1_adaptive", Result("t1_adaptive", "ok", 1.0));
  WriteResult("paper_a/t1_adaptive/nested", Result("nested", "ok", 2.0));

  const auto from_dir =
      CollectResults({(root_ / "paper_a/t1_adaptive").string()});
  EXPECT_EQ(Ids(from_dir), (std::vector<std::string>{"nested", "t1_adaptive"}));

  const auto from_file =
      CollectResults({(root_ / "paper_a/t1_adaptive/result.json").string()});
  ASSERT_EQ(from_file.size(), 1u);
  EXPECT_EQ(from_file[0].id, "t1_adaptive");
  EXPECT_EQ(from_file[0].result["metrics"]["ah"], 1.0);

  // A trailing slash names the same folder.
  const auto slash =
      CollectResults({(root_ / "paper_a/t1_adaptive").string() + "/"});
  EXPECT_EQ(Ids(slash), Ids(from_dir));
}

TEST_F(ResultsDirTest, MergesSeveralRootsWithoutDuplicates) {
  WriteResult("one/b", Result("b", "ok", 1.0));
  WriteResult("two/a", Result("a", "ok", 2.0));
  WriteResult("two/c/d", Result("d", "ok", 3.0));

  const auto records =
      CollectResults({(root_ / "one").string(), (root_ / "two").string(),
                      (root_ / "one").string()});
  EXPECT_EQ(Ids(records), (std::vector<std::string>{"a", "b", "c/d"}));
  EXPECT_TRUE(CollectResults({}).empty());
}

TEST_F(ResultsDirTest, EmptyFolderHasNoResults) {
  EXPECT_TRUE(CollectResults({root_.string()}).empty());
}

TEST_F(ResultsDirTest, MissingRootIsAnInputError) {
  const std::string missing = (root_ / "nope").string();
  InputError e = CollectError({missing});
  EXPECT_EQ(e.file(), missing);
  EXPECT_NE(std::string(e.what()).find("no such"), std::string::npos);

  WriteText("notes.txt", "x");
  EXPECT_EQ(CollectError({(root_ / "notes.txt").string()}).file(),
            (root_ / "notes.txt").string());
}

TEST_F(ResultsDirTest, MalformedResultNamesTheFile) {
  WriteResult("good", Result("good", "ok", 1.0));
  WriteText("bad/run/result.json", "{\"experiment\": \"x\",\n  \"status\": ");
  const std::string bad = (root_ / "bad/run/result.json").string();
  InputError e = CollectError({root_.string()});
  EXPECT_EQ(e.file(), bad);
  EXPECT_EQ(std::string(e.what()).rfind(bad + ": ", 0), 0u) << e.what();
  EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos)
      << e.what();
}

TEST_F(ResultsDirTest, ResultWithoutRequiredFieldsNamesFileAndField) {
  const std::string file = (root_ / "run/result.json").string();

  WriteText("run/result.json", "[1, 2]");
  EXPECT_EQ(CollectError({root_.string()}).file(), file);

  WriteText("run/result.json", R"({"experiment": "x", "metrics": {}})");
  InputError no_status = CollectError({root_.string()});
  EXPECT_EQ(no_status.file(), file);
  EXPECT_EQ(no_status.path(), "status");

  WriteText("run/result.json",
            R"({"experiment": "x", "status": "fine", "metrics": {}})");
  EXPECT_EQ(CollectError({root_.string()}).path(), "status");

  WriteText("run/result.json", R"({"experiment": 3, "status": "ok",
                                  "metrics": {}})");
  EXPECT_EQ(CollectError({root_.string()}).path(), "experiment");

  WriteText("run/result.json",
            R"({"experiment": "x", "status": "ok", "metrics": [1]})");
  EXPECT_EQ(CollectError({root_.string()}).path(), "metrics");

  // Every field there, but no checksums: not a verified result.
  WriteText("run/result.json",
            R"({"experiment": "x", "status": "ok", "metrics": {}})");
  EXPECT_NE(CollectError({root_.string()})
                .message()
                .find("not a verified result: no \"spec\""),
            std::string::npos);
  WriteResult(
      "run",
      Json::parse(R"({"experiment": "x", "status": "ok", "metrics": {}})"));
  EXPECT_EQ(CollectResults({root_.string()}).size(), 1u);
}

// A result edited by hand (status set to ok, a metric changed) or whose
// trace changed is refused, naming the file; every status of a failed
// variant is a valid one.
TEST_F(ResultsDirTest, ResultsThatFailVerificationAreRefused) {
  WriteResult("run", Result("run", "diverged", 1.0));
  const std::string file = (root_ / "run/result.json").string();
  const std::string sealed = testing::ReadAll(file);
  for (const auto& edit : std::vector<std::function<void(Json&)>>{
           [](Json& r) { r["status"] = "ok"; },
           [](Json& r) { r["metrics"]["ah"] = 0.5; }}) {
    Json r = Json::parse(sealed);
    edit(r);
    WriteText("run/result.json", DumpJson(r));
    InputError e = CollectError({root_.string()});
    EXPECT_EQ(e.file(), file);
    EXPECT_NE(e.message().find("content_fnv1a64 does not match"),
              std::string::npos)
        << e.what();
  }
  // A trace of the right size but another byte: refused when traces are
  // verified (report), not otherwise.
  Json r = Json::parse(sealed);
  r["trace_csv"] = {{"bytes", 4}, {"fnv1a64", Fnv1a64Hex("t\n0\n")}};
  WriteResult("run", r);
  WriteText("run/trace.csv", "t\n1\n");
  EXPECT_EQ(CollectResults({root_.string()}).size(), 1u);
  CollectOptions traces;
  traces.verify_traces = true;
  EXPECT_THROW(CollectResults({root_.string()}, traces), InputError);
  WriteText("run/trace.csv", "t\n0\n");
  EXPECT_EQ(CollectResults({root_.string()}, traces).size(), 1u);
  for (const std::string& status :
       {"crashed", "timeout", "out_of_memory", "error", "safety_limit"}) {
    WriteResult("run", Result("run", status, 1.0));
    EXPECT_EQ(CollectResults({root_.string()}).at(0).result["status"], status);
  }
}

TEST_F(ResultsDirTest, FindResultValueLooksInMetricsThenInTheResult) {
  const Json result = {
      {"experiment", "x"},
      {"status", "ok"},
      {"steps", 42},
      {"spec", {{"controller", {{"kd", 3.5}}}, {"list", {10, 20}}}},
      {"metrics",
       {{"ah", 1.25},
        {"settling_time_s", nullptr},
        {"steps", 7},
        {"windows", {{"after_step", {{"ah", 0.5}}}}}}}};
  ASSERT_NE(FindResultValue(result, "ah"), nullptr);
  EXPECT_EQ(*FindResultValue(result, "ah"), 1.25);
  EXPECT_EQ(*FindResultValue(result, "windows.after_step.ah"), 0.5);
  EXPECT_EQ(*FindResultValue(result, "status"), "ok");
  EXPECT_EQ(*FindResultValue(result, "steps"), 7);  // metrics win
  EXPECT_EQ(*FindResultValue(result, "spec.controller.kd"), 3.5);
  EXPECT_EQ(*FindResultValue(result, "spec.list.1"), 20);
  EXPECT_EQ(*FindResultValue(result, "metrics.ah"), 1.25);
  ASSERT_NE(FindResultValue(result, "settling_time_s"), nullptr);
  EXPECT_TRUE(FindResultValue(result, "settling_time_s")->is_null());
  EXPECT_EQ(FindResultValue(result, "overshoot_pct"), nullptr);
  EXPECT_EQ(FindResultValue(result, "windows.after_step.rms_error"), nullptr);
  EXPECT_EQ(FindResultValue(result, "windows.before.ah"), nullptr);
  EXPECT_EQ(FindResultValue(result, "ah.x"), nullptr);
  EXPECT_EQ(FindResultValue(result, "spec.list.2"), nullptr);
  EXPECT_EQ(FindResultValue(result, ""), nullptr);
}

TEST_F(ResultsDirTest, ValidateResultKeyRejectsEmptyComponents) {
  EXPECT_NO_THROW(ValidateResultKey("windows.after_step.ah", "f", "p"));
  for (const std::string bad : {"", ".ah", "ah.", "windows..ah"}) {
    try {
      ValidateResultKey(bad, "thresholds.json", "checks.1.metric");
      ADD_FAILURE() << "accepted \"" << bad << "\"";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "thresholds.json");
      EXPECT_EQ(e.path(), "checks.1.metric");
    }
  }
}

// A sweep folder with a results store: a record per row, verified.
class StoreResultsTest : public testing::SweepRunnerTest {
 protected:
  void SetUp() override {
    SweepRunnerTest::SetUp();
    Run("s", 2);
    ids_ = testing::Ids(dir_.File("s/summary.json"));
  }
  // `s` with a store only: its run folders and summary removed.
  void StoreOnly() {
    testing::StoreFromFolders(dir_.File("s"));
    for (const auto& id : ids_) fs::remove_all(dir_.File("s/" + id));
    fs::remove(dir_.File("s/summary.json"));
    fs::remove(dir_.File("s/summary.csv"));
  }
  std::vector<std::string> ids_;
};

TEST_F(StoreResultsTest, AStoreOnlySweepYieldsARecordPerRow) {
  const std::vector<ResultRecord> folders = CollectResults({dir_.File("s")});
  std::vector<Json> timings;
  for (const ResultRecord& r : folders) timings.push_back(RecordTiming(r));
  StoreOnly();
  const std::vector<ResultRecord> stored = CollectResults({dir_.File("s")});
  ASSERT_EQ(stored.size(), ids_.size());
  ASSERT_EQ(folders.size(), ids_.size());
  for (size_t i = 0; i < stored.size(); ++i) {
    EXPECT_EQ(stored[i].id,
              "s/" + stored[i].dir.substr(stored[i].dir.rfind('/') + 1));
    EXPECT_EQ(stored[i].dir, folders[i].dir);
    EXPECT_EQ(stored[i].result, folders[i].result);
    EXPECT_FALSE(stored[i].timing.is_null());
    EXPECT_EQ(RecordTiming(stored[i]), timings[i]);
  }
  // Found below a root too, under its relative folder.
  const std::vector<ResultRecord> below = CollectResults({dir_.path()});
  ASSERT_EQ(below.size(), ids_.size());
  EXPECT_EQ(below[0].id.rfind("s/", 0), 0u) << below[0].id;
}

TEST_F(StoreResultsTest, RunFoldersBesideAStoreAreNotCountedTwice) {
  testing::StoreFromFolders(dir_.File("s"));  // --layout folders: both
  EXPECT_EQ(CollectResults({dir_.File("s")}).size(), ids_.size());
  EXPECT_EQ(CollectResults({dir_.path()}).size(), ids_.size());
}

TEST_F(StoreResultsTest, AnEditedRowIsRefusedNamingTheStoreAndVariant) {
  std::vector<testing::TestStoreRun> runs =
      testing::TestStoreRuns(dir_.File("s"));
  const size_t at = runs[1].result.find("\"ah\": ");
  ASSERT_NE(at, std::string::npos);
  runs[1].result.insert(at + 6, "1");
  testing::WriteTestStore(dir_.File("s"),
                          testing::TestStoreMeta(dir_.File("s")), runs);
  const std::string what =
      testing::WhatOf([&] { CollectResults({dir_.File("s")}); });
  EXPECT_TRUE(
      testing::Contains(what, "results.sqlite (variant " + runs[1].id + ")"))
      << what;
  EXPECT_TRUE(testing::Contains(what, "content_fnv1a64")) << what;
  // A row under another variant's id: its spec is not that variant.
  runs = testing::TestStoreRuns(dir_.File("s"));
  std::swap(runs[0].result, runs[1].result);
  testing::WriteTestStore(dir_.File("s"),
                          testing::TestStoreMeta(dir_.File("s")), runs);
  EXPECT_THROW(CollectResults({dir_.File("s")}), InputError);
}

}  // namespace
}  // namespace ortholab
