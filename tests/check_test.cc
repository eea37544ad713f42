#include "report/check.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "papers/verdict.h"
#include "sealed_result.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::Contains;
using testing::Lines;
using testing::MarkdownCells;

namespace fs = std::filesystem;

// Result folders and a thresholds file in a scratch directory.
class CheckTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    root_ =
        fs::temp_directory_path() /
        ("ortholab_check_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(root_);
    fs::create_directories(root_ / "RESULTS");
    WriteResult(
        "spring_1dof_impedance", "spring_1dof_impedance", "ok",
        {{"steady_error", 20.2},
         {"ah", 2.5},
         {"signal", "fz"},
         {"windows",
          {{"after_step", {{"settling_time_s", nullptr}, {"ah", nullptr}}},
           {"late", {{"error", "window holds fewer than 2 samples"}}}}}});
    WriteResult("paper_a/t1_adaptive", "t1_adaptive", "ok",
                {{"ah", 1.5}, {"windows", Json::object()}});
    WriteResult("paper_a/t1_impedance", "t1_impedance", "ok",
                {{"ah", 2.12}, {"windows", Json::object()}});
    WriteResult("paper_b/t1_adaptive", "t1_adaptive", "ok",
                {{"ah", 1.4}, {"windows", Json::object()}});
    WriteResult("unstable", "unstable", "diverged",
                {{"ah", 0.1}, {"windows", Json::object()}});
    WriteResult("broken", "broken", "error",
                {{"error", "window holds fewer than 2 samples"}});
    results_ = CollectResults({(root_ / "RESULTS").string()});
    thresholds_ = (root_ / "thresholds.json").string();
  }
  void TearDown() override { fs::remove_all(root_); }

  void WriteResult(const std::string& id, const std::string& experiment,
                   const std::string& status, const Json& metrics) {
    fs::path dir = root_ / "RESULTS" / id;
    fs::create_directories(dir);
    Json result = {{"schema_version", 1}, {"experiment", experiment},
                   {"status", status},    {"message", ""},
                   {"metrics", metrics},  {"steps", 100},
                   {"sim_time_s", 1.0}};
    testing::WriteSealedResult(dir.string(), result);
  }

  void WriteThresholds(const std::string& text) {
    std::ofstream(thresholds_) << text;
  }

  // Runs one check given as a JSON object.
  CheckOutcome One(const Json& check) {
    WriteThresholds(Json{{"checks", Json::array({check})}}.dump());
    auto out = RunChecks(thresholds_, results_);
    EXPECT_EQ(out.size(), 1u);
    return out.empty() ? CheckOutcome{} : out[0];
  }

  // The InputError RunChecks throws for the thresholds `text`.
  InputError Error(const std::string& text) {
    WriteThresholds(text);
    try {
      RunChecks(thresholds_, results_);
    } catch (const InputError& e) {
      return e;
    }
    ADD_FAILURE() << "RunChecks accepted " << text;
    return InputError("", "", "");
  }

  fs::path root_;
  std::vector<ResultRecord> results_;
  std::string thresholds_;
};

TEST_F(CheckTest, MinAndMax) {
  auto in = One({{"experiment", "spring_1dof_impedance"},
                 {"metric", "steady_error"},
                 {"max", 21.0},
                 {"min", 19.0},
                 {"note", "closed form 20.2 N"}});
  EXPECT_TRUE(in.passed) << in.detail;
  EXPECT_EQ(in.experiment, "spring_1dof_impedance");
  EXPECT_EQ(in.metric, "steady_error");
  ASSERT_TRUE(in.value.has_value());
  EXPECT_DOUBLE_EQ(*in.value, 20.2);
  EXPECT_EQ(in.condition, ">= 19 and <= 21");
  EXPECT_EQ(in.detail, "closed form 20.2 N");

  auto over = One({{"experiment", "spring_1dof_impedance"},
                   {"metric", "steady_error"},
                   {"max", 20.0}});
  EXPECT_FALSE(over.passed);
  EXPECT_EQ(over.condition, "<= 20");
  EXPECT_EQ(over.detail, "20.2 > max 20");

  auto under = One({{"experiment", "spring_1dof_impedance"},
                    {"metric", "steady_error"},
                    {"min", 20.5}});
  EXPECT_FALSE(under.passed);
  EXPECT_EQ(under.detail, "20.2 < min 20.5");

  // Bounds are inclusive.
  EXPECT_TRUE(One({{"experiment", "spring_1dof_impedance"},
                   {"metric", "steady_error"},
                   {"min", 20.2},
                   {"max", 20.2}})
                  .passed);
}

TEST_F(CheckTest, LessThanAnotherResult) {
  auto better = One({{"experiment", "paper_a/t1_adaptive"},
                     {"metric", "ah"},
                     {"less_than",
                      {{"experiment", "paper_a/t1_impedance"},
                       {"metric", "ah"},
                       {"factor", 1.0}}}});
  EXPECT_TRUE(better.passed) << better.detail;
  EXPECT_EQ(better.condition, "< 1 x paper_a/t1_impedance ah (2.12)");
  EXPECT_DOUBLE_EQ(*better.value, 1.5);

  // The reference metric defaults to the check's; factor to 1.
  auto worse = One({{"experiment", "paper_a/t1_impedance"},
                    {"metric", "ah"},
                    {"less_than", {{"experiment", "paper_a/t1_adaptive"}}}});
  EXPECT_FALSE(worse.passed);
  EXPECT_EQ(worse.condition, "< 1 x paper_a/t1_adaptive ah (1.5)");
  EXPECT_EQ(worse.detail, "2.12 is not < 1.5");

  auto factor =
      One({{"experiment", "paper_a/t1_adaptive"},
           {"metric", "ah"},
           {"less_than",
            {{"experiment", "paper_a/t1_impedance"}, {"factor", 0.5}}}});
  EXPECT_FALSE(factor.passed);  // 1.5 < 1.06 is false
  EXPECT_EQ(factor.condition, "< 0.5 x paper_a/t1_impedance ah (2.12)");

  // Equal is not less.
  EXPECT_FALSE(One({{"experiment", "paper_a/t1_adaptive"},
                    {"metric", "ah"},
                    {"less_than", {{"experiment", "paper_a/t1_adaptive"}}}})
                   .passed);

  // Another metric of the reference: 2.5 < 0.125 * 20.2 = 2.525.
  auto cross = One({{"experiment", "spring_1dof_impedance"},
                    {"metric", "ah"},
                    {"less_than",
                     {{"experiment", "spring_1dof_impedance"},
                      {"metric", "steady_error"},
                      {"factor", 0.125}}}});
  EXPECT_TRUE(cross.passed) << cross.detail;

  // Combined with max: both must hold.
  auto both = One({{"experiment", "paper_a/t1_adaptive"},
                   {"metric", "ah"},
                   {"max", 1.0},
                   {"less_than", {{"experiment", "paper_a/t1_impedance"}}}});
  EXPECT_FALSE(both.passed);
  EXPECT_EQ(both.condition, "<= 1 and < 1 x paper_a/t1_impedance ah (2.12)");
  EXPECT_EQ(both.detail, "1.5 > max 1");
}

TEST_F(CheckTest, LessThanFailsWhenTheReferenceIsMissingOrNotOk) {
  auto missing = One({{"experiment", "paper_a/t1_adaptive"},
                      {"metric", "ah"},
                      {"less_than", {{"experiment", "paper_a/nope"}}}});
  EXPECT_FALSE(missing.passed);
  EXPECT_EQ(missing.condition, "< 1 x paper_a/nope ah (missing)");
  EXPECT_TRUE(Contains(missing.detail, "missing")) << missing.detail;

  auto no_metric = One(
      {{"experiment", "paper_a/t1_adaptive"},
       {"metric", "ah"},
       {"less_than",
        {{"experiment", "paper_a/t1_impedance"}, {"metric", "rms_error"}}}});
  EXPECT_FALSE(no_metric.passed);
  EXPECT_TRUE(Contains(no_metric.detail, "missing")) << no_metric.detail;

  auto diverged =
      One({{"experiment", "paper_a/t1_adaptive"},
           {"metric", "ah"},
           {"less_than", {{"experiment", "unstable"}, {"factor", 100}}}});
  EXPECT_FALSE(diverged.passed);
  EXPECT_TRUE(Contains(diverged.detail, "diverged")) << diverged.detail;
}

TEST_F(CheckTest, StatusIsOkUnlessGiven) {
  auto implicit =
      One({{"experiment", "unstable"}, {"metric", "ah"}, {"max", 1.0}});
  EXPECT_FALSE(implicit.passed);
  EXPECT_DOUBLE_EQ(*implicit.value, 0.1);
  EXPECT_EQ(implicit.detail, "status diverged, expected ok");

  auto expected = One({{"experiment", "unstable"}, {"status", "diverged"}});
  EXPECT_TRUE(expected.passed) << expected.detail;
  EXPECT_EQ(expected.condition, "status diverged");
  EXPECT_EQ(expected.metric, "");
  EXPECT_FALSE(expected.value.has_value());

  auto with_metric = One({{"experiment", "unstable"},
                          {"metric", "ah"},
                          {"max", 1.0},
                          {"status", "diverged"}});
  EXPECT_TRUE(with_metric.passed) << with_metric.detail;

  auto wrong =
      One({{"experiment", "spring_1dof_impedance"}, {"status", "diverged"}});
  EXPECT_FALSE(wrong.passed);
  EXPECT_EQ(wrong.detail, "status ok, expected diverged");

  EXPECT_TRUE(
      One({{"experiment", "spring_1dof_impedance"}, {"status", "ok"}}).passed);
}

TEST_F(CheckTest, MissingResultOrMetricFails) {
  auto no_result =
      One({{"experiment", "paper_c/t9"}, {"metric", "ah"}, {"max", 9.0}});
  EXPECT_FALSE(no_result.passed);
  EXPECT_FALSE(no_result.value.has_value());
  EXPECT_EQ(no_result.detail.rfind("missing", 0), 0u) << no_result.detail;

  auto no_status_result = One({{"experiment", "paper_c/t9"}, {"status", "ok"}});
  EXPECT_FALSE(no_status_result.passed);

  auto no_metric = One({{"experiment", "spring_1dof_impedance"},
                        {"metric", "overshoot_pct"},
                        {"max", 9.0}});
  EXPECT_FALSE(no_metric.passed);
  EXPECT_EQ(no_metric.detail.rfind("missing", 0), 0u) << no_metric.detail;

  auto null_metric = One({{"experiment", "spring_1dof_impedance"},
                          {"metric", "windows.after_step.settling_time_s"},
                          {"max", 9.0}});
  EXPECT_FALSE(null_metric.passed);
  EXPECT_FALSE(null_metric.value.has_value());
  EXPECT_TRUE(Contains(null_metric.detail, "missing")) << null_metric.detail;
  EXPECT_TRUE(Contains(null_metric.detail, "null")) << null_metric.detail;

  // A window that could not be scored says why.
  auto bad_window = One({{"experiment", "spring_1dof_impedance"},
                         {"metric", "windows.late.ah"},
                         {"max", 9.0}});
  EXPECT_FALSE(bad_window.passed);
  EXPECT_TRUE(Contains(bad_window.detail, "fewer than 2 samples"))
      << bad_window.detail;

  // A status-only check passes even without metrics, with a metric it fails.
  EXPECT_TRUE(One({{"experiment", "broken"}, {"status", "error"}}).passed);
  EXPECT_FALSE(One({{"experiment", "broken"},
                    {"metric", "ah"},
                    {"status", "error"},
                    {"max", 1.0}})
                   .passed);

  auto not_number = One({{"experiment", "spring_1dof_impedance"},
                         {"metric", "signal"},
                         {"max", 9.0}});
  EXPECT_FALSE(not_number.passed);
  EXPECT_TRUE(Contains(not_number.detail, "not a number")) << not_number.detail;
}

// A claim row whose run is missing or failed fails whatever it expects:
// "not reproduced" must come from a run's numbers.
TEST_F(CheckTest, AClaimWithoutAnOkRunFailsWhateverItExpects) {
  fs::create_directories(root_ / "claims");
  std::ofstream(root_ / "claims/claims.json") << R"({
    "title": "t",
    "claims": [{"id": "c", "claim": "AH", "paper": 2.0,
                "tolerance": {"rel": 0.1},
                "why": {"text": "no number", "table": "c",
                        "window": "whole run", "direction": "no value"},
                "ours": [
      {"protocol": "gone", "experiment": "nowhere", "metric": "ah",
       "expect": "not reproduced"},
      {"protocol": "diverged", "experiment": "unstable", "metric": "ah",
       "expect": "not reproduced"},
      {"protocol": "near", "experiment": "t1_impedance", "metric": "ah",
       "expect": "reproduced"},
      {"protocol": "named", "experiment": "unstable", "metric": "ah",
       "status": "diverged", "expect": "not reproduced"},
      {"protocol": "named, ran ok", "experiment": "t1_impedance",
       "metric": "nope", "status": "diverged", "expect": "not reproduced"}]}]})";
  WriteThresholds(R"({"checks": [{"claims": "claims/claims.json"}]})");
  const std::vector<CheckOutcome> out =
      RunChecks(thresholds_, results_, CheckClaims);
  ASSERT_EQ(out.size(), 5u);
  // A row that names the failed status it expects passes on that status
  // only.
  EXPECT_TRUE(out[3].passed) << out[3].detail;
  EXPECT_FALSE(out[4].passed) << out[4].detail;
  EXPECT_TRUE(Contains(out[4].detail, "the row expects diverged"))
      << out[4].detail;
  EXPECT_FALSE(out[0].passed) << out[0].detail;
  EXPECT_TRUE(Contains(out[0].detail, "no usable run")) << out[0].detail;
  EXPECT_FALSE(out[1].passed) << out[1].detail;
  EXPECT_TRUE(Contains(out[1].detail, "status diverged")) << out[1].detail;
  EXPECT_TRUE(out[2].passed) << out[2].detail;  // an ok run's numbers
}

// A result edited by hand (checksum untouched) is refused with its file
// named, so no check can pass on it.
TEST_F(CheckTest, AHandEditedResultIsRefused) {
  const fs::path file = root_ / "RESULTS/unstable/result.json";
  Json r = Json::parse(testing::ReadAll(file.string()));
  r["status"] = "ok";
  std::ofstream(file) << DumpJson(r);
  EXPECT_INPUT_ERROR([&] { CollectResults({(root_ / "RESULTS").string()}); },
                     "", "not a verified result: content_fnv1a64");
}

TEST_F(CheckTest, MatchesByIdThenByUniqueExperimentName) {
  // "t1_impedance" is no id, but the experiment field of one result.
  auto by_name =
      One({{"experiment", "t1_impedance"}, {"metric", "ah"}, {"max", 3.0}});
  EXPECT_TRUE(by_name.passed) << by_name.detail;
  EXPECT_DOUBLE_EQ(*by_name.value, 2.12);

  // Two results are experiment "t1_adaptive".
  auto ambiguous =
      One({{"experiment", "t1_adaptive"}, {"metric", "ah"}, {"max", 3.0}});
  EXPECT_FALSE(ambiguous.passed);
  EXPECT_EQ(ambiguous.detail.rfind("ambiguous", 0), 0u) << ambiguous.detail;

  // An id wins over experiment names.
  EXPECT_DOUBLE_EQ(*One({{"experiment", "paper_b/t1_adaptive"},
                         {"metric", "ah"},
                         {"max", 3.0}})
                        .value,
                   1.4);
}

TEST_F(CheckTest, TableAndSummaryLine) {
  WriteThresholds(R"({"checks": [
    {"experiment": "spring_1dof_impedance", "metric": "steady_error",
     "max": 21.0, "min": 19.0, "note": "closed form 20.2 N"},
    {"experiment": "paper_a/t1_adaptive", "metric": "ah",
     "less_than": {"experiment": "paper_a/t1_impedance", "metric": "ah",
                   "factor": 1.0}},
    {"experiment": "unstable", "status": "ok"},
    {"experiment": "missing_run", "metric": "ah", "max": 1},
    {"experiment": "spring_1dof_impedance", "metric": "ah", "max": 1}
  ]})");
  const auto outcomes = RunChecks(thresholds_, results_);
  ASSERT_EQ(outcomes.size(), 5u);
  EXPECT_EQ(outcomes[0].passed, true);
  EXPECT_EQ(outcomes[1].passed, true);
  EXPECT_EQ(outcomes[2].passed, false);
  EXPECT_EQ(outcomes[3].passed, false);
  EXPECT_EQ(outcomes[4].passed, false);

  const std::string table = CheckTable(outcomes);
  const auto lines = Lines(table);
  ASSERT_EQ(lines.size(), 9u) << table;
  EXPECT_EQ(lines.back(), "2 passed, 3 failed");
  EXPECT_EQ(lines[7], "");
  EXPECT_EQ(table.back(), '\n');
  EXPECT_EQ(MarkdownCells(lines[0]),
            (std::vector<std::string>{"result", "experiment", "metric", "value",
                                      "condition", "detail"}));
  EXPECT_EQ(MarkdownCells(lines[2]),
            (std::vector<std::string>{"PASS", "spring_1dof_impedance",
                                      "steady_error", "20.2", ">= 19 and <= 21",
                                      "closed form 20.2 N"}));
  EXPECT_EQ(
      MarkdownCells(lines[3]),
      (std::vector<std::string>{"PASS", "paper_a/t1_adaptive", "ah", "1.5",
                                "< 1 x paper_a/t1_impedance ah (2.12)", "-"}));
  EXPECT_EQ(MarkdownCells(lines[4]),
            (std::vector<std::string>{"FAIL", "unstable", "-", "-", "status ok",
                                      "status diverged, expected ok"}));
  const auto missing = MarkdownCells(lines[5]);
  ASSERT_EQ(missing.size(), 6u);
  EXPECT_EQ(missing[0], "FAIL");
  EXPECT_EQ(missing[1], "missing_run");
  EXPECT_EQ(missing[3], "-");
  EXPECT_EQ(missing[5].rfind("missing", 0), 0u);
  EXPECT_EQ(MarkdownCells(lines[6]),
            (std::vector<std::string>{"FAIL", "spring_1dof_impedance", "ah",
                                      "2.5", "<= 1", "2.5 > max 1"}));

  EXPECT_EQ(Lines(CheckTable({})).back(), "0 passed, 0 failed");
  EXPECT_EQ(Lines(CheckTable({outcomes[2]})).back(), "0 passed, 1 failed");
}

TEST_F(CheckTest, BadThresholdFilesNameThePath) {
  struct Case {
    std::string text, path, says;
  };
  const std::vector<Case> cases = {
      {R"({"checks": [{"experiment": "x", "metric": "ah", "max": 1},
                      {"experiment": "x", "metric": "ah", "maximum": 1}]})",
       "checks.1.maximum", "unknown key"},
      {R"({"checks": [{"experiment": "x", "metric": "ah"}]})", "checks.0",
       "condition"},
      {R"({"checks": [{"experiment": "x", "note": "n"}]})", "checks.0",
       "condition"},
      {R"({"checks": [{"experiment": "x", "metric": "ah", "max": "21"}]})",
       "checks.0.max", "number"},
      {R"({"checks": [{"experiment": "x", "metric": "ah", "min": true}]})",
       "checks.0.min", "number"},
      {R"({"checks": [{"experiment": 3, "status": "ok"}]})",
       "checks.0.experiment", "string"},
      {R"({"checks": [{"status": "ok"}]})", "checks.0.experiment", "missing"},
      {R"({"checks": [{"experiment": "x", "status": "fine"}]})",
       "checks.0.status", "expected one of"},
      {R"({"checks": [{"experiment": "x", "status": 1}]})", "checks.0.status",
       "string"},
      {R"({"checks": [{"experiment": "x", "max": 1}]})", "checks.0.metric",
       "metric"},
      {R"({"checks": [{"experiment": "x", "metric": "a..b", "max": 1}]})",
       "checks.0.metric", "dotted"},
      {R"({"checks": [{"experiment": "x", "metric": "ah", "min": 2, "max": 1}]})",
       "checks.0.min", "greater than max"},
      {R"({"checks": [{"experiment": "x", "metric": "ah",
                       "less_than": {"experiment": "y", "fctor": 2}}]})",
       "checks.0.less_than.fctor", "unknown key"},
      {R"({"checks": [{"experiment": "x", "metric": "ah",
                       "less_than": {"metric": "ah"}}]})",
       "checks.0.less_than.experiment", "missing"},
      {R"({"checks": [{"experiment": "x", "metric": "ah",
                       "less_than": "y"}]})",
       "checks.0.less_than", "object"},
      {R"({"checks": [{"experiment": "x", "metric": "ah",
                       "less_than": {"experiment": "y", "factor": "2"}}]})",
       "checks.0.less_than.factor", "number"},
      {R"({"checks": ["x"]})", "checks.0", "object"},
      {R"({"checks": {"experiment": "x"}})", "checks", "array"},
      {R"({"checks": []})", "checks", "at least one"},
      {R"({})", "checks", "missing"},
      {R"({"checks": [{"experiment": "x", "status": "ok"}], "extra": 1})",
       "extra", "unknown key"},
      {R"([1])", "(top level)", "object"},
  };
  for (const auto& c : cases) {
    InputError e = Error(c.text);
    EXPECT_EQ(e.file(), thresholds_) << c.text;
    EXPECT_EQ(e.path(), c.path) << c.text << "\n" << e.what();
    EXPECT_TRUE(Contains(e.message(), c.says)) << c.text << "\n" << e.what();
    EXPECT_TRUE(Contains(e.what(), thresholds_ + ": " + c.path + ": "))
        << e.what();
  }
}

TEST_F(CheckTest, UnreadableThresholdFilesNameTheFile) {
  InputError syntax = Error("{\"checks\": [\n  {\"experiment\": }]}");
  EXPECT_EQ(syntax.file(), thresholds_);
  EXPECT_TRUE(Contains(syntax.message(), "line 2")) << syntax.what();

  const std::string missing = (root_ / "nope.json").string();
  try {
    RunChecks(missing, results_);
    FAIL() << "read a missing file";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), missing);
  }
}

// Bug 5 in a thresholds file (exit 4, nlohmann's text, no file name), and
// the other JSON limits every reader shares.
TEST_F(CheckTest, JsonLimitsInThresholdsNameFilePathAndLine) {
  InputError big = Error(
      "{\"checks\": [\n {\"experiment\": \"x\", \"metric\": \"ah\", "
      "\"max\": 1e999}]}");
  EXPECT_EQ(big.file(), thresholds_);
  EXPECT_EQ(big.path(), "checks.0.max");
  EXPECT_TRUE(Contains(big.message(), "number out of range at line 2"))
      << big.what();
  InputError dup = Error(
      R"({"checks": [{"experiment": "x", "max": 1, "metric": "ah",
                      "max": 2}]})");
  EXPECT_EQ(dup.path(), "checks.0.max");
  EXPECT_TRUE(Contains(dup.message(), "duplicate key at line 2")) << dup.what();
  InputError deep = Error("{\"checks\": " + std::string(100000, '[') + "}");
  EXPECT_TRUE(Contains(deep.message(), "nested deeper than 100 levels"));
  // A folder as the thresholds file says so.
  const std::string folder = (root_ / "RESULTS").string();
  try {
    RunChecks(folder, results_);
    FAIL() << "read a folder";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              folder + ": is a directory, expected a file");
  }
}

// The text entry point (fuzzing) reads like the file one.
TEST_F(CheckTest, RunChecksOnTextNamesItsInput) {
  const auto out = RunChecksOnText(
      R"({"checks": [{"experiment": "unstable", "status": "diverged"}]})",
      "inline.json", results_);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(out[0].passed);
  try {
    RunChecksOnText("{\"checks\": 1e999}", "inline.json", results_);
    FAIL() << "accepted 1e999";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "inline.json");
    EXPECT_EQ(e.path(), "checks");
  }
}

}  // namespace
}  // namespace ortholab
