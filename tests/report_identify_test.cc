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

// Paper B's drag fit (the shape `ortholab fit` writes for
// experiments/paper_b/identify/claims.json).
Json ReportIdentifyDragFitJson() {
  return Json::parse(R"({
    "claims_file": "experiments/paper_b/identify/claims.json",
    "params": {"controller.D_d_Nspm": 55.03,
               "controller.inner.kp_vel_Nmsprad.0": 173.5},
    "objective": 20.31, "loss": "squares", "evaluations": 24,
    "start": {"params": {"controller.D_d_Nspm": 55,
                         "controller.inner.kp_vel_Nmsprad.0": 175},
              "objective": 20.32},
    "fitted": [
      {"id": "drag.pid.mean_force", "metric": "mean_hand_force_estimate_N",
       "paper": 6.286, "tolerance": 0.6286, "ours": 3.464, "residual": 4.489,
       "within": false, "best_residual": 3.241},
      {"id": "drag.mpc.mean_force", "metric": "mean_hand_force_estimate_N",
       "paper": 3.418, "tolerance": 0.06836, "ours": 3.445, "residual": 0.4014,
       "within": true, "best_residual": 0.13}],
    "holdout": [
      {"id": "drag.pid.mean_force.wrist", "metric": "mean_interaction_force_N",
       "paper": 6.286, "tolerance": 0.6286, "ours": 3.434, "residual": 4.537,
       "within": false, "best_residual": 3.275},
      {"id": "drag.mpc.mean_force.wrist", "metric": "mean_interaction_force_N",
       "paper": 3.418, "tolerance": 0.06836, "ours": 3.423, "residual": 0.08,
       "within": true, "best_residual": 0.0}],
    "unreachable": [
      {"id": "drag.pid.mean_force", "protocol": "estimate", "holdout": false,
       "best_residual": 3.241},
      {"id": "drag.pid.mean_force.wrist", "protocol": "wrist",
       "holdout": true, "best_residual": 3.275}],
    "param_bounds": [
      {"path": "controller.D_d_Nspm", "lo": 20, "hi": 150, "log": false},
      {"path": "controller.inner.kp_vel_Nmsprad.0", "lo": 40, "hi": 800,
       "log": true}]})");
}

// The cells of the Markdown table row whose first cell is `id` (padding
// trimmed); empty when there is none.
std::vector<std::string> ReportIdentifyRow(const std::string& md,
                                           const std::string& id) {
  size_t at = 0;
  while ((at = md.find("| " + id + " ", at)) != std::string::npos) {
    if (at == 0 || md[at - 1] == '\n') break;
    ++at;
  }
  if (at == std::string::npos) return {};
  const std::string line = md.substr(at, md.find('\n', at) - at);
  std::vector<std::string> cells;
  size_t from = 1;
  for (size_t bar; (bar = line.find('|', from)) != std::string::npos;
       from = bar + 1) {
    std::string cell = line.substr(from, bar - from);
    cell.erase(0, cell.find_first_not_of(' '));
    cell.erase(cell.find_last_not_of(' ') + 1);
    cells.push_back(cell);
  }
  return cells;
}

TEST(ReportIdentifyTest, FitPaperIsTheClaimsFilesPaperFolder) {
  EXPECT_EQ(FitPaper(FitJson()), "paper_a");
  EXPECT_EQ(FitPaper(ReportIdentifyDragFitJson()), "paper_b");
  Json elsewhere = FitJson();
  elsewhere["claims_file"] = "tables/paper_x.json";  // the file, not a folder
  EXPECT_EQ(FitPaper(elsewhere), "");
  elsewhere.erase("claims_file");
  EXPECT_EQ(FitPaper(elsewhere), "");
}

TEST(ReportIdentifyTest, SectionShowsPaperBsDragFitBesidePaperAs) {
  ReportPage page(ReportFormat::kMarkdown);
  // Given paper B's first: paper A's is still shown first.
  IdentifySection(&page, {{"identify/fit_drag", ReportIdentifyDragFitJson()},
                          {"identify/fit_tables", FitJson()}});
  const std::string& md = page.body();
  const size_t a = md.find("Fit: identify/fit_tables");
  const size_t b = md.find("Fit: identify/fit_drag");
  ASSERT_NE(a, std::string::npos);
  ASSERT_NE(b, std::string::npos);
  EXPECT_LT(a, b);
  const std::string drag = md.substr(b);
  EXPECT_NE(drag.find("docs/paper_b.md, \"Identification of the drag\""),
            std::string::npos);
  EXPECT_EQ(drag.find("docs/paper_a.md"), std::string::npos);
  EXPECT_NE(md.substr(a, b - a).find("docs/paper_a.md"), std::string::npos);
  // Its claims with their residuals, fitted and held out.
  EXPECT_EQ(ReportIdentifyRow(drag, "drag.pid.mean_force"),
            (std::vector<std::string>{
                "drag.pid.mean_force", "mean_hand_force_estimate_N", "6.286",
                "0.6286", "3.464", "4.489", "no", "3.241"}));
  EXPECT_EQ(ReportIdentifyRow(drag, "drag.mpc.mean_force.wrist"),
            (std::vector<std::string>{"drag.mpc.mean_force.wrist",
                                      "mean_interaction_force_N", "3.418",
                                      "0.06836", "3.423", "0.08", "yes", "0"}));
  EXPECT_NE(drag.find("within tolerance at the best set-up: 1 of 2 fitted, 1 "
                      "of 2 held-out claims"),
            std::string::npos);
  EXPECT_NE(drag.find("2 of 4 claims no evaluated set-up brings within "
                      "tolerance: drag.pid.mean_force (best 3.241)"),
            std::string::npos);
}

}  // namespace
}  // namespace ortholab
