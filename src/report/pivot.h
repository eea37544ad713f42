// `pivot`: a sweep's summary.json as one table per metric, with a swept path
// (or the run status) down the rows and optionally a second one across the
// columns; each cell aggregates the metric over the variants that fall in it.
#pragma once

#include <string>
#include <vector>

#include "report/table.h"

namespace ortholab {

// kCi95: the mean with the half-width of its 95 % Student-t interval,
// printed "mean ± h" (just the mean for a cell of one variant); the best
// cell is chosen by the mean.
enum class Aggregate { kMean, kMin, kMax, kCi95 };

// "mean", "min", "max" or "ci95". Throws InputError("--agg", "", ...)
// otherwise.
Aggregate ParseAggregate(const std::string& name);

struct PivotOptions {
  std::string rows;                  // a swept path, or "status"
  std::string cols;                  // a second one; "" = a single column
  std::vector<std::string> metrics;  // flattened metric keys; empty = {"ah"}
  Aggregate aggregate = Aggregate::kMean;
  bool ok_only = true;          // aggregate only variants with status "ok"
  bool lower_is_better = true;  // best cell = the minimum (else the maximum)
};

// Renders the pivot of `summary` (a summary.json, or a sweep folder holding
// one) in `format`: for each metric, in the order given,
//
//   heading   "## ah (mean over ok variants; rows controller.kd, columns
//             controller.xi1; best = lowest)", prefixed "# " in CSV and
//             "% " in LaTeX ("all variants" without ok_only; no "columns"
//             part without cols); a blank line follows it in Markdown.
//   table     2-D: header "<rows> \ <cols>", then one column per value of
//             cols; 1-D: header "<rows>", "<metric>". One row per value of
//             rows. Via TextTable, so cells are escaped for the format.
//   note      "cells: mean of 4 variants each" (or "of 1 to 4 variants",
//             counting the variants that gave a number to a non-empty cell;
//             "cells: no values" when every cell is empty), prefixed like the
//             heading; after a blank line in Markdown.
//   CSV only  "# best: 3.25 at controller.kd=10, controller.xi1=0.5", ties
//             joined by "; " (no line when every cell is empty).
//
// Tables are separated by a blank line; the text ends with a newline.
//
// Axis values are listed in first-appearance (variant) order, taken from
// every variant, so a value whose variants were all left out (not ok) still
// gets its row or column, with empty cells. Integers print exactly, other
// numbers with FormatNumber, strings as they are, anything else as compact
// JSON; if two different values would print alike, that axis prints every
// value as compact JSON instead. Status as an axis is the status string.
//
// A cell is the mean, min or max of the metric's numbers over its variants,
// leaving out null (or absent) values and, with ok_only, variants whose
// status is not "ok"; the mean is shown without a count, the note line gives
// the counts. A cell with no number is "-" (Markdown, LaTeX) or empty (CSV).
// The best cell of each table (lowest, or highest without lower_is_better;
// every cell that prints the same, as a tie) is bold in Markdown (**x**) and
// LaTeX (\textbf{x}); CSV names it on the "# best:" line instead, which
// keeps the data rows plain.
//
// The summary is parsed as a stream and each variant is dropped once counted,
// so a large sweep is never held in memory (unless its head comes last).
// Throws InputError:
//   "--rows"/"--cols": empty rows, a path that is neither swept (head.paths,
//     listed in the message) nor "status", or cols == rows;
//   "--metric": a key not in head.metrics (listed), or one with a
//     non-numeric, non-null value;
//   the summary file (or folder): unreadable, invalid JSON, no summary.json
//     in the folder, or a malformed head or variant (with the JSON path,
//     e.g. "variants.3.status").
std::string PivotTable(const std::string& summary, const PivotOptions& o,
                       TableFormat format);

// A sweep's own pivot: the sweep file's `pivot` ({"rows", "cols",
// "metrics", "agg", "higher_is_better", "all", "title"}), which the sweep keeps
// in summary.json's head. Without one, rows and columns are the first two swept
// paths and the metric `ah` when the sweep has it (else its first).
struct PivotHint {
  PivotOptions options;
  std::string title;  // "" when none
  bool from_sweep_file = false;
};
// `summary` is a summary.json or a sweep folder. Throws InputError for an
// unreadable summary or a malformed pivot.
PivotHint ReadPivotHint(const std::string& summary);
// The same from a summary already parsed (`file` names it in errors).
PivotHint PivotHintOf(const Json& summary, const std::string& file);

}  // namespace ortholab
