// Tables in a paper's own layout, ours beside the paper's values. The layout
// lives beside the experiments as paper_tables.json (read by ReadLayout in
// papers/paper_table.cc; an example: experiments/paper_a/paper_tables.json);
// results come from result folders or, when none are given, from running
// the experiments in-process.
#pragma once

#include <string>
#include <vector>

#include "papers/verdict.h"
#include "report/report_page.h"
#include "report/table.h"

namespace ortholab {

// True when `dir` holds a paper_tables.json.
bool HasPaperTables(const std::string& dir);

// Renders every table of DIR/paper_tables.json. Each row's experiment is
// looked up by its `experiment` name in `results_dirs`; with no results
// folders, DIR/<experiment>.json is run. With a DIR/claims.json the tables
// end with its verdicts as `verdicts` says (papers/verdict.h). Throws
// InputError for a bad layout file or a missing result.
std::string PaperTables(const std::string& dir,
                        const std::vector<std::string>& results_dirs,
                        TableFormat format,
                        VerdictView verdicts = VerdictView::kSummary);

// Lets the report page `o` show papers: its has_paper_tables and
// paper_tables (Markdown, VerdictView::kSummaryAndFull) are HasPaperTables
// and PaperTables.
void SetPaperTables(ReportOptions* o);

}  // namespace ortholab
