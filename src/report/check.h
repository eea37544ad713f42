// `check`: compares collected results against a thresholds file (format in
// docs/check.md) and reports PASS/FAIL per check.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "report/results_dir.h"

namespace ortholab {

struct CheckOutcome {
  std::string experiment;  // as written in the thresholds file
  std::string metric;      // dotted key; empty for a status-only check
  // Human-readable conditions joined by " and ": ">= 19 and <= 21",
  // "< 1 x paper_a/t1_impedance ah (2.12)", "status diverged".
  std::string condition;
  std::optional<double> value;  // the metric's value, when it is a number
  bool passed = false;
  // Why it failed ("missing: ...", "ambiguous: ...", "22.1 > max 21",
  // "status diverged, expected ok"; several joined by "; "), then the
  // check's note, if any.
  std::string detail;
};

// Looks up a result by experiment name; nullptr with `why` set when there is
// none (or more than one).
using ResultLookup =
    std::function<const Json*(const std::string& experiment, std::string& why)>;

// A {"claims": FILE} check: every verdict of a paper's claims file must be
// the one its row expects.
struct ClaimsCheck {
  std::string file;  // the claims.json, resolved against the thresholds file
  std::string note;  // the check's note, if any
};

// One outcome per claim of `c`, its runs found by `lookup`. Claims are the
// papers' (papers/verdict.h, CheckClaims), above this layer: RunChecks takes
// their evaluation as a function.
using ClaimsEvaluator = std::function<std::vector<CheckOutcome>(
    const ClaimsCheck& c, const ResultLookup& lookup)>;

// Reads `thresholds_file` and evaluates every check against `results`, in
// file order; a claims check with `claims` (required when the file has
// one: a broken invariant otherwise). A missing or ambiguous result, a missing,
// null or non-numeric metric and a wrong status are failures, not errors.
// Throws InputError naming the file and the JSON path ("checks.2.max") for a
// malformed thresholds file: invalid JSON, unknown keys, wrong types, a check
// with no condition, min/max/less_than without a metric, min > max, an empty
// list.
std::vector<CheckOutcome> RunChecks(const std::string& thresholds_file,
                                    const std::vector<ResultRecord>& results,
                                    const ClaimsEvaluator& claims = nullptr);

// RunChecks on the content of a thresholds file; `name` names it in errors.
std::vector<CheckOutcome> RunChecksOnText(
    const std::string& text, const std::string& name,
    const std::vector<ResultRecord>& results,
    const ClaimsEvaluator& claims = nullptr);

// A Markdown table (result PASS/FAIL, experiment, metric, value, condition,
// detail), a blank line, and "N passed, M failed" alone on the last line.
std::string CheckTable(const std::vector<CheckOutcome>& outcomes);

}  // namespace ortholab
