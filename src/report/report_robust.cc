#include "report/report_robust.h"

#include <cstdio>
#include <optional>

#include "report/report_figures.h"
#include "report/report_metrics.h"

namespace ortholab {
namespace {

// A cell of a number (its sort key) or "-".
TableCell NumberCell(const Json& v) {
  TableCell c{CellText(v)};
  if (v.is_number()) c.number = v.get<double>();
  return c;
}

std::string ParamsText(const Json& params) {
  std::string out;
  if (!params.is_object()) return out;
  for (auto it = params.begin(); it != params.end(); ++it)
    out += (out.empty() ? "" : ", ") + it.key() + " = " + CellText(it.value());
  return out;
}

bool Flag(const Json& point, const char* key, bool fallback) {
  const Json& v = Member(point, key);
  return v.is_boolean() ? v.get<bool>() : fallback;
}

// What pareto.json says of one point (missing flags as plot_pareto reads
// them: feasible, not dominated).
enum class PointKind { kFront, kDominated, kInfeasible };
PointKind KindOf(const Json& point) {
  if (!Flag(point, "feasible", true)) return PointKind::kInfeasible;
  return Flag(point, "dominated", false) ? PointKind::kDominated
                                         : PointKind::kFront;
}

}  // namespace

std::vector<std::string> RobustTuneHeader() {
  return {"tuning",         "objective", "draws", "start",   "best",
          "mean",           "p95",       "max",   "success", "constraints",
          "best parameters"};
}

std::vector<TableCell> RobustTuneRow(const Json& b, const std::string& where) {
  const Json& agg = Member(b, "aggregates");
  TableCell success{"-"};
  if (Member(agg, "success").is_number()) {
    const double s = Member(agg, "success").get<double>();
    char text[32];
    std::snprintf(text, sizeof text, "%.4g %%", 100.0 * s);
    success = TableCell{text};
    success.number = s;
  }
  const Json& constraints = Member(b, "constraints");
  TableCell met{"-"};
  if (constraints.is_array() && !constraints.empty()) {
    size_t n = 0;
    for (const Json& c : constraints) n += Flag(c, "met", false) ? 1 : 0;
    met = TableCell{std::to_string(n) + " of " +
                    std::to_string(constraints.size()) + " met"};
    met.number = static_cast<double>(n);
  }
  Json draws = Member(b, "draws");
  if (draws.is_null()) draws = Member(Member(b, "uncertainty"), "draws");
  return {TableCell{where},
          TableCell{CellText(b.value("objective_spec", Json())) + " (" +
                    CellText(b.value("aggregate", Json())) + ")"},
          NumberCell(draws),
          NumberCell(Member(Member(b, "start"), "objective")),
          NumberCell(Member(b, "objective")),
          NumberCell(Member(agg, "mean")),
          NumberCell(Member(agg, "p95")),
          NumberCell(Member(agg, "max")),
          success,
          met,
          TableCell{ParamsText(Member(b, "params"))}};
}

void ConstraintsTable(ReportPage* page, const Json& b) {
  const Json& constraints = Member(b, "constraints");
  if (!constraints.is_array() || constraints.empty()) return;
  std::vector<std::vector<TableCell>> rows;
  for (const Json& c : constraints) {
    const Json& met = Member(c, "met");
    rows.push_back(
        {TableCell{CellText(Member(c, "expression"))},
         NumberCell(Member(c, "value")), NumberCell(Member(c, "bound")),
         TableCell{met.is_boolean() ? (met.get<bool>() ? "yes" : "no") : "-"},
         NumberCell(Member(c, "margin"))});
  }
  page->Table(
      {"constraint", "value at the best point", "bound", "met", "margin"}, rows,
      false);
}

std::string ParetoSummary(const Json& pareto) {
  const Json& points = Member(pareto, "points");
  size_t counts[3] = {0, 0, 0};
  size_t n = 0;
  if (points.is_array()) {
    for (const Json& p : points) {
      ++counts[static_cast<int>(KindOf(p))];
      ++n;
    }
  }
  return std::to_string(n) + " points: " + std::to_string(counts[0]) +
         " on the front, " + std::to_string(counts[1]) + " dominated, " +
         std::to_string(counts[2]) + " infeasible";
}

void ParetoPointsTable(ReportPage* page, const Json& pareto) {
  std::vector<std::string> header = {"point"};
  const Json& names = Member(pareto, "objectives");
  for (size_t i = 0; i < 2; ++i) {
    header.push_back(names.is_array() && i < names.size()
                         ? CellText(names[i])
                         : "objective " + std::to_string(i + 1));
  }
  header.insert(header.end(),
                {"epsilon", "feasible", "dominated", "parameters"});
  std::vector<std::vector<TableCell>> rows;
  const Json& points = Member(pareto, "points");
  for (size_t i = 0; points.is_array() && i < points.size(); ++i) {
    const Json& p = points[i];
    TableCell id{std::to_string(i)};
    id.number = static_cast<double>(i);
    if (KindOf(p) == PointKind::kFront) {
      id.best = true;
      id.title = "on the front";
    }
    std::vector<TableCell> row = {id};
    const Json& values = Member(p, "objectives");
    for (size_t k = 0; k < 2; ++k)
      row.push_back(NumberCell(
          values.is_array() && k < values.size() ? values[k] : Json()));
    row.push_back(NumberCell(Member(p, "epsilon")));
    row.push_back(TableCell{Flag(p, "feasible", true) ? "yes" : "no"});
    row.push_back(TableCell{Flag(p, "dominated", false) ? "yes" : "no"});
    row.push_back(TableCell{ParamsText(Member(p, "params"))});
    rows.push_back(row);
  }
  page->Table(header, rows, rows.size() > 6);
}

}  // namespace ortholab
