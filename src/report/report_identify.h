// The report's "Identified set-up" section, read from what `ortholab fit`
// writes (fit.json, docs/robust.md "Fitting a set-up to a table"): the best
// set-up inside its bounds, each fitted and held-out claim's residual in
// tolerance units, and the claims no evaluated set-up brought within
// tolerance. Each fit is shown with what its paper's identification is
// (docs/paper_a.md, "Identified set-up and the actuator-lag reading";
// docs/paper_b.md, "Identification of the drag"), paper A's before paper
// B's.
#pragma once

#include <string>
#include <vector>

#include "core/json_reader.h"
#include "report/report_html.h"

namespace ortholab {

// One fit's folder (relative to the results folder) and its fit.json.
struct FitReport {
  std::string rel;
  Json fit;
};

// The columns of FitParamRows: parameter, best value, bounds, start.
std::vector<std::string> FitParamHeader();
// One row per fitted parameter (param_bounds order): its path, the best
// value, "[lo, hi]" (", log" for a log axis; "one of V1, V2" for a
// discrete field), the start value.
std::vector<std::vector<TableCell>> FitParamRows(const Json& fit);

// The columns of FitClaimRows.
std::vector<std::string> FitClaimHeader();
// One row per target of `key` ("fitted" or "holdout"): claim, metric, paper,
// band, ours, residual (tolerance units), within (yes/no), best residual
// over every evaluation.
std::vector<std::vector<TableCell>> FitClaimRows(const Json& fit,
                                                 const std::string& key);

// "3 of 24 claims: T2.impedance.overshoot_pct (held out, best 4.1), ..."
// : the claims no evaluated set-up brought within tolerance.
std::string UnreachableText(const Json& fit);

// The paper folder a fit's claims file is in ("paper_b" for
// experiments/paper_b/identify/claims.json): the last path component that
// starts with "paper_" and is not the file; "" when there is none.
std::string FitPaper(const Json& fit);

// The section: a heading, then per fit (by paper, then folder) what its
// paper's identification fits, its set-up, fitted and held-out claims and
// the unreachable ones. Nothing when `fits` is empty.
void IdentifySection(ReportPage* page, const std::vector<FitReport>& fits);

}  // namespace ortholab
