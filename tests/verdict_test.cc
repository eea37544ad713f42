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

const char* const kVerdictClaims = R"({
  "title": "Paper X: verdicts",
  "claims": [
    {"id": "ah", "claim": "AH of the adaptive controller", "paper": 2.0,
     "tolerance": {"rel": 0.1},
     "why": {"text": "our plant has no backlash", "table": "ah",
             "window": "whole run", "direction": "above"},
     "ours": [
       {"protocol": "sim", "experiment": "near", "metric": "ah", "expect": "reproduced"},
       {"protocol": "twice", "experiment": "twice", "metric": "ah", "expect": "differs"},
       {"protocol": "far", "experiment": "far", "metric": "ah",
        "why": {"text": "the device protocol's speed limit", "table": "ah",
                "window": "whole run", "direction": "above"},
        "expect": "not reproduced"},
       {"protocol": "failed", "experiment": "failed", "metric": "ah",
        "why": {"text": "the safety limit stops it", "table": "ah",
                "window": "whole run", "direction": "no value"},
        "expect": "not reproduced"},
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

// The results as the records of a results folder "paper".
std::vector<ResultRecord> Records(TempDir& dir,
                                  const std::map<std::string, Json>& results) {
  std::vector<ResultRecord> records;
  for (const auto& [name, result] : results)
    records.push_back({"paper/" + name, dir.File(name), result});
  return records;
}

// `check` of dir/exp/claims.json over `records`.
std::vector<CheckOutcome> CheckExp(TempDir& dir,
                                   const std::vector<ResultRecord>& records) {
  return RunChecksOnText(R"({"checks": [{"claims": "exp/claims.json"}]})",
                         dir.File("thresholds.json"), records, CheckClaims);
}

// fit's residual is the verdicts' band: <= 1 exactly on the rows whose
// verdict is "reproduced", for every compare that has a number.
TEST(VerdictTest, ClaimResidualIsAtMostOneExactlyWhenReproduced) {
  TempDir dir;
  const std::string file = dir.Write("claims.json", kVerdictClaims);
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
  std::vector<ClaimVerdict> v =
      Verdicts(dir.Write("claims.json", kVerdictClaims));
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
  EXPECT_EQ(v[3].reason,
            "the safety limit stops it (the run ended with status "
            "safety_limit)");
  EXPECT_EQ(v[4].verdict, kNotReproduced);
  EXPECT_EQ(v[4].ours, "never settles inside the band");
  // Around a zero paper value: a non-zero value outside the tolerance
  // cannot "differ" (2.5 % against 0 +- 1 is within 3 tolerances).
  EXPECT_EQ(v[5].verdict, kNotReproduced);
  EXPECT_NE(v[5].reason.find("zero on one side only"), std::string::npos)
      << v[5].reason;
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

TEST(VerdictTest, ZeroOnOneSideOnlyCannotDiffer) {
  // t_s 0 against the paper's 0.8 +- 0.3 is within 3 tolerances, yet "at
  // once" is not "0.8 s": not reproduced. Non-zero on both sides still
  // differs; zero on both is reproduced.
  TempDir dir;
  const std::string file = dir.Write("claims.json", R"({"title": "t",
    "claims": [{"id": "T2.ts", "claim": "t_s", "paper": 0.8,
                "tolerance": {"abs": 0.3},
                "ours": [{"protocol": "zero", "experiment": "zero", "metric": "settling_time_s"},
                         {"protocol": "small", "experiment": "small", "metric": "settling_time_s"}]},
               {"id": "T2.mp", "claim": "M_p", "paper": 0, "tolerance": {"abs": 1},
                "ours": [{"protocol": "zero", "experiment": "zero", "metric": "overshoot_pct"}]}]})");
  std::map<std::string, Json> results = {
      {"zero",
       Result("zero", {{"settling_time_s", 0.0}, {"overshoot_pct", 0.0}})},
      {"small", Result("small", {{"settling_time_s", 0.05}})}};
  std::vector<ClaimVerdict> v = ComputeVerdicts(
      file,
      [&](const std::string& name, std::string&) { return &results[name]; });
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0].verdict, kNotReproduced);
  EXPECT_NE(v[0].reason.find("zero on one side only"), std::string::npos)
      << v[0].reason;
  EXPECT_EQ(v[1].verdict, kDiffers);  // 0.05 against 0.8: within 3 x 0.3
  EXPECT_EQ(v[2].verdict, kReproduced);
}

TEST(VerdictTest, ASettlingTimeThatNeverComesIsLaterThanAnyInARelation) {
  // "adaptive settles faster" against a baseline that never settles holds;
  // neither of two that never settle is faster; a null that is not a
  // settling time still has no value.
  TempDir dir;
  const std::string file = dir.Write("claims.json", R"({"title": "t",
    "claims": [{"id": "T1.faster", "claim": "a settles faster", "compare": "less_than", "unit": "s",
                "paper_text": "a < b",
                "ours": [{"protocol": "a vs never", "experiment": "a", "metric": "settling_time_s",
                          "than": {"experiment": "never"}},
                         {"protocol": "never vs a", "experiment": "never", "metric": "settling_time_s",
                          "than": {"experiment": "a"}},
                         {"protocol": "never vs never", "experiment": "never",
                          "metric": "settling_time_s", "than": {"experiment": "never"}},
                         {"protocol": "null", "experiment": "a", "metric": "gap",
                          "than": {"experiment": "never", "metric": "gap"}}]}]})");
  std::map<std::string, Json> results = {
      {"a", Result("a", {{"settling_time_s", 1.5}, {"gap", 1.0}})},
      {"never",
       Result("never", {{"settling_time_s", nullptr}, {"gap", nullptr}})}};
  std::vector<ClaimVerdict> v = ComputeVerdicts(
      file,
      [&](const std::string& name, std::string&) { return &results[name]; });
  ASSERT_EQ(v.size(), 4u);
  EXPECT_EQ(v[0].verdict, kReproduced) << v[0].reason;
  EXPECT_EQ(v[0].ours, "1.5 s vs never settles (never)") << v[0].ours;
  EXPECT_EQ(v[1].verdict, kNotReproduced);
  EXPECT_EQ(v[1].ours.rfind("never settles vs 1.5", 0), 0u) << v[1].ours;
  EXPECT_EQ(v[2].verdict, kNotReproduced);
  EXPECT_EQ(v[3].verdict, kNotReproduced);
  EXPECT_NE(v[3].reason.find("is null"), std::string::npos) << v[3].reason;
}

TEST(VerdictTest, TableCountsTheVerdicts) {
  TempDir dir;
  std::string t = VerdictTable(
      "Paper X", Verdicts(dir.Write("claims.json", kVerdictClaims)),
      TableFormat::kMarkdown);
  EXPECT_EQ(t.rfind("## Paper X\n\n| claim ", 0), 0u) << t;
  EXPECT_NE(t.find("| verdict "), std::string::npos) << t;
  EXPECT_NE(t.find("\n12 rows: 4 reproduced, 1 differs, 7 not reproduced, 0 "
                   "calibrated\n"),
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
  EXPECT_EQ(ClaimExperiments(dir.Write("claims.json", kVerdictClaims)),
            (std::vector<std::string>{"near", "twice", "far", "failed"}));
}

TEST(VerdictTest, CheckFailsWhenAVerdictChanges) {
  TempDir dir;
  dir.Write("exp/claims.json", kVerdictClaims);
  std::vector<ResultRecord> records = Records(dir, Results());
  std::vector<CheckOutcome> out = CheckExp(dir, records);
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

// One claim (paper 2, +- 0.2) and one relation, each row's why stating a
// table, window and direction; `near` has ah 2.1, `twice` 3.5, `far` 40.
const char* const kReasons = R"({
  "title": "Paper X: reasons",
  "claims": [
    {"id": "T1.ah", "claim": "AH", "paper": 2.0, "tolerance": {"rel": 0.1},
     "ours": [
       {"protocol": "fits", "experiment": "twice", "metric": "ah",
        "why": {"text": "t", "table": "T1", "window": "whole run", "direction": "above"},
        "expect": "differs"},
       {"protocol": "table", "experiment": "twice", "metric": "ah",
        "why": {"text": "t", "table": "T2", "window": "whole run", "direction": "above"},
        "expect": "differs"},
       {"protocol": "window", "experiment": "twice", "metric": "ah",
        "why": {"text": "t", "table": "T1", "window": "approach", "direction": "above"},
        "expect": "differs"},
       {"protocol": "direction", "experiment": "twice", "metric": "ah",
        "why": {"text": "t", "table": "T1", "window": "whole run", "direction": "below"},
        "expect": "differs"},
       {"protocol": "null", "experiment": "near", "metric": "windows.approach.settling_time_s",
        "why": {"text": "t", "table": "T1", "window": "approach", "direction": "below"},
        "expect": "not reproduced"},
       {"protocol": "none", "experiment": "twice", "metric": "ah", "expect": "differs"},
       {"protocol": "reproduced", "experiment": "near", "metric": "ah",
        "why": {"text": "t", "table": "T9", "window": "x", "direction": "below"},
        "expect": "reproduced"}]},
    {"id": "T1.order", "claim": "a < b", "compare": "less_than", "paper_text": "a < b",
     "ours": [
       {"protocol": "relation", "experiment": "far", "metric": "ah",
        "than": {"experiment": "near", "factor": 10},
        "why": {"text": "t", "table": "T1", "window": "whole run", "direction": "below"},
        "expect": "not reproduced"}]}
  ]
})";

TEST(VerdictTest, AReasonThatDoesNotFitItsRowFailsCheck) {
  TempDir dir;
  dir.Write("exp/claims.json", kReasons);
  std::map<std::string, Json> results = Results();
  results["near"]["metrics"]["windows"]["approach"]["settling_time_s"] =
      nullptr;
  std::vector<ClaimVerdict> v = ComputeVerdicts(
      dir.File("exp/claims.json"),
      [&](const std::string& name, std::string&) { return &results[name]; });
  ASSERT_EQ(v.size(), 8u);
  EXPECT_EQ(v[0].reason_check, "");  // 3.5 is above 2: T1, whole run, above
  EXPECT_EQ(v[1].reason_check, "table T2 (the claim is T1)");
  EXPECT_EQ(v[2].reason_check, "window approach (the row scores whole run)");
  EXPECT_EQ(v[3].reason_check, "direction below (ours is above)");
  // A null metric has no side: its reason must say "no value".
  EXPECT_EQ(v[4].reason_check, "direction below (ours is no value)");
  EXPECT_EQ(v[5].reason_check, "no why states the cause");
  EXPECT_EQ(v[6].reason_check, "");  // a reproduced row shows no reason
  EXPECT_EQ(v[6].reason, "");
  // 40 against 10 x 2.1 = 21: the relation's side is ours - factor x than.
  EXPECT_EQ(v[7].verdict, kNotReproduced);
  EXPECT_EQ(v[7].reason_check, "direction below (ours is above)");
  EXPECT_NE(VerdictTable("t", v, TableFormat::kMarkdown)
                .find("[the reason does not fit: table T2 (the claim is T1)]"),
            std::string::npos);

  std::vector<ResultRecord> records;
  for (const auto& [name, result] : results)
    records.push_back({"paper/" + name, dir.File(name), result});
  std::vector<CheckOutcome> out =
      RunChecksOnText(R"({"checks": [{"claims": "exp/claims.json"}]})",
                      dir.File("thresholds.json"), records, CheckClaims);
  ASSERT_EQ(out.size(), 8u);
  const std::vector<bool> passed = {true,  false, false, false,
                                    false, false, true,  false};
  for (size_t i = 0; i < out.size(); ++i) {
    EXPECT_EQ(out[i].passed, passed[i]) << i << ": " << out[i].detail;
    if (!passed[i])
      EXPECT_NE(out[i].detail.find("the reason does not fit the row"),
                std::string::npos)
          << out[i].detail;
  }
}

// Verdicts of `text` (a claims file) over `results`, by experiment name.
std::vector<ClaimVerdict> VerdictsOf(TempDir& dir, const std::string& text,
                                     std::map<std::string, Json> results) {
  return ComputeVerdicts(
      dir.Write("claims.json", text),
      [&](const std::string& name, std::string& why) -> const Json* {
        auto it = results.find(name);
        if (it == results.end()) {
          why = "missing";
          return nullptr;
        }
        return &it->second;
      });
}

// The JSON path of the InputError `text` raises, or "(no error)".
std::string ErrorPath(TempDir& dir, const std::string& text) {
  try {
    ClaimExperiments(dir.Write("claims.json", text));
  } catch (const InputError& e) {
    return e.path();
  }
  return "(no error)";
}

TEST(VerdictTest, ACalibratedRowIsCalibratedWhateverItsNumbersAndCountedApart) {
  TempDir dir;
  const std::string text = R"({"title": "t", "claims": [
    {"id": "drag.force", "claim": "mean hand force", "paper": 2.0,
     "tolerance": {"rel": 0.1},
     "ours": [
       {"protocol": "tuned", "experiment": "near", "metric": "ah",
        "calibrated": "the drag's damping set to give the paper's force",
        "expect": "calibrated"},
       {"protocol": "tuned far", "experiment": "far", "metric": "ah",
        "calibrated": "the same damping", "expect": "calibrated"},
       {"protocol": "free", "experiment": "near", "metric": "ah",
        "expect": "reproduced"}]}]})";
  std::vector<ClaimVerdict> v = VerdictsOf(dir, text, Results());
  ASSERT_EQ(v.size(), 3u);
  // 2.1 against 2 +- 0.2 would be reproduced, 40 not reproduced: both are
  // calibrated, and need no why.
  EXPECT_EQ(v[0].verdict, kCalibrated);
  EXPECT_EQ(v[0].reason,
            "calibrated: the drag's damping set to give the paper's force (the "
            "numbers alone: reproduced)");
  EXPECT_EQ(v[1].verdict, kCalibrated);
  EXPECT_NE(v[1].reason.find("the numbers alone: not reproduced"),
            std::string::npos)
      << v[1].reason;
  EXPECT_EQ(v[1].reason_check, "");
  EXPECT_EQ(v[2].verdict, kReproduced);
  EXPECT_EQ(VerdictCounts(v, false),
            "3 rows: 1 reproduced, 0 differ, 0 not reproduced, 2 calibrated");
  EXPECT_EQ(VerdictCounts(v, true), "");

  dir.Write("exp/claims.json", text);
  std::vector<ResultRecord> records = Records(dir, Results());
  std::vector<CheckOutcome> out = CheckExp(dir, records);
  ASSERT_EQ(out.size(), 3u);
  for (const CheckOutcome& o : out) EXPECT_TRUE(o.passed) << o.detail;

  EXPECT_EQ(ErrorPath(dir, R"({"title": "t", "claims": [{"id": "a",
      "claim": "c", "paper": 1, "tolerance": {"abs": 1},
      "ours": [{"protocol": "p", "experiment": "e", "metric": "ah",
                "calibrated": ""}]}]})"),
            "claims.0.ours.0.calibrated");
  EXPECT_EQ(ErrorPath(dir, R"({"title": "t", "claims": [{"id": "a",
      "claim": "c", "paper": 1, "tolerance": {"abs": 1},
      "ours": [{"protocol": "p", "experiment": "e", "metric": "ah"},
               {"protocol": "p", "experiment": "e", "metric": "ah",
                "calibrated": "x", "reading": "y"}]}]})"),
            "claims.0.ours.1.reading");
}

TEST(VerdictTest, AReadingIsLabelledAndCountedBesideTheDefaultRow) {
  TempDir dir;
  std::vector<ClaimVerdict> v = VerdictsOf(dir, R"({"title": "t", "claims": [
    {"id": "T1.ah", "claim": "AH", "paper": 2.0, "tolerance": {"rel": 0.1},
     "why": {"text": "no actuator lag", "table": "T1", "window": "whole run",
             "direction": "above"},
     "ours": [
       {"protocol": "sim", "experiment": "far", "metric": "ah"},
       {"protocol": "sim", "experiment": "near", "metric": "ah",
        "reading": "actuator lag tau_a = 1.5 s"},
       {"protocol": "sim", "experiment": "twice", "metric": "ah",
        "reading": "actuator lag tau_a = 3 s"}]}]})",
                                           Results());
  ASSERT_EQ(v.size(), 3u);
  // The default row keeps its own verdict; the readings are scored as usual.
  EXPECT_EQ(v[0].reading, "");
  EXPECT_EQ(v[0].verdict, kNotReproduced);
  EXPECT_EQ(v[1].reading, "actuator lag tau_a = 1.5 s");
  EXPECT_EQ(v[1].verdict, kReproduced);
  EXPECT_EQ(v[2].verdict, kDiffers);
  EXPECT_EQ(v[2].reason_check, "");
  EXPECT_EQ(VerdictCounts(v, false),
            "1 row: 0 reproduced, 0 differ, 1 not reproduced, 0 calibrated");
  EXPECT_EQ(VerdictCounts(v, true),
            "readings (beside the default rows, not counted with them): 2 "
            "rows: 1 reproduced, 1 differs, 0 not reproduced, 0 calibrated");
  const std::string table = VerdictTable("t", v, TableFormat::kMarkdown);
  EXPECT_NE(table.find("| sim; reading: actuator lag tau_a = 1.5 s "),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("\n1 row: 0 reproduced, 0 differ, 1 not reproduced, 0 "
                       "calibrated; readings (beside"),
            std::string::npos)
      << table;
  // fit targets the default row only: a reading is one set-up already.
  const ClaimTargets targets = ReadClaimTargets(dir.File("claims.json"));
  ASSERT_EQ(targets.targets.size(), 1u);
  EXPECT_EQ(targets.targets[0].experiment, "far");
  // A reading never stands alone: the default row must be there.
  EXPECT_EQ(ErrorPath(dir, R"({"title": "t", "claims": [{"id": "a",
      "claim": "c", "paper": 1, "tolerance": {"abs": 1},
      "ours": [{"protocol": "p", "experiment": "e", "metric": "ah",
                "reading": "lag"}]}]})"),
            "claims.0.ours");
}

TEST(VerdictTest, FillsBandReproducesOnlyAnErrorThatFillsTheBand) {
  TempDir dir;
  // Paper: the error stays within +- 0.01 rad, and fills it: [0.5, 1] x
  // 0.01 by default.
  const std::string text = R"({"title": "t", "claims": [
    {"id": "tracking.band", "claim": "error within +- 0.01 rad", "unit": "rad",
     "compare": "fills_band", "paper": 0.01,
     "ours": [
       {"protocol": "inside", "experiment": "fill", "metric": "inside"},
       {"protocol": "fills", "experiment": "fill", "metric": "fills",
        "expect": "reproduced"},
       {"protocol": "over", "experiment": "fill", "metric": "over",
        "why": {"text": "t", "table": "tracking", "window": "whole run",
                "direction": "above"}},
       {"protocol": "under", "experiment": "fill", "metric": "under",
        "why": {"text": "t", "table": "tracking", "window": "whole run",
                "direction": "below"}},
       {"protocol": "zero", "experiment": "fill", "metric": "zero"},
       {"protocol": "far over", "experiment": "fill", "metric": "far_over"}]},
    {"id": "tracking.wide", "claim": "c", "compare": "fills_band",
     "paper": 0.01, "fill": [0.01, 1.5],
     "ours": [{"protocol": "inside", "experiment": "fill", "metric": "inside"}]}
  ]})";
  std::map<std::string, Json> results = {
      {"fill", Result("fill", {{"inside", 0.00019},
                               {"fills", 0.007},
                               {"over", 0.012},
                               {"under", 0.003},
                               {"zero", 0.0},
                               {"far_over", 0.05}})}};
  std::vector<ClaimVerdict> v = VerdictsOf(dir, text, results);
  ASSERT_EQ(v.size(), 7u);
  // 0.19 mrad against +- 10 mrad: 50 times tighter is not the paper's band.
  EXPECT_EQ(v[0].verdict, kNotReproduced);
  EXPECT_EQ(v[0].paper, "fills +- 0.01 rad (0.005 to 0.01)");
  EXPECT_NE(v[0].reason.find("ours 0.00019 outside 0.005 to 0.01"),
            std::string::npos)
      << v[0].reason;
  EXPECT_EQ(v[0].reason_check, "no why states the cause");
  EXPECT_EQ(v[1].verdict, kReproduced);
  // Within the differs factor (2) of the band's ends, on either side; the
  // direction is the side of the band ours falls on.
  EXPECT_EQ(v[2].verdict, kDiffers);
  EXPECT_EQ(v[2].reason_check, "");
  EXPECT_EQ(v[3].verdict, kDiffers);
  EXPECT_EQ(v[3].reason_check, "");
  EXPECT_EQ(v[4].verdict, kNotReproduced);  // zero is no band at all
  EXPECT_EQ(v[5].verdict, kNotReproduced);
  EXPECT_EQ(v[6].verdict, kReproduced);  // [0.0001, 0.015]

  // fit's residual: <= 1 exactly when reproduced (centre 0.0075, half 0.0025).
  const ClaimTargets targets = ReadClaimTargets(dir.File("claims.json"));
  ASSERT_EQ(targets.targets.size(), 7u);
  EXPECT_EQ(targets.targets[0].compare, "fills_band");
  EXPECT_DOUBLE_EQ(targets.targets[0].paper, 0.0075);
  EXPECT_DOUBLE_EQ(targets.targets[0].band, 0.0025);
  for (size_t i = 0; i < targets.targets.size(); ++i) {
    const ClaimTarget& t = targets.targets[i];
    const double x = results["fill"]["metrics"][t.metric].get<double>();
    EXPECT_EQ(ClaimResidual(t, x) <= 1.0, v[i].verdict == kReproduced) << i;
  }

  EXPECT_EQ(ErrorPath(dir, R"({"title": "t", "claims": [{"id": "a",
      "claim": "c", "compare": "fills_band", "paper": 1, "fill": [1, 0.5],
      "ours": [{"protocol": "p", "experiment": "e", "metric": "ah"}]}]})"),
            "claims.0.fill");
  EXPECT_EQ(ErrorPath(dir, R"({"title": "t", "claims": [{"id": "a",
      "claim": "c", "compare": "fills_band", "paper": 0,
      "ours": [{"protocol": "p", "experiment": "e", "metric": "ah"}]}]})"),
            "claims.0.paper");
  // The band is the fill: a tolerance would be a second, unused band.
  EXPECT_EQ(ErrorPath(dir, R"({"title": "t", "claims": [{"id": "a",
      "claim": "c", "compare": "fills_band", "paper": 1,
      "tolerance": {"abs": 1},
      "ours": [{"protocol": "p", "experiment": "e", "metric": "ah"}]}]})"),
            "claims.0.tolerance");
}

TEST(VerdictTest, AnAhIsReproducedOnlyWhenItsDominantPartAgrees) {
  TempDir dir;
  // The paper's parts 0 %, 0.1 N, 0.8 s weigh 0 + 0.05 + 0.16: mostly t_s.
  const std::string text = R"({"title": "t", "claims": [
    {"id": "T2.ah", "claim": "AH", "paper": 0.18, "tolerance": {"rel": 0.25},
     "parts": {"overshoot_pct": 0, "steady_error_N": 0.1,
               "settling_time_s": 0.8},
     "why": {"text": "ours overshoots", "table": "T2", "window": "whole run",
             "direction": "equal"},
     "ours": [
       {"protocol": "same parts", "experiment": "ts", "metric": "ah",
        "parts_metrics": {"overshoot_pct": "mp", "steady_error_N": "ess",
                          "settling_time_s": "ts"}, "expect": "reproduced"},
       {"protocol": "other parts", "experiment": "mp", "metric": "ah",
        "parts_metrics": {"overshoot_pct": "mp", "steady_error_N": "ess",
                          "settling_time_s": "ts"}, "expect": "differs"},
       {"protocol": "no t_s", "experiment": "unsettled", "metric": "ah",
        "parts_metrics": {"overshoot_pct": "mp", "steady_error_N": "ess",
                          "settling_time_s": "ts"}}]}]})";
  std::map<std::string, Json> results = {
      {"ts",
       Result("ts", {{"ah", 0.17}, {"mp", 0.0}, {"ess", 0.04}, {"ts", 0.75}})},
      // 0.3 x 0.5 + 0.5 x 0.02 + 0.2 x 0.1 = 0.18: the paper's AH exactly,
      // from overshoot.
      {"mp",
       Result("mp", {{"ah", 0.18}, {"mp", 0.5}, {"ess", 0.02}, {"ts", 0.1}})},
      {"unsettled",
       Result("unsettled",
              {{"ah", 0.18}, {"mp", 0.5}, {"ess", 0.02}, {"ts", nullptr}})}};
  std::vector<ClaimVerdict> v = VerdictsOf(dir, text, results);
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0].verdict, kReproduced);
  EXPECT_EQ(v[0].reason, "");
  EXPECT_EQ(v[1].verdict, kDiffers);
  EXPECT_NE(v[1].reason.find("the AH agrees but its dominant part does not"),
            std::string::npos)
      << v[1].reason;
  EXPECT_NE(v[1].reason.find("ours 0.15 + 0.01 + 0.02 (mostly overshoot_pct), "
                             "the paper's 0 + 0.05 + 0.16 (mostly "
                             "settling_time_s)"),
            std::string::npos)
      << v[1].reason;
  // The AH equals the paper's: its direction is "equal", and fits.
  EXPECT_EQ(v[1].reason_check, "");
  // A part with no value cannot confirm the AH.
  EXPECT_EQ(v[2].verdict, kDiffers);
  EXPECT_NE(v[2].reason.find("ours has no settling_time_s: ts is null"),
            std::string::npos)
      << v[2].reason;

  // Every row of a claim with parts names its part metrics; only such a
  // claim has them.
  EXPECT_EQ(ErrorPath(dir, R"({"title": "t", "claims": [{"id": "a",
      "claim": "c", "paper": 1, "tolerance": {"abs": 1},
      "parts": {"overshoot_pct": 0, "steady_error_N": 0, "settling_time_s": 1},
      "ours": [{"protocol": "p", "experiment": "e", "metric": "ah"}]}]})"),
            "claims.0.ours.0.parts_metrics");
  EXPECT_EQ(ErrorPath(dir, R"({"title": "t", "claims": [{"id": "a",
      "claim": "c", "paper": 1, "tolerance": {"abs": 1},
      "parts": {"overshoot_pct": 0, "settling_time_s": 1},
      "ours": [{"protocol": "p", "experiment": "e", "metric": "ah",
                "parts_metrics": {"overshoot_pct": "a", "steady_error_N": "b",
                                  "settling_time_s": "c"}}]}]})"),
            "claims.0.parts.steady_error_N");
  EXPECT_EQ(ErrorPath(dir, R"({"title": "t", "claims": [{"id": "a",
      "claim": "c", "paper": 1, "tolerance": {"abs": 1},
      "ours": [{"protocol": "p", "experiment": "e", "metric": "ah",
                "parts_metrics": {"overshoot_pct": "a", "steady_error_N": "b",
                                  "settling_time_s": "c"}}]}]})"),
            "claims.0.ours.0.parts_metrics");
}

TEST(VerdictTest, AWhyIsAnObjectWithItsTableWindowAndDirection) {
  TempDir dir;
  auto path_of = [&](const std::string& why) {
    try {
      ClaimExperiments(dir.Write("claims.json", R"({"title": "t", "claims": [
          {"id": "T1.a", "claim": "c", "paper": 1, "tolerance": {"abs": 1},
           "ours": [{"protocol": "p", "experiment": "e", "metric": "ah",
                     "why": )" + why + "}]}]}"));
    } catch (const InputError& e) {
      return e.path();
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(path_of(R"("a bare sentence")"), "claims.0.ours.0.why");
  EXPECT_EQ(
      path_of(R"({"text": "t", "window": "whole run", "direction": "above"})"),
      "claims.0.ours.0.why.table");
  EXPECT_EQ(path_of(R"({"text": "t", "table": "T1", "direction": "above"})"),
            "claims.0.ours.0.why.window");
  EXPECT_EQ(path_of(R"({"text": "t", "table": "T1", "window": "whole run"})"),
            "claims.0.ours.0.why.direction");
  EXPECT_EQ(path_of(R"({"text": "t", "table": "T1", "window": "whole run",
                        "direction": "higher"})"),
            "claims.0.ours.0.why.direction");
  EXPECT_EQ(path_of(R"({"text": "t", "table": "T1", "window": "whole run",
                        "direction": "above"})"),
            "(no error)");
}

}  // namespace
}  // namespace ortholab
