#include "report/report_identify.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "core/json_reader.h"

namespace ortholab {
namespace {

// A fit.json as `ortholab fit` writes it (the fields the report reads).
Json FitJson() {
  return Json::parse(R"({
    "claims_file": "experiments/paper_a/identify/claims.json",
    "params": {"actuation.lag_tau_s": 1.62, "controller.ke_min_Npm": 412.5},
    "objective": 7.5, "loss": "squares", "evaluations": 40,
    "start": {"params": {"actuation.lag_tau_s": 1.5,
                         "controller.ke_min_Npm": 100}, "objective": 90.25},
    "fitted": [
      {"id": "T3.impedance.overshoot_pct", "metric": "overshoot_pct",
       "paper": 29.8, "tolerance": 7.45, "ours": 26.1, "residual": 0.4966,
       "within": true, "best_residual": 0.21},
      {"id": "T3.adaptive.overshoot_pct", "metric": "overshoot_pct",
       "paper": 1.5, "tolerance": 2, "ours": null, "residual": 1e6,
       "within": false, "best_residual": 3.5}],
    "holdout": [
      {"id": "T1.adaptive.overshoot_pct", "metric": "overshoot_pct",
       "paper": 0, "tolerance": 2, "ours": 12.2, "residual": 6.1,
       "within": false, "best_residual": 5.9}],
    "unreachable": [
      {"id": "T3.adaptive.overshoot_pct", "protocol": "sim", "holdout": false,
       "best_residual": 3.5},
      {"id": "T1.adaptive.overshoot_pct", "protocol": "sim", "holdout": true,
       "best_residual": 5.9}],
    "param_bounds": [
      {"path": "actuation.lag_tau_s", "lo": 0.05, "hi": 3, "log": false},
      {"path": "controller.ke_min_Npm", "lo": 10, "hi": 2500, "log": true},
      {"path": "controller.xi1", "values": [50, 5e7], "lo": 50, "hi": 5e7,
       "log": false}]})");
}

std::vector<std::string> Texts(const std::vector<TableCell>& row) {
  std::vector<std::string> out;
  for (const TableCell& c : row) out.push_back(c.text);
  return out;
}

TEST(ReportIdentifyTest, ParamRowsHoldTheBestValueBoundsAndStart) {
  const auto rows = FitParamRows(FitJson());
  ASSERT_EQ(rows.size(), 3u);
  ASSERT_EQ(rows[0].size(), FitParamHeader().size());
  EXPECT_EQ(Texts(rows[0]),
            (std::vector<std::string>{"actuation.lag_tau_s", "1.62",
                                      "[0.05, 3]", "1.5"}));
  EXPECT_EQ(Texts(rows[1]),
            (std::vector<std::string>{"controller.ke_min_Npm", "412.5",
                                      "[10, 2500], log", "100"}));
  EXPECT_EQ(rows[1][1].number, 412.5);
  // A discrete field: the values, no range; its value and start are "-"
  // where fit.json gives none.
  EXPECT_EQ(Texts(rows[2]),
            (std::vector<std::string>{"controller.xi1", "-", "one of 50, 5e+07",
                                      "-"}));
}

TEST(ReportIdentifyTest, ClaimRowsShowResidualsAndWhetherWithin) {
  const auto fitted = FitClaimRows(FitJson(), "fitted");
  ASSERT_EQ(fitted.size(), 2u);
  ASSERT_EQ(fitted[0].size(), FitClaimHeader().size());
  EXPECT_EQ(Texts(fitted[0]),
            (std::vector<std::string>{"T3.impedance.overshoot_pct",
                                      "overshoot_pct", "29.8", "7.45", "26.1",
                                      "0.4966", "yes", "0.21"}));
  EXPECT_EQ(fitted[1][4].text, "-");  // no value: the run gave none
  EXPECT_EQ(fitted[1][6].text, "no");
  const auto held = FitClaimRows(FitJson(), "holdout");
  ASSERT_EQ(held.size(), 1u);
  EXPECT_EQ(held[0][0].text, "T1.adaptive.overshoot_pct");
  EXPECT_EQ(held[0][5].number, 6.1);
}

TEST(ReportIdentifyTest, UnreachableClaimsAreListedWithTheirBest) {
  EXPECT_EQ(UnreachableText(FitJson()),
            "2 of 3 claims no evaluated set-up brings within tolerance: "
            "T3.adaptive.overshoot_pct (best 3.5), T1.adaptive.overshoot_pct "
            "(held out, best 5.9)");
  Json all_reached = FitJson();
  all_reached["unreachable"] = Json::array();
  EXPECT_EQ(UnreachableText(all_reached),
            "every one of the 3 claims is within tolerance at some evaluated "
            "set-up");
}

TEST(ReportIdentifyTest, SectionShowsEachFitAndNothingWithoutOne) {
  ReportPage empty(ReportFormat::kMarkdown);
  IdentifySection(&empty, {});
  EXPECT_EQ(empty.body(), "");
  ReportPage page(ReportFormat::kMarkdown);
  IdentifySection(&page, {{"identify/fit_xi1_si", FitJson()}});
  const std::string& md = page.body();
  EXPECT_NE(md.find("Identified set-up"), std::string::npos);
  EXPECT_NE(md.find("Fit: identify/fit_xi1_si"), std::string::npos);
  EXPECT_NE(md.find("Held-out claims"), std::string::npos);
  EXPECT_NE(md.find("T1.adaptive.overshoot_pct"), std::string::npos);
  EXPECT_NE(md.find("Objective 7.5 (squares, start 90.25) after 40"),
            std::string::npos);
}

}  // namespace
}  // namespace ortholab
