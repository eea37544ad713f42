// The merge of shard folders (sweep/sweep_runner.h MergeSweeps) with its
// summary policy (`merge --summaries`).
#pragma once

#include <string>
#include <vector>

#include "sweep/sweep_runner.h"

namespace ortholab {

// MergeSweeps, then the merged summary pair written when `summaries` says
// so for the plan's size (WritesSummaries: auto up to
// kAutoSummaryMaxVariants variants), else removed from out_dir (a merge in
// place would leave it stale). Returns whether it was written. The policy is
// parsed before anything is checked or written.
bool MergeSweeps(const std::vector<std::string>& inputs,
                 const std::string& out_dir, SummaryPolicy summaries);

}  // namespace ortholab
