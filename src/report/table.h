// One table of many runs: a row per result.json, a column per metric, in
// Markdown, CSV or LaTeX.
#pragma once

#include <string>
#include <vector>

#include "report/results_dir.h"

namespace ortholab {

enum class TableFormat { kMarkdown, kCsv, kLatex };

// "markdown" (or "md"), "csv", "latex" (or "tex"). Throws
// InputError("--format", "", ...) for anything else.
TableFormat ParseTableFormat(const std::string& name);

// The columns ResultsTable shows when given no metric keys.
const std::vector<std::string>& DefaultTableMetrics();

// One row per record, in the given order: id, status, then one column per
// key in `metric_keys` (DefaultTableMetrics() when empty). A key is a dotted
// path looked up as FindResultValue does: in "metrics" first
// ("windows.after_step.ah"), then in the result itself ("status", "steps").
//
// Cells: floating-point numbers with 4 significant digits (%.4g), integers
// exactly, strings as they are, other JSON compactly; a null or missing value
// is "-" (Markdown, LaTeX) or empty (CSV). In every metric column the
// smallest number among the rows whose status is "ok" and whose primary
// signal (metrics.signal) is the same is bold, so a best never compares
// newtons with radians (**x** in
// Markdown, \textbf{x} in LaTeX; all cells equal to it if tied); CSV has no
// marking. Markdown escapes '|' in cells and pads columns; CSV quotes cells
// as RFC 4180 says; LaTeX escapes \ { } $ & # _ % ~ ^ and gives a tabular.
// Ends with a newline. Throws InputError("--metrics", ...) for a malformed
// key such as "windows..ah".
//
// With `timing` (`table --timing`), TimingTableColumns() follow the metric
// columns, read from each run folder's timing.json when it belongs to the
// result (ReadRunTiming), else empty: wall-clock noise, never bold.
std::string ResultsTable(const std::vector<ResultRecord>& records,
                         const std::vector<std::string>& metric_keys,
                         TableFormat format, bool timing = false);

// The columns `table --timing` adds, each with its dotted key in
// timing.json: compute_p50_us, compute_p99_us, compute_max_us (the
// controller's compute time per call), period_us (the control period),
// over_period (calls longer than it), realtime_factor.
struct TimingColumn {
  std::string header, key;
};
const std::vector<TimingColumn>& TimingTableColumns();

// Any table of plain text cells in one of the formats (cells are escaped for
// the format; no best-cell marking). Every row must have header.size() cells.
std::string TextTable(const std::vector<std::string>& header,
                      const std::vector<std::vector<std::string>>& rows,
                      TableFormat format);

// TextTable with some body cells bold: bold[r][c] marks rows[r][c] (**x** in
// Markdown, \textbf{x} in LaTeX; CSV has no marking). `bold` is empty
// (nothing bold) or shaped like `rows`.
std::string TextTable(const std::vector<std::string>& header,
                      const std::vector<std::vector<std::string>>& rows,
                      TableFormat format,
                      const std::vector<std::vector<bool>>& bold);

// The unit of a signal, from the project's naming (suffixes _N, _m, _rad,
// _s, _radps, _mps, _Npm, _Nm; "force" in the name: N; q<i>: rad; qd<i>:
// rad/s; qpos.J: "rad or m", qvel.J: "rad/s or m/s" (hinge or slide);
// u.ACTUATOR: "ctrl"; "torque", mpc.tau_*, jt<i>_*: N m; *_pos_*: m); ""
// when the name does not say.
std::string SignalUnit(const std::string& signal);

// The characters MarkdownEscape puts a backslash before: '\\', '|' and the
// ones that start HTML, '<' and '&', so a name, message or value is shown as
// text, never read as a tag, an entity or a cell break.
inline bool IsMarkdownEscaped(char ch) {
  return ch == '\\' || ch == '|' || ch == '<' || ch == '&';
}
// `s` as one line of Markdown text: IsMarkdownEscaped characters escaped,
// line breaks as spaces.
std::string MarkdownEscape(const std::string& s);

// A Markdown table with padded columns; cells are MarkdownEscape'd. Every row
// must have header.size() cells.
std::string MarkdownTable(const std::vector<std::string>& header,
                          const std::vector<std::vector<std::string>>& rows);

}  // namespace ortholab
