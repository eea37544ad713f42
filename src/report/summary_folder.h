// The folder a reader of a sweep's summary pair (summary.json, summary.csv)
// reads it from: the sweep folder itself when it has the pair, else, for a
// sweep whose summaries were not written (`--summaries never`, or auto
// above kAutoSummaryMaxVariants: sweep/sweep_runner.h), its store's export
// into a temporary folder, removed with the object. `table`'s pivots and
// the report's sweep sections read the same bytes either way.
#pragma once

#include <functional>
#include <string>

namespace ortholab {

// Writes DIR's summary pair into DEST from DIR's store and sweep.json
// (sweep/sweep_runner.h WriteSweepSummary; the sweep layer is above this
// one, so the command hands it in). It must verify every row against its
// checksum before it exports any (ResultsStore::VerifyRows), as
// WriteSweepSummary does: SummaryFolder leaves that check to it.
using SummaryWriter =
    std::function<void(const std::string& dir, const std::string& dest)>;

// Whether DIR is a sweep folder (a sweep.json) whose summary the store can
// give: it has a results store and no summary.json.
bool IsStoreOnlySweep(const std::string& dir);

class SummaryFolder {
 public:
  // For a store-only sweep (IsStoreOnlySweep) whose store holds a row of
  // every plan index: writes the export with `write` into a fresh
  // temporary folder (the writer verifies every row against its checksum:
  // a tampered row is InputError naming the store, the variant and the
  // field). A store that lacks variants (a shard, a sweep not finished)
  // has no summary: its rows are verified here, path() stays DIR and
  // exported() is false, and its rows are read as runs. Any other folder:
  // itself. InputError from the store or the writer propagates (a tampered row
  // is never shown); WriteError when no temporary folder can be made.
  SummaryFolder(const std::string& dir, const SummaryWriter& write);
  ~SummaryFolder();
  SummaryFolder(const SummaryFolder&) = delete;
  SummaryFolder& operator=(const SummaryFolder&) = delete;

  // The folder holding the summary pair (or DIR when there is none).
  const std::string& path() const { return path_; }
  // Whether path() is the store's temporary export.
  bool exported() const { return !temporary_.empty(); }
  // Whether path() holds a summary.json (the folder's own or the export).
  bool has_summary() const;

 private:
  std::string path_, temporary_;
};

}  // namespace ortholab
