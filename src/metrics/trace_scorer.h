// Scores a trace row by row as a run makes it, in memory that does not grow
// with the run's length: the metrics windows and statistics of a spec,
// with the same accumulators ComputeMetrics and ComputeStat use, so the
// numbers are bit-identical to scoring the whole trace at the end.
//
// What a second pass needs (each window's error y - r and time, from the
// end back, and the reference around its turning points for a reversal
// lag) is kept in a SpillStore: in memory for a short run, in an unlinked
// temporary file for a long one, 8 bytes per row for the time and for each
// distinct (signal, reference) pair and reversal-lag reference, for the
// rows inside some window only.
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "metrics/metrics.h"
#include "metrics/spill.h"
#include "metrics/stats.h"

namespace ortholab {

// Where a window's or a statistic's reference comes from: a column of the
// rows, a constant, or nothing (statistics that need none).
struct ScoredReference {
  std::optional<size_t> column;
  std::optional<double> value;
};

struct ScoredWindow {
  MetricsConfig config;
  size_t signal = 0;  // column of the rows
  ScoredReference reference;
};

struct ScoredStat {
  StatKind kind = StatKind::kMean;
  size_t signal = 0;
  ScoredReference reference;
  double t0_s = 0.0;
  std::optional<double> t1_s;
};

class TraceScorer {
 public:
  struct Result {
    // Per window: the metrics, or why they cannot be computed (the message
    // ComputeMetrics would throw).
    std::vector<std::optional<Metrics>> windows;
    std::vector<std::string> window_errors;
    // Per statistic: unset when ComputeStat would throw.
    std::vector<std::optional<double>> stats;
  };

  // Rows hold the time in column 0. `memory_bytes` bounds the spill's
  // memory (SpillStore).
  TraceScorer(std::vector<ScoredWindow> windows, std::vector<ScoredStat> stats,
              size_t memory_bytes = SpillStore::kDefaultMemoryBytes);
  ~TraceScorer();
  TraceScorer(const TraceScorer&) = delete;
  TraceScorer& operator=(const TraceScorer&) = delete;

  // One row of the trace; rows come in time order. Throws std::runtime_error
  // when the spill file cannot be written. A window whose config is bad is
  // not an exception here: Finish reports it as that window's error.
  void Row(const double* row);
  Result Finish();
  // Whether the second-pass values went to a file (for tests).
  bool spilled_to_disk() const { return spill_ && spill_->on_disk(); }

 private:
  class StatView;
  struct Window {
    ScoredWindow spec;
    std::optional<MetricsAccumulator> acc;  // unset: bad config
    std::string config_error;
    size_t e_slot = 0;
  };
  struct Stat {
    ScoredStat spec;
    bool needs_reference = false;
    std::unique_ptr<StatView> view;  // reversal lag's second reads
    std::optional<StatAccumulator> acc;
    bool started = false;
    size_t first_row = 0;  // the row of its first sample
    size_t e_slot = 0, r_slot = 0;
  };
  // One value of a spill record: e = y - r of a (signal, reference) pair,
  // or a reference r alone.
  struct Slot {
    bool error = false;
    size_t signal = 0;
    ScoredReference reference;
  };
  size_t SlotOf(const Slot& s);
  static double ReferenceOf(const ScoredReference& r, const double* row);
  static bool Inside(double t, double t0, const std::optional<double>& t1) {
    return t >= t0 && (!t1 || t <= *t1);
  }

  std::vector<Window> windows_;
  std::vector<Stat> stats_;
  std::vector<Slot> slots_;  // record = t, then these
  size_t memory_bytes_;
  // Rows with lo <= t <= hi (the hull of the windows that need a second
  // pass) are spilled; spill_base_ is the row index of record 0.
  double lo_s_ = 0.0;
  std::optional<double> hi_s_;
  std::unique_ptr<SpillStore> spill_;
  bool spill_started_ = false;
  size_t spill_base_ = 0;
  size_t rows_ = 0;
  std::vector<double> record_;
};

}  // namespace ortholab
