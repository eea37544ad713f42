// The report's tables: a run's metrics, comparisons of like with like
// (grouped by primary signal and unit, best per metric direction), a
// sweep's overview, figures and variants, and a tuning's row.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "report/pivot.h"
#include "report/report_figures.h"
#include "report/report_html.h"
#include "report/results_dir.h"

namespace ortholab {

// A JSON value as a cell: numbers %.4g, strings as they are, null "-".
std::string CellText(const Json& v);

// "model · signal [unit]": the group of a run outside papers and sweeps.
std::string RunGroupKey(const Json& result);

// The run's primary signal: result.metrics.signal, else the spec's (""
// when neither names one).
std::string PrimarySignal(const Json& result);

// A run's one-line summary: the primary signal and its headline metric.
std::string RunHeadline(const Json& result);

// The run's windows (primary and named) as one table and its statistics as
// another; a step-response metric that does not apply is "n/a" with the
// reason as hover text.
void RunMetricsTables(ReportPage* page, const Json& result);

// A timing value (us) as a cell's text: 6 significant digits, so whole
// microseconds up to 999999 print exactly ("10000", not "1e+04").
std::string TimingText(const Json& v);

// A run's real-time feasibility from its timing.json (`timing`, null when
// it has none): a table of its controller's compute time per call (calls,
// period_us, p50_us, p99_us, max_us, mean_us, over_period) and, when a call
// took longer than the control period, OverPeriodFlag as a warning. Nothing
// without controller_compute.
void RunTimingTable(ReportPage* page, const Json& timing);

// "⚠ N of M controller calls over the 1000 us period" when timing.json's
// controller_compute counts a call over its period; else "".
std::string OverPeriodFlag(const Json& timing);

// One table per (primary signal, unit) over `runs`, headings at `level`:
// run (linked to its block), status, the window metrics any run of the
// group has, then its statistics; the best cell per column among the ok
// runs, by the column's direction.
void ComparisonTables(ReportPage* page,
                      const std::vector<const ResultRecord*>& runs, int level);

// A sweep's status counts and best variant (linked to its result.json).
void SweepOverview(ReportPage* page, const Json& summary, const PivotHint& hint,
                   const std::filesystem::path& dir,
                   const std::filesystem::path& page_dir);

// The heatmap (two swept axes) or line plot (one) of the pivot's first
// metric.
std::vector<FigurePlan> SweepFigures(const Json& summary, const PivotHint& hint,
                                     const std::string& dir,
                                     const std::string& rel);

// Every variant, folded: id (linked), the swept values as columns, status,
// the pivot's metrics and the others that have numbers, then, when some
// variant has one, its timing.json's compute_p99_us, compute_max_us and
// over_period (`timings`: variant id -> timing.json, from the run folders;
// summary.json holds no timing).
void SweepVariantsTable(ReportPage* page, const Json& summary,
                        const PivotHint& hint, const std::filesystem::path& dir,
                        const std::filesystem::path& page_dir,
                        const std::map<std::string, Json>& timings = {});

// "Controller compute (timing.json): p99 at most X us; N of M variants
// had calls over their control period." over `timings` (as above); "" when
// none has controller_compute.
std::string SweepTimingLine(const std::map<std::string, Json>& timings);

// A tuning's row: where, objective (aggregate over scenarios), start, best,
// best parameters.
std::vector<std::string> TuningRow(const Json& best, const std::string& where);

}  // namespace ortholab
