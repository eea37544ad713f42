// The summary and merge of a sweep (sweep/sweep_summary.cc): summaries of
// shards merged, merges refused, copied and left behind.
#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "report/pivot.h"
#include "report/results_dir.h"
#include "report/results_store.h"
#include "store_edit_util.h"
#include "sweep/sweep_runner.h"
#include "sweep_test_fixture.h"
#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using testing::Ids;
using testing::ReadAll;
using testing::SweepInputsTest;
using testing::SweepRunnerTest;
using testing::TempDir;

std::set<std::string> Names(const std::string& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    out.insert(e.path().filename().string());
  return out;
}

TEST_F(SweepRunnerTest, ShardsMergeIntoTheUnshardedSummary) {
  std::string whole = Run("whole", 2);
  SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
  for (int k = 0; k < 3; ++k) {
    SweepOptions o = Options("shard" + std::to_string(k), 1);
    o.shard_index = k;
    o.shard_count = 3;
    EXPECT_EQ(RunSweep(plan, o).total, 2);
  }
  // A shard alone cannot be summarised.
  EXPECT_THROW(WriteSweepSummary(dir_.File("shard0")), InputError);
  MergeSweeps({dir_.File("shard0"), dir_.File("shard1"), dir_.File("shard2")},
              dir_.File("merged"));
  EXPECT_EQ(ReadAll(dir_.File("merged/summary.csv")), whole);
  EXPECT_EQ(ReadAll(dir_.File("merged/summary.json")),
            ReadAll(dir_.File("whole/summary.json")));
}

TEST_F(SweepRunnerTest, MergeRefusesShardsOfDifferentSweeps) {
  Run("x", 1);
  Run("y", 1, {"controller.md=0.5,2"});
  EXPECT_THROW(MergeSweeps({dir_.File("x"), dir_.File("y")}, dir_.File("m")),
               InputError);
}

TEST_F(SweepInputsTest, MergeRefusesShardsBuiltFromDifferentInputs) {
  Run("s0", 0, 2);
  Stiffness("3000");
  Run("s1", 1, 2);
  const InputError e = testing::ErrorOf([&] {
    MergeSweeps({dir_.File("s0"), dir_.File("s1")}, dir_.File("m"));
  });
  EXPECT_NE(e.message().find("parts/b_body.xml differs"), std::string::npos)
      << e.what();
  EXPECT_FALSE(fs::exists(dir_.File("m")));
  // Rerun on the same inputs, the shards merge.
  Run("s0", 0, 2);
  EXPECT_NO_THROW(
      MergeSweeps({dir_.File("s0"), dir_.File("s1")}, dir_.File("m")));
  // One variant's results with two identities are refused too.
  Stiffness("800");
  Run("s2", 0, 1);
  EXPECT_THROW(MergeSweeps({dir_.File("s0"), dir_.File("s2")}, dir_.File("m2")),
               InputError);
}

TEST_F(SweepRunnerTest, MergeCopiesTracesAndTimings) {
  SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
  std::vector<std::string> shards;
  for (int k = 0; k < 2; ++k) {
    SweepOptions o = Options("t" + std::to_string(k), 1);
    o.shard_index = k;
    o.shard_count = 2;
    o.trace = true;
    RunSweep(plan, o);
    shards.push_back(o.out_dir);
  }
  MergeSweeps(shards, dir_.File("m"));
  const std::vector<std::string> ids = Ids(dir_.File("m/summary.json"));
  ASSERT_EQ(ids.size(), 6u);
  for (size_t i = 0; i < ids.size(); ++i) {
    const std::string from = shards[i % 2] + "/" + ids[i];
    const std::string to = dir_.File("m/" + ids[i]);
    EXPECT_EQ(Names(to), (std::set<std::string>{"result.json", "timing.json",
                                                "trace.csv"}));
    for (const char* f : {"result.json", "timing.json", "trace.csv"})
      EXPECT_EQ(ReadAll(to + "/" + f), ReadAll(from + "/" + f)) << f;
  }
  // Merging in place again changes nothing.
  const std::string summary = ReadAll(dir_.File("m/summary.csv"));
  MergeSweeps({dir_.File("m")}, dir_.File("m"));
  EXPECT_EQ(ReadAll(dir_.File("m/summary.csv")), summary);
}

// An in-place merge hashes the traces it keeps: a one-byte change (same
// size) is not a complete run, so the shard's copy replaces it.
TEST_F(SweepRunnerTest, InPlaceMergeRefusesATraceChangedByOneByte) {
  SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
  SweepOptions o = Options("shard", 1);
  o.trace = true;
  RunSweep(plan, o);
  MergeSweeps({o.out_dir}, dir_.File("m"));
  const std::string id = Ids(dir_.File("m/summary.json"))[0];
  const std::string trace = dir_.File("m/" + id + "/trace.csv");
  std::string text = ReadAll(trace);
  const std::string good = text;
  text[text.size() - 2] = text[text.size() - 2] == '1' ? '2' : '1';
  dir_.Write("m/" + id + "/trace.csv", text);
  MergeSweeps({o.out_dir}, dir_.File("m"));
  EXPECT_EQ(ReadAll(trace), good);
}

// A merge killed before its rename leaves only a hidden staging folder:
// no reader lists its runs, and the next merge into that folder removes it.
TEST_F(SweepRunnerTest, AKilledMergesStagingFolderIsHiddenAndRemoved) {
  Run("all/shard", 1);
  SweepOptions o = Options("all/shard", 1);
  const std::string id = Ids(dir_.File("all/shard/summary.json"))[0];
  const std::string staging = dir_.File("all/.merged.merge.AbC123");
  fs::create_directories(staging);
  fs::copy(dir_.File("all/shard/" + id), staging + "/" + id);
  const std::vector<ResultRecord> rows = CollectResults({dir_.File("all")});
  EXPECT_EQ(rows.size(), 6u);
  for (const ResultRecord& r : rows)
    EXPECT_EQ(r.id.find(".merged"), std::string::npos) << r.id;
  MergeSweeps({o.out_dir}, dir_.File("all/merged"));
  EXPECT_FALSE(fs::exists(staging));
  EXPECT_TRUE(fs::exists(dir_.File("all/merged/summary.json")));
}

// summary.json names summary.csv's checksum; readers refuse a pair that
// does not match (one replaced, or missing).
TEST_F(SweepRunnerTest, SummaryJsonAndCsvAreReadAsAPair) {
  SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
  RunSweep(plan, Options("p", 1));
  WriteSweepSummary(dir_.File("p"));
  const Json summary = Json::parse(ReadAll(dir_.File("p/summary.json")));
  const std::string csv = ReadAll(dir_.File("p/summary.csv"));
  ASSERT_TRUE(summary.contains("summary_csv"));
  EXPECT_EQ(summary["summary_csv"]["fnv1a64"], Fnv1a64Hex(csv));
  EXPECT_EQ(summary["summary_csv"]["bytes"], csv.size());
  EXPECT_NO_THROW(VerifySummaryPair(dir_.File("p/summary.json"), summary));
  // summary.json edited (a status, its checksum untouched): refused.
  const std::string json_text = ReadAll(dir_.File("p/summary.json"));
  std::string edited = json_text;
  ASSERT_NE(edited.find("\"status\":\"ok\""), std::string::npos) << edited;
  edited.replace(edited.find("\"status\":\"ok\""), 13, "\"status\":\"OK\"");
  dir_.Write("p/summary.json", edited);
  EXPECT_INPUT_ERROR(
      [&] {
        VerifySummaryPair(dir_.File("p/summary.json"), Json::parse(edited));
      },
      "content_fnv1a64", "does not match the file");
  dir_.Write("p/summary.json", json_text);
  dir_.Write("p/summary.csv", csv + "7,x\n");
  EXPECT_INPUT_ERROR(
      [&] { VerifySummaryPair(dir_.File("p/summary.json"), summary); },
      "summary_csv", "is not the one this summary names");
  PivotOptions po;
  po.rows = "controller.kd";
  EXPECT_INPUT_ERROR(
      [&] { PivotTable(dir_.File("p"), po, TableFormat::kMarkdown); },
      "summary_csv", "is not the one");
  fs::remove(dir_.File("p/summary.csv"));
  EXPECT_INPUT_ERROR(
      [&] { VerifySummaryPair(dir_.File("p/summary.json"), summary); },
      "summary_csv", "is missing");
}

TEST_F(SweepRunnerTest, AFailedMergeLeavesNothingBehind) {
  SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
  std::vector<std::string> shards;
  for (int k = 0; k < 2; ++k) {  // shard 2 of 3 never ran
    SweepOptions o = Options("s" + std::to_string(k), 1);
    o.shard_index = k;
    o.shard_count = 3;
    RunSweep(plan, o);
    shards.push_back(o.out_dir);
  }
  const std::set<std::string> before = Names(dir_.path());
  try {
    MergeSweeps(shards, dir_.File("merged"));
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find("2 variant(s) have no result"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(Names(dir_.path()), before);  // no folder, no staging left
  // Into an existing folder: nothing is written there either.
  fs::create_directories(dir_.File("existing"));
  EXPECT_THROW(MergeSweeps(shards, dir_.File("existing")), InputError);
  EXPECT_TRUE(fs::is_empty(dir_.File("existing")));
  // Into a folder of another sweep: refused before anything is copied.
  Run("another", 1, {"controller.md=0.5,2"});
  const std::set<std::string> another = Names(dir_.File("another"));
  SweepOptions o = Options("s2", 1);
  o.shard_index = 2;
  o.shard_count = 3;
  RunSweep(plan, o);
  shards.push_back(o.out_dir);
  EXPECT_THROW(MergeSweeps(shards, dir_.File("another")), InputError);
  EXPECT_EQ(Names(dir_.File("another")), another);
  // With every shard it succeeds, into a new folder.
  MergeSweeps(shards, dir_.File("merged/"));
  EXPECT_EQ(ReadAll(dir_.File("merged/summary.csv")), Run("whole", 2));
}

// --summaries: auto writes the summary files for a plan of at most
// kAutoSummaryMaxVariants (20000) variants; always and never whatever its
// size.
TEST(SweepSummaryPolicyTest, AutoWritesSummariesUpToTwentyThousandVariants) {
  EXPECT_EQ(kAutoSummaryMaxVariants, 20000);
  const SummaryPolicy automatic = ParseSummaryPolicy("auto");
  EXPECT_TRUE(WritesSummaries(automatic, 1));
  EXPECT_TRUE(WritesSummaries(automatic, 20000));
  EXPECT_FALSE(WritesSummaries(automatic, 20001));
  EXPECT_TRUE(WritesSummaries(ParseSummaryPolicy("always"), 1'000'000));
  EXPECT_FALSE(WritesSummaries(ParseSummaryPolicy("never"), 1));
  EXPECT_EQ(testing::ErrorOf([] { ParseSummaryPolicy("most"); }).file(),
            "--summaries");
}

// The summary written elsewhere from a store is the bytes written beside it.
TEST_F(SweepRunnerTest, TheStoresSummaryIsTheSameBytesWhereverItIsWritten) {
  layout_folders_ = false;
  Run("s", 2);
  WriteSweepSummary(dir_.File("s"), dir_.File("copy"));
  for (const char* name : {"summary.csv", "summary.json"})
    EXPECT_EQ(ReadAll(dir_.File(std::string("copy/") + name)),
              ReadAll(dir_.File(std::string("s/") + name)))
        << name;
}

// A row edited in the store (its params, whose result still verifies) is
// refused by name, never exported into the summaries.
TEST_F(SweepRunnerTest, TheStoresSummaryRefusesAnEditedRow) {
  layout_folders_ = false;
  Run("s", 2);
  testing::ExecOnStore(dir_.File("s"),
                       "UPDATE runs SET params = '[9]' WHERE idx = 1");
  const InputError e = testing::ErrorOf(
      [&] { WriteSweepSummary(dir_.File("s"), dir_.File("copy")); });
  EXPECT_NE(e.file().find(kStoreFileName + std::string(" (variant ")),
            std::string::npos)
      << e.what();
  EXPECT_EQ(e.path(), "timing, params, id or folder") << e.what();
  EXPECT_FALSE(fs::exists(dir_.File("copy/summary.json")));
}

}  // namespace
}  // namespace ortholab
