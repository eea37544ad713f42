// The report's robust-design tables, read from what `ortholab tune` writes
// (docs/robust.md): a tuning's best.json (the objective's aggregates over
// the uncertainty draws and scenarios, each constraint with its value,
// bound, whether the best point meets it and by what margin) and a
// trade-off front's pareto.json (its points, feasible and dominated).
#pragma once

#include <string>
#include <vector>

#include "core/json_reader.h"
#include "report/report_html.h"

namespace ortholab {

// The columns of RobustTuneRow.
std::vector<std::string> RobustTuneHeader();

// One tuning: where, objective (aggregate), start, best, the objective's
// mean, p95 and max over the draws at the best point, the success rate (in
// %), the constraints met ("1 of 2", "-" without constraints) and the best
// parameters. Fields best.json lacks are "-".
std::vector<TableCell> RobustTuneRow(const Json& best,
                                     const std::string& where);

// best.json's constraints: expression, value, bound, met (yes/no), margin;
// nothing when it has none.
void ConstraintsTable(ReportPage* page, const Json& best);

// "6 points: 3 on the front, 1 dominated, 2 infeasible".
std::string ParetoSummary(const Json& pareto);

// Every point of a front: its objectives, epsilon, feasible, dominated and
// parameters; the points on the front (feasible, not dominated) are bold
// in their first column.
void ParetoPointsTable(ReportPage* page, const Json& pareto);

}  // namespace ortholab
