#include "report/report_robust.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "core/json_reader.h"
#include "test_util.h"

namespace ortholab {
namespace {

using Rows = std::vector<std::vector<std::string>>;

// The cells of a Markdown table's rows, header first (the |---| line left
// out).
Rows TableRows(const std::string& md) {
  Rows rows;
  for (const std::string& line : testing::Lines(md)) {
    if (line.rfind("|", 0) == 0 && line.rfind("|---", 0) != 0 &&
        line.rfind("| ---", 0) != 0)
      rows.push_back(testing::MarkdownCells(line));
  }
  return rows;
}

// A best.json of a constrained robust tune, as `ortholab tune` writes it
// (the fields the report reads).
Json RobustBest() {
  return Json::parse(R"({
    "objective": 4.25, "objective_spec": "ah", "aggregate": "max",
    "params": {"controller.xi1": 120.5, "controller.xi2": 35},
    "start": {"objective": 31.6, "params": {}},
    "uncertainty": {"seed": 7, "draws": 8},
    "aggregates": {"mean": 3.1, "max": 4.25, "p90": 4.0, "p95": 4.2,
                   "cvar90": 4.25, "success": 0.875},
    "constraints": [
      {"expression": "windows.recovery.overshoot_pct <= 5", "value": 4.5,
       "bound": 5, "met": true, "margin": 0.5},
      {"expression": "success >= 0.9", "value": 0.875, "bound": 0.9,
       "met": false, "margin": -0.025}]})");
}

TEST(ReportRobustTest, RowHoldsAggregatesSuccessAndConstraintsMet) {
  const std::vector<TableCell> row = RobustTuneRow(RobustBest(), "t1");
  ASSERT_EQ(row.size(), RobustTuneHeader().size());
  std::vector<std::string> text;
  for (const TableCell& c : row) text.push_back(c.text);
  EXPECT_EQ(text, (std::vector<std::string>{
                      "t1", "ah (max)", "8", "31.6", "4.25", "3.1", "4.2",
                      "4.25", "87.5 %", "1 of 2 met",
                      "controller.xi1 = 120.5, controller.xi2 = 35"}));
  EXPECT_EQ(row[6].number, 4.2);    // p95 sorts as a number
  EXPECT_EQ(row[8].number, 0.875);  // success by its fraction
  EXPECT_EQ(row[9].number, 1.0);
}

TEST(ReportRobustTest, PlainTuneHasDashesForWhatItLacks) {
  const Json plain = Json::parse(R"({"objective": 3.06,
      "objective_spec": "ah", "aggregate": "mean", "draws": 4,
      "params": {"controller.kd": 100}})");
  const std::vector<TableCell> row = RobustTuneRow(plain, "plain");
  EXPECT_EQ(row[2].text, "4");  // draws at the top level
  for (size_t i : {3, 5, 6, 7, 8, 9}) {
    EXPECT_EQ(row[i].text, "-") << RobustTuneHeader()[i];
    EXPECT_FALSE(row[i].number.has_value());
  }
}

TEST(ReportRobustTest, ConstraintsTableSaysMetAndMargin) {
  ReportPage page(ReportFormat::kMarkdown);
  ConstraintsTable(&page, RobustBest());
  EXPECT_EQ(
      TableRows(page.body()),
      (Rows{{"constraint", "value at the best point", "bound", "met", "margin"},
            {"windows.recovery.overshoot_pct <= 5", "4.5", "5", "yes", "0.5"},
            {"success >= 0.9", "0.875", "0.9", "no", "-0.025"}}))
      << page.body();
  ReportPage none(ReportFormat::kMarkdown);
  ConstraintsTable(&none, Json::parse(R"({"objective": 1})"));
  EXPECT_EQ(none.body(), "");
}

TEST(ReportRobustTest, FrontPointsByKind) {
  const Json pareto = Json::parse(R"({
    "objectives": ["rms_error_mean_rad", "rms_torque_increment_max_Nm"],
    "points": [
      {"params": {"controller.w_tau.0": 0.1}, "objectives": [0.001, 0.5],
       "epsilon": 0.5, "feasible": true, "dominated": false},
      {"params": {"controller.w_tau.0": 0.2}, "objectives": [0.002, 0.6],
       "epsilon": 0.6, "feasible": true, "dominated": true},
      {"params": {"controller.w_tau.0": 0.3}, "objectives": [null, null],
       "epsilon": 0.1, "feasible": false, "dominated": false},
      {"params": {"controller.w_tau.0": 0.4}, "objectives": [0.003, 0.2],
       "epsilon": 0.2, "feasible": true, "dominated": false}]})");
  EXPECT_EQ(ParetoSummary(pareto),
            "4 points: 2 on the front, 1 dominated, 1 infeasible");
  ReportPage page(ReportFormat::kMarkdown);
  ParetoPointsTable(&page, pareto);
  EXPECT_EQ(
      TableRows(page.body()),
      (Rows{{"point", "rms_error_mean_rad", "rms_torque_increment_max_Nm",
             "epsilon", "feasible", "dominated", "parameters"},
            {"**0**", "0.001", "0.5", "0.5", "yes", "no",
             "controller.w_tau.0 = 0.1"},
            {"1", "0.002", "0.6", "0.6", "yes", "yes",
             "controller.w_tau.0 = 0.2"},
            {"2", "-", "-", "0.1", "no", "no", "controller.w_tau.0 = 0.3"},
            {"**3**", "0.003", "0.2", "0.2", "yes", "no",
             "controller.w_tau.0 = 0.4"}}))
      << page.body();
  EXPECT_EQ(ParetoSummary(Json::object()),
            "0 points: 0 on the front, 0 dominated, 0 infeasible");
}

}  // namespace
}  // namespace ortholab
