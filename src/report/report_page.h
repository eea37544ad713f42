// `ortholab report`: one self-contained page (HTML or Markdown) over a
// results folder: a table of contents, comparisons of like with like, and a
// section per study (paper, group of runs, sweep, tuning), each run folded
// with the figure that fits it, its metrics and resolved spec. The page
// holds no timestamps, so the same inputs give the same bytes (docs/report.md).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "report/summary_folder.h"

namespace ortholab {

enum class ReportFormat { kHtml, kMarkdown };

// "html" or "md" ("markdown"). An empty name picks Markdown when `out` ends
// in ".md" and HTML otherwise. Throws InputError("--format", ...) for
// anything else.
ReportFormat ParseReportFormat(const std::string& name, const std::string& out);

// The headings of a paper's verdict sections (ReportOptions::paper_tables).
inline constexpr const char* kVerdictsNotReproduced = "Rows not reproduced";
inline constexpr const char* kVerdictsEveryRow = ": every row";

struct ReportOptions {
  std::string results_dir;
  std::string out;  // the page; figures go to <dir of out>/figures/
  ReportFormat format = ReportFormat::kHtml;
  // Experiments folders holding paper_tables.json, each shown with the
  // results under its name's sub-folder (else all). The papers' tables are
  // src/papers', above this layer: SetPaperTables (papers/paper_table.h)
  // sets the two functions, needed when paper_dirs is not empty.
  std::vector<std::string> paper_dirs;
  std::function<bool(const std::string& paper_dir)> has_paper_tables;
  // The paper's tables in Markdown from the results under results_dir; then,
  // when it has claims, its verdict summary (a "## " heading naming
  // "verdicts", the count line first), its "### " kVerdictsNotReproduced
  // list, and the full verdict table under a "## " heading ending in
  // kVerdictsEveryRow. The page shows the summary and folds the two others.
  std::function<std::string(const std::string& paper_dir,
                            const std::string& results_dir)>
      paper_tables;
  // Folders holding `ortholab tune` outputs (best.json, at any depth): one
  // table row per tuning, start and best objective and the best parameters.
  std::vector<std::string> tune_dirs;
  // Writes a sweep's summary pair from its store (WriteSweepSummary, in the
  // sweep layer above this one): a sweep folder without summary.json (its
  // summaries not written) is shown from that export, as with them. Needed
  // when the results hold such a sweep.
  SummaryWriter write_summary;
  bool plots = true;
  // The plotting script and interpreter; empty: scripts/plot under
  // DataDir() (core/paths.h) and /usr/bin/python3.
  std::string plot_script;
  std::string python;
};

// Draws the figures (unless !plots) and returns the page. Throws InputError
// when the results folder is missing or holds no result.json, or a paper
// folder has no paper_tables.json.
std::string BuildReportPage(const ReportOptions& o);

// BuildReportPage, then writes the page atomically to o.out.
void WriteReport(const ReportOptions& o);

}  // namespace ortholab
