#include "report/summary_folder.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "controllers/impedance.h"
#include "core/error.h"
#include "report/results_store.h"
#include "store_edit_util.h"
#include "sweep/sweep_runner.h"
#include "sweep_test_fixture.h"
#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using testing::ReadAll;
using testing::TempDir;

void WriteSummaryForFolderTest(const std::string& dir,
                               const std::string& dest) {
  WriteSweepSummary(dir, dest);
}

// A store-only sweep's summary pair is its store's export, in a temporary
// folder gone with the object; a folder with its own pair, or a shard's
// store (variants missing), is read as itself.
TEST(SummaryFolderTest, AStoreOnlySweepIsReadFromItsExport) {
  TempDir dir;
  dir.Write("spring.xml", kSpringExampleMjcf);
  const std::string spec = dir.Write("sweep.json", testing::kSweepSpec);
  SweepOptions o = testing::ShardOptions(dir.File("s"));
  o.layout_folders = false;
  const SweepPlan plan = LoadSweepPlan(spec, {}, {}, {});
  RunSweep(plan, o);
  EXPECT_TRUE(IsStoreOnlySweep(dir.File("s")));
  std::string exported;
  {
    const SummaryFolder summary(dir.File("s"), WriteSummaryForFolderTest);
    EXPECT_TRUE(summary.exported());
    EXPECT_TRUE(summary.has_summary());
    exported = summary.path();
    EXPECT_NE(exported, dir.File("s"));
    WriteSweepSummary(dir.File("s"), dir.File("direct"));
    for (const char* name : {"summary.csv", "summary.json"})
      EXPECT_EQ(ReadAll(exported + "/" + name),
                ReadAll(dir.File(std::string("direct/") + name)))
          << name;
  }
  EXPECT_FALSE(fs::exists(exported));
  // With its own pair: itself, and the writer is not called.
  WriteSweepSummary(dir.File("s"));
  EXPECT_FALSE(IsStoreOnlySweep(dir.File("s")));
  const SummaryFolder own(dir.File("s"), nullptr);
  EXPECT_FALSE(own.exported());
  EXPECT_EQ(own.path(), dir.File("s"));
  // A shard's store: no summary yet.
  RunSweep(plan, testing::ShardOptions(dir.File("shard"), 0, 2));
  const SummaryFolder shard(dir.File("shard"), WriteSummaryForFolderTest);
  EXPECT_FALSE(shard.exported());
  EXPECT_FALSE(shard.has_summary());
  EXPECT_EQ(shard.path(), dir.File("shard"));
}

// Rows are checked once: an incomplete store's here (its rows are read as
// runs), a complete store's by the writer before its export.
TEST(SummaryFolderTest, AnEditedRowIsRefusedWhetherOrNotTheStoreIsComplete) {
  TempDir dir;
  dir.Write("spring.xml", kSpringExampleMjcf);
  const std::string spec = dir.Write("sweep.json", testing::kSweepSpec);
  const SweepPlan plan = LoadSweepPlan(spec, {}, {}, {});
  SweepOptions o = testing::ShardOptions(dir.File("s"));
  o.layout_folders = false;
  RunSweep(plan, o);
  RunSweep(plan, testing::ShardOptions(dir.File("shard"), 0, 2));
  for (const char* name : {"s", "shard"}) {
    testing::ExecOnStore(dir.File(name),
                         "UPDATE runs SET params = '[9]' WHERE idx = 0");
    const InputError e = testing::ErrorOf(
        [&] { SummaryFolder(dir.File(name), WriteSummaryForFolderTest); });
    EXPECT_NE(e.file().find(kStoreFileName + std::string(" (variant ")),
              std::string::npos)
        << name << ": " << e.what();
  }
}

}  // namespace
}  // namespace ortholab
