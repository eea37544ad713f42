// The shipped papers' claims (experiments/*/claims.json): `check` reaches
// every one through experiments/thresholds.json, and on the shipped results
// every reason fits its row (docs/verdicts.md "Reasons that fit their
// rows"), whatever verdict the rows expect.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "papers/verdict.h"
#include "report/check.h"
#include "report/results_dir.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

const fs::path kExperiments =
    fs::path(ORTHOLAB_TEST_SOURCE_DIR) / "experiments";

// experiments/*/claims.json, sorted.
std::set<std::string> ShippedClaims() {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(kExperiments)) {
    const fs::path file = e.path() / "claims.json";
    if (fs::is_regular_file(file)) out.insert(fs::canonical(file).string());
  }
  return out;
}

// The claims files `check experiments/thresholds.json RESULTS` evaluates,
// with the rows whose reason does not fit ("FILE ID (PROTOCOL): what").
struct Reasons {
  std::set<std::string> files;
  std::vector<std::string> misfits;
  int rows = 0;
};

Reasons CheckReasons(const std::vector<ResultRecord>& results) {
  Reasons out;
  RunChecks((kExperiments / "thresholds.json").string(), results,
            [&](const ClaimsCheck& c, const ResultLookup& lookup) {
              out.files.insert(fs::canonical(c.file).string());
              std::vector<CheckOutcome> outcomes;
              for (const ClaimVerdict& v : ComputeVerdicts(c.file, lookup)) {
                ++out.rows;
                if (!v.reason_check.empty()) {
                  out.misfits.push_back(c.file + " " + v.id + " (" +
                                        v.protocol + "): " + v.reason_check);
                }
                outcomes.push_back(CheckOutcome{});
              }
              return outcomes;
            });
  return out;
}

TEST(ShippedClaimsTest, CheckReachesBothPapersClaims) {
  const std::set<std::string> shipped = ShippedClaims();
  ASSERT_GE(shipped.size(), 2u);  // paper_a, paper_b
  // With no results every row is "not reproduced" for want of a run; the
  // files reached are what matters here.
  EXPECT_EQ(CheckReasons({}).files, shipped);
}

// On the shipped experiments' results: scripts/test runs them once and
// hands ctest the folder as ORTHOLAB_REFERENCE_RESULTS (a skip without it,
// never a pass).
TEST(ShippedClaimsTest, EveryReasonFitsItsRowOnTheShippedResults) {
  const char* results = std::getenv("ORTHOLAB_REFERENCE_RESULTS");
  if (results == nullptr || *results == '\0')
    GTEST_SKIP() << "ORTHOLAB_REFERENCE_RESULTS (scripts/run-experiments' "
                    "folder) is not set";
  const Reasons reasons = CheckReasons(CollectResults({results}));
  EXPECT_EQ(reasons.files, ShippedClaims());
  EXPECT_GT(reasons.rows, 0);
  std::string all;
  for (const std::string& m : reasons.misfits) all += m + "\n";
  EXPECT_TRUE(reasons.misfits.empty()) << all;
}

}  // namespace
}  // namespace ortholab
