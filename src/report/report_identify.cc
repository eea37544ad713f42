#include "report/report_identify.h"

#include <algorithm>
#include <filesystem>

#include "report/report_figures.h"
#include "report/report_metrics.h"

namespace ortholab {
namespace {

// A number's cell (its sort key), or "-" for anything else.
TableCell ValueCell(const Json& v) {
  TableCell c{CellText(v)};
  if (v.is_number()) c.number = v.get<double>();
  return c;
}

const Json& Or(const Json& j, const std::string& key) { return Member(j, key); }

// What each paper's identification fits, and where it is documented.
struct FitPaperNote {
  const char* paper;
  const char* what;
  const char* docs;
};
constexpr FitPaperNote kFitPaperNotes[] = {
    {"paper_a",
     "Paper A's unstated set-up (actuator lag, T3 sine frequency, T2 ramp "
     "slope, ke_min, k~_e(0), xi1's unit) fitted to tables 1-3 "
     "(simulation protocol). The actuator-lag readings are the verdict rows "
     "labelled \"reading\" in the paper's verdict table and the sweeps named "
     "*_sweep_lag",
     "docs/paper_a.md, \"Identified set-up and the actuator-lag reading\""},
    {"paper_b",
     "Paper B's drag (the admittance's D_d, the hand's grip stiffness and "
     "damping, the PID's velocity gains, the share of the joint friction the "
     "estimate compensates) fitted to figure 6's mean hand forces as the "
     "joint-torque estimate reads them, the wrist sensor's readings held "
     "out. Whether a set-up is stable (the PID's velocity-loop rms error) "
     "is in its runs, runs/<id>/result.json",
     "docs/paper_b.md, \"Identification of the drag\""},
};

const FitPaperNote* NoteOf(const std::string& paper) {
  for (const FitPaperNote& n : kFitPaperNotes)
    if (paper == n.paper) return &n;
  return nullptr;
}

// "k of n": the targets of `key` within tolerance at the best set-up.
std::string WithinCount(const Json& fit, const std::string& key) {
  const Json& targets = Or(fit, key);
  size_t n = 0, within = 0;
  if (targets.is_array()) {
    for (const Json& t : targets) {
      ++n;
      const Json& w = Or(t, "within");
      within += w.is_boolean() && w.get<bool>();
    }
  }
  return std::to_string(within) + " of " + std::to_string(n);
}

}  // namespace

std::string FitPaper(const Json& fit) {
  const Json& file = Or(fit, "claims_file");
  if (!file.is_string()) return "";
  const std::filesystem::path path(file.get<std::string>());
  std::string paper;
  for (const auto& part : path.parent_path())
    if (part.string().rfind("paper_", 0) == 0) paper = part.string();
  return paper;
}

std::vector<std::string> FitParamHeader() {
  return {"parameter", "best", "bounds", "start"};
}

std::vector<std::vector<TableCell>> FitParamRows(const Json& fit) {
  std::vector<std::vector<TableCell>> rows;
  const Json& params = Or(fit, "params");
  const Json& start = Or(Or(fit, "start"), "params");
  const Json& bounds = Or(fit, "param_bounds");
  if (!bounds.is_array()) return rows;
  for (const Json& b : bounds) {
    const Json& path = Or(b, "path");
    const std::string p = path.is_string() ? path.get<std::string>() : "";
    const bool log = Or(b, "log").is_boolean() && Or(b, "log").get<bool>();
    std::string range = "[" + CellText(Or(b, "lo")) + ", " +
                        CellText(Or(b, "hi")) + (log ? "], log" : "]");
    // A discrete field: the values it was fitted at.
    if (Or(b, "values").is_array()) {
      range = "one of";
      for (const Json& v : Or(b, "values"))
        range += (range == "one of" ? " " : ", ") + CellText(v);
    }
    rows.push_back({TableCell(p), ValueCell(Or(params, p)), TableCell(range),
                    ValueCell(Or(start, p))});
  }
  return rows;
}

std::vector<std::string> FitClaimHeader() {
  return {"claim", "metric",   "paper",  "band (+-)",
          "ours",  "residual", "within", "best residual"};
}

std::vector<std::vector<TableCell>> FitClaimRows(const Json& fit,
                                                 const std::string& key) {
  std::vector<std::vector<TableCell>> rows;
  const Json& targets = Or(fit, key);
  if (!targets.is_array()) return rows;
  for (const Json& t : targets) {
    const Json& within = Or(t, "within");
    rows.push_back(
        {TableCell(CellText(Or(t, "id"))), TableCell(CellText(Or(t, "metric"))),
         ValueCell(Or(t, "paper")), ValueCell(Or(t, "tolerance")),
         ValueCell(Or(t, "ours")), ValueCell(Or(t, "residual")),
         TableCell(within.is_boolean() ? (within.get<bool>() ? "yes" : "no")
                                       : "-"),
         ValueCell(Or(t, "best_residual"))});
  }
  return rows;
}

std::string UnreachableText(const Json& fit) {
  const Json& u = Or(fit, "unreachable");
  size_t targets = 0;
  for (const char* key : {"fitted", "holdout"})
    if (Or(fit, key).is_array()) targets += Or(fit, key).size();
  if (!u.is_array() || u.empty())
    return "every one of the " + std::to_string(targets) +
           " claims is within tolerance at some evaluated set-up";
  std::string list;
  for (const Json& c : u) {
    const Json& held = Or(c, "holdout");
    list += (list.empty() ? "" : ", ") + CellText(Or(c, "id")) + " (" +
            (held.is_boolean() && held.get<bool>() ? "held out, " : "") +
            "best " + CellText(Or(c, "best_residual")) + ")";
  }
  return std::to_string(u.size()) + " of " + std::to_string(targets) +
         " claims no evaluated set-up brings within tolerance: " + list;
}

void IdentifySection(ReportPage* page, const std::vector<FitReport>& fits) {
  if (fits.empty()) return;
  page->Heading(2, "Identified set-up", "identify");
  page->Paragraph(
      "The set-up a paper leaves unstated, fitted to its claims with "
      "`ortholab fit` within plausibility bounds: residuals are in "
      "tolerance units (<= 1 is \"reproduced\"); held-out claims were not "
      "fitted to; \"best residual\" is a claim's best over every evaluated "
      "set-up.");
  // Paper A's fits before paper B's, each paper's by folder.
  std::vector<const FitReport*> order;
  for (const FitReport& f : fits) order.push_back(&f);
  std::stable_sort(order.begin(), order.end(),
                   [](const FitReport* a, const FitReport* b) {
                     return FitPaper(a->fit) < FitPaper(b->fit);
                   });
  for (const FitReport* fp : order) {
    const FitReport& f = *fp;
    page->Heading(3, "Fit: " + f.rel, AnchorId("fit", f.rel));
    const FitPaperNote* note = NoteOf(FitPaper(f.fit));
    if (note != nullptr)
      page->Paragraph(std::string(note->what) + " (" + note->docs + ").");
    page->Paragraph("Objective " + CellText(Or(f.fit, "objective")) + " (" +
                    CellText(Or(f.fit, "loss")) + ", start " +
                    CellText(Or(Or(f.fit, "start"), "objective")) + ") after " +
                    CellText(Or(f.fit, "evaluations")) + " evaluations of " +
                    CellText(Or(f.fit, "claims_file")) + "; within tolerance " +
                    "at the best set-up: " + WithinCount(f.fit, "fitted") +
                    " fitted, " + WithinCount(f.fit, "holdout") +
                    " held-out claims.");
    page->Table(FitParamHeader(), FitParamRows(f.fit), false);
    page->Paragraph("Fitted claims:");
    page->Table(FitClaimHeader(), FitClaimRows(f.fit, "fitted"), false);
    const auto held = FitClaimRows(f.fit, "holdout");
    if (!held.empty()) {
      page->Paragraph("Held-out claims (predicted, not fitted):");
      page->Table(FitClaimHeader(), held, false);
    }
    page->Paragraph("Unreachable: " + UnreachableText(f.fit) + ".");
  }
}

}  // namespace ortholab
