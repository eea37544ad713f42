// `ortholab query` (src/app/query_command.cc): the folders, then the SQL;
// rows on stdout in the format asked for; bad input exits 2 naming it.
#include <gtest/gtest.h>

#include <string>

#include "core/error.h"
#include "store_test_util.h"
#include "sweep_test_fixture.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::Contains;
using testing::RunCli;

class QueryCommandTest : public testing::SweepRunnerTest {
 protected:
  void SetUp() override {
    SweepRunnerTest::SetUp();
    Run("s", 2);
    testing::StoreFromFolders(dir_.File("s"));
  }
};

TEST_F(QueryCommandTest, PrintsRowsAndNamesBadInput) {
  testing::Cli r =
      RunCli(dir_, "query " + dir_.File("s") +
                       " 'SELECT count(*) AS n FROM variants' --format csv");
  EXPECT_EQ(r.code, kExitOk) << r.err;
  EXPECT_EQ(r.out, "n\n6\n");
  r = RunCli(dir_, "query " + dir_.File("s") +
                       " 'SELECT min(\"controller.kd\") AS kd FROM variants'"
                       " --format json");
  EXPECT_EQ(r.out, "[\n{\"kd\": 200}\n]\n") << r.err;
  r = RunCli(dir_, "query " + dir_.File("s") + " 'SELECT nope FROM variants'");
  EXPECT_EQ(r.code, kExitBadInput);
  EXPECT_TRUE(Contains(r.err, "SQL: at character 8")) << r.err;
  r = RunCli(dir_, "query 'SELECT 1'");
  EXPECT_EQ(r.code, kExitBadInput);
  EXPECT_TRUE(Contains(r.err, "expected one or more sweep folders")) << r.err;
  r = RunCli(dir_, "query " + dir_.File("s") + " 'SELECT 1' --format tex");
  EXPECT_EQ(r.code, kExitBadInput);
  EXPECT_TRUE(Contains(r.err, "--format")) << r.err;
}

// A tampered row: exit 2 naming the store, the variant and the field.
TEST_F(QueryCommandTest, ATamperedRowExitsTwoNamingItsVariantAndField) {
  const std::string id =
      ResultsStore::OpenReadOnly(dir_.File("s")).FindByIndex(1)->id;
  testing::EditStoredField(dir_.File("s"), 1, "timing", [](std::string t) {
    return t.replace(t.find("wall_time_s"), 11, "wall_time_x");
  });
  const testing::Cli r =
      RunCli(dir_, "query " + dir_.File("s") + " 'SELECT 1 AS one'");
  EXPECT_EQ(r.code, kExitBadInput);
  EXPECT_TRUE(Contains(
      r.err, dir_.File("s") + "/results.sqlite (variant " + id + "): timing"))
      << r.err;
  EXPECT_EQ(r.out, "");
}

}  // namespace
}  // namespace ortholab
