#include "papers/verdict.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "core/error.h"
#include "report/check.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::TempDir;

// A result with status and metrics as `run` writes them.
Json Result(const std::string& name, Json metrics,
            const std::string& status = "ok") {
  return {{"experiment", name}, {"status", status}, {"metrics", metrics}};
}

const char* const kClaims = R"({
  "title": "Paper X: verdicts",
  "claims": [
    {"id": "ah", "claim": "AH of the adaptive controller", "paper": 2.0,
     "tolerance": {"rel": 0.1}, "why": "our plant has no backlash",
     "ours": [
       {"protocol": "sim", "experiment": "near", "metric": "ah", "expect": "reproduced"},
       {"protocol": "twice", "experiment": "twice", "metric": "ah", "expect": "differs"},
       {"protocol": "far", "experiment": "far", "metric": "ah",
        "why": "the device protocol's speed limit", "expect": "not reproduced"},
       {"protocol": "failed", "experiment": "failed", "metric": "ah", "expect": "not reproduced"},
       {"protocol": "unsettled", "experiment": "near", "metric": "settling_time_s"}
     ]},
    {"id": "zero", "claim": "no overshoot", "paper": 0, "unit": "%",
     "tolerance": {"abs": 1},
     "ours": [{"protocol": "sim", "experiment": "near", "metric": "overshoot_pct"},
              {"protocol": "far", "experiment": "far", "metric": "overshoot_pct"}]},
    {"id": "bound", "claim": "within 2 N", "paper": 2, "compare": "at_most",
     "tolerance": {"abs": 0.1},
     "ours": [{"protocol": "sim", "experiment": "near", "metric": "max_error"},
              {"protocol": "far", "experiment": "far", "metric": "max_error"}]},
    {"id": "order", "claim": "adaptive beats fixed", "compare": "less_than",
     "paper_text": "adaptive < fixed",
     "ours": [{"protocol": "sim", "experiment": "near", "metric": "ah",
               "than": {"experiment": "far"}},
              {"protocol": "rev", "experiment": "far", "metric": "ah",
               "than": {"experiment": "near"}},
              {"protocol": "factor", "experiment": "far", "metric": "ah",
               "than": {"experiment": "near", "factor": 20}}]}
  ]
})";

std::map<std::string, Json> Results() {
  return {
      {"near", Result("near", {{"ah", 2.1},
                               {"settling_time_s", nullptr},
                               {"overshoot_pct", 2.5},
                               {"max_error", 2.05}})},
      {"twice", Result("twice", {{"ah", 3.5}})},
      {"far",
       Result("far",
              {{"ah", 40.0}, {"overshoot_pct", 99.0}, {"max_error", 9.0}})},
      {"failed", Result("failed", {{"ah", 2.0}}, "safety_limit")},
  };
}

std::vector<ClaimVerdict> Verdicts(const std::string& file) {
  std::map<std::string, Json> results = Results();
  return ComputeVerdicts(
      file, [&](const std::string& name, std::string& why) -> const Json* {
        auto it = results.find(name);
        if (it == results.end()) {
          why = "missing";
          return nullptr;
        }
        return &it->second;
      });
}

// fit's residual is the verdicts' band: <= 1 exactly on the rows whose
// verdict is "reproduced", for every compare that has a number.
TEST(VerdictTest, ClaimResidualIsAtMostOneExactlyWhenReproduced) {
  TempDir dir;
  const std::string file = dir.Write("claims.json", kClaims);
  const ClaimTargets targets = ReadClaimTargets(file);
  EXPECT_EQ(targets.ids,
            (std::vector<std::string>{"ah", "zero", "bound", "order"}));
  EXPECT_EQ(targets.relations, std::vector<std::string>{"order"});
  ASSERT_EQ(targets.targets.size(), 9u);
  EXPECT_EQ(targets.targets[1].json_path, "claims.0.ours.1");
  EXPECT_DOUBLE_EQ(targets.targets[0].band, 0.2);  // rel 0.1 of 2
  const std::map<std::string, Json> results = Results();
  const std::vector<ClaimVerdict> verdicts = Verdicts(file);
  int compared = 0;
  for (size_t i = 0; i < targets.targets.size(); ++i) {
    const ClaimTarget& t = targets.targets[i];
    const Json& r = results.at(t.experiment);
    const Json* v =
        r["metrics"].contains(t.metric) ? &r["metrics"][t.metric] : nullptr;
    if (r["status"] != "ok" || v == nullptr || !v->is_number()) continue;
    ++compared;
    EXPECT_EQ(ClaimResidual(t, v->get<double>()) <= 1.0,
              verdicts[i].verdict == kReproduced)
        << t.id << " " << t.protocol;
  }
  EXPECT_EQ(compared, 7);
  // ah 2.1 against 2 +- 0.2; at_most 2 (band 0.1): 2.05 is half a band
  // over, 1.5 under the bound counts 0, 9 is 70 bands over; a zero band is
  // 0 on the value, infinite off it.
  EXPECT_DOUBLE_EQ(ClaimResidual(targets.targets[0], 2.1), 0.5);
  EXPECT_NEAR(ClaimResidual(targets.targets[7], 2.05), 0.5, 1e-9);
  EXPECT_EQ(ClaimResidual(targets.targets[7], 1.5), 0.0);
  EXPECT_NEAR(ClaimResidual(targets.targets[8], 9.0), 70.0, 1e-9);
  ClaimTarget exact = targets.targets[0];
  exact.band = 0.0;
  EXPECT_EQ(ClaimResidual(exact, 2.0), 0.0);
  EXPECT_EQ(ClaimResidual(exact, 2.1), HUGE_VAL);
}

TEST(VerdictTest, VerdictsComeFromTheNumbersAndTheTolerances) {
  TempDir dir;
  std::vector<ClaimVerdict> v = Verdicts(dir.Write("claims.json", kClaims));
  ASSERT_EQ(v.size(), 12u);
  // 2.1 is within 10 % of 2.
  EXPECT_EQ(v[0].verdict, kReproduced);
  EXPECT_EQ(v[0].reason, "");
  EXPECT_EQ(v[0].paper, "2 (+- 0.2)");
  // 3.5 is outside the tolerance but within a factor of 2.
  EXPECT_EQ(v[1].verdict, kDiffers);
  EXPECT_NE(v[1].reason.find("our plant has no backlash"), std::string::npos);
  EXPECT_NE(v[1].reason.find("ours 3.5 against 2"), std::string::npos)
      << v[1].reason;
  // 40 is 20 times the paper's value; the protocol's own reason is shown.
  EXPECT_EQ(v[2].verdict, kNotReproduced);
  EXPECT_EQ(v[2].reason.rfind("the device protocol's speed limit", 0), 0u)
      << v[2].reason;
  // A run that did not finish gives no number, whatever its metrics hold.
  EXPECT_EQ(v[3].verdict, kNotReproduced);
  EXPECT_EQ(v[3].reason, "the run ended with status safety_limit");
  EXPECT_EQ(v[4].verdict, kNotReproduced);
  EXPECT_EQ(v[4].ours, "never settles inside the band");
  // Around a zero paper value: within 1, within 3 tolerances, far.
  EXPECT_EQ(v[5].verdict, kDiffers);  // 2.5 % against 0 +- 1
  EXPECT_EQ(v[5].ours, "2.5 %");
  EXPECT_EQ(v[6].verdict, kNotReproduced);
  // A bound: 2.05 <= 2 + 0.1; 9 is more than twice the bound.
  EXPECT_EQ(v[7].verdict, kReproduced);
  EXPECT_EQ(v[7].paper, "<= 2 (+- 0.1)");
  EXPECT_EQ(v[8].verdict, kNotReproduced);
  // A relation between two runs holds or does not.
  EXPECT_EQ(v[9].verdict, kReproduced);
  EXPECT_EQ(v[10].verdict, kNotReproduced);
  EXPECT_EQ(v[10].paper, "adaptive < fixed");
  // 40 is below 20 x 2.1 = 42: the factor scales the other run.
  EXPECT_EQ(v[11].verdict, kReproduced);
  EXPECT_EQ(v[11].ours, "40 vs 20 x 2.1 (near)");
}

TEST(VerdictTest, TableCountsTheVerdicts) {
  TempDir dir;
  std::string t =
      VerdictTable("Paper X", Verdicts(dir.Write("claims.json", kClaims)),
                   TableFormat::kMarkdown);
  EXPECT_EQ(t.rfind("## Paper X\n\n| claim ", 0), 0u) << t;
  EXPECT_NE(t.find("| verdict "), std::string::npos) << t;
  EXPECT_NE(t.find("\n12 rows: 4 reproduced, 2 differ, 6 not reproduced\n"),
            std::string::npos)
      << t;
}

TEST(VerdictTest, MalformedClaimsAreInputErrorsWithPaths) {
  TempDir dir;
  auto path_of = [&](const std::string& text) {
    try {
      ClaimExperiments(dir.Write("claims.json", text));
    } catch (const InputError& e) {
      return e.path();
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(path_of(R"({"title": "t", "claims": []})"), "claims");
  EXPECT_EQ(path_of(R"({"title": "t", "claims": [{"id": "a", "claim": "c",
      "paper": 1, "ours": [{"protocol": "p", "experiment": "e", "metric": "ah"}]}]})"),
            "claims.0.tolerance");
  EXPECT_EQ(path_of(R"({"title": "t", "claims": [{"id": "a", "claim": "c",
      "compare": "less_than", "paper_text": "x",
      "ours": [{"protocol": "p", "experiment": "e", "metric": "ah"}]}]})"),
            "claims.0.ours.0.than");
  EXPECT_EQ(path_of(R"({"title": "t", "claims": [{"id": "a", "claim": "c",
      "paper": 1, "tolerance": {"abs": 1},
      "ours": [{"protocol": "p", "experiment": "e", "metric": "ah",
                "expect": "maybe"}]}]})"),
            "claims.0.ours.0.expect");
  EXPECT_EQ(ClaimExperiments(dir.Write("claims.json", kClaims)),
            (std::vector<std::string>{"near", "twice", "far", "failed"}));
}

TEST(VerdictTest, CheckFailsWhenAVerdictChanges) {
  TempDir dir;
  dir.Write("exp/claims.json", kClaims);
  std::vector<ResultRecord> records;
  for (const auto& [name, result] : Results())
    records.push_back({"paper/" + name, dir.File(name), result});
  std::vector<CheckOutcome> out =
      RunChecksOnText(R"({"checks": [{"claims": "exp/claims.json"}]})",
                      dir.File("thresholds.json"), records, CheckClaims);
  ASSERT_EQ(out.size(), 12u);
  EXPECT_TRUE(out[0].passed) << out[0].detail;  // reproduced, as expected
  EXPECT_TRUE(out[1].passed) << out[1].detail;
  EXPECT_TRUE(out[2].passed) << out[2].detail;
  EXPECT_FALSE(out[4].passed);  // a row without expect is not guarded
  EXPECT_NE(out[4].detail.find("no expect"), std::string::npos);

  // The near run drifts out of the tolerance: its "reproduced" row fails.
  records[2].result["metrics"]["ah"] = 2.5;
  ASSERT_EQ(records[2].id, "paper/near");
  out = RunChecksOnText(R"({"checks": [{"claims": "exp/claims.json"}]})",
                        dir.File("thresholds.json"), records, CheckClaims);
  EXPECT_FALSE(out[0].passed);
  EXPECT_NE(out[0].detail.find("verdict differs"), std::string::npos)
      << out[0].detail;

  records[2].result["metrics"]["ah"] = 2.1;

  // A sweep variant elsewhere with the name of a run: ambiguous, unless the
  // check looks only under the paper's results.
  records.push_back({"sweep/v1", dir.File("v1"), Results()["near"]});
  out = RunChecksOnText(R"({"checks": [{"claims": "exp/claims.json"}]})",
                        dir.File("thresholds.json"), records, CheckClaims);
  EXPECT_FALSE(out[0].passed);
  out = RunChecksOnText(
      R"({"checks": [{"claims": "exp/claims.json", "results": "paper"}]})",
      dir.File("thresholds.json"), records, CheckClaims);
  EXPECT_TRUE(out[0].passed) << out[0].detail;

  try {
    RunChecksOnText(R"({"checks": [{"claims": "nowhere/claims.json"}]})",
                    dir.File("thresholds.json"), records, CheckClaims);
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "checks.0.claims");
  }
}

}  // namespace
}  // namespace ortholab
