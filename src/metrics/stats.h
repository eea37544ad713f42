// Named statistics of a trace column over a window, for results that are not
// step responses: paper B's mean hand force, its tracking error and lag at
// reversals, the excursion past an end-effector bound. No MuJoCo, no I/O;
// definitions in docs/metrics.md ("Statistics").
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace ortholab {

enum class StatKind {
  kMean,            // mean of y
  kMin,             // min of y
  kMax,             // max of y
  kMeanAbs,         // mean of |y|
  kMaxAbs,          // max of |y|
  kRms,             // sqrt(mean y^2)
  kMaxAbsError,     // max |y - r|
  kRmsError,        // sqrt(mean (y - r)^2)
  kExcursionBelow,  // max(0, max(r - y)): how far y went below r
  kExcursionAbove,  // max(0, max(y - r)): how far y went above r
  // Sum of the increases of the excursion e = max(0, r - y) (from e = 0
  // before the window): the depth y travels past a lower bound r, in and
  // out, counted once. One excursion to depth d gives d; a trajectory that
  // fluctuates at the bound, crossing it n times as deep, n d.
  kExcursionTravelBelow,
  kExcursionTravelAbove,  // the same past an upper bound, e = max(0, y - r)
  kReversalLag,   // mean delay of y behind r around r's turning points, s
  kRmsIncrement,  // sqrt(mean (y_i - y_{i-1})^2): a torque's change a row
  kMeanAbsSecondDifference,  // mean |y_i - 2 y_{i-1} + y_{i-2}|: chatter
  kEnergy,         // trapezoid integral of |y r| dt: y a torque, r a velocity
  kBandCrossings,  // passes of y - r from beyond one side of the band to
                   // beyond the other: an oscillation about r
};

// The band of kBandCrossings as a fraction of max |r|: the default
// settling band of the step metrics (MetricsConfig::band_fraction).
inline constexpr double kCrossingBandFraction = 0.02;

// How an aggregate combines one statistic over several signals.
enum class AggregateKind { kMean, kMax, kSum };

// Names as written in a spec ("mean", "max_abs_error", "reversal_lag"...).
const std::vector<std::string>& StatNames();
// kind of a name; std::nullopt when unknown.
std::optional<StatKind> StatKindFromName(const std::string& name);
// Whether the statistic needs a reference (column or constant); for kEnergy
// the "reference" is the velocity that multiplies the torque.
bool StatNeedsReference(StatKind kind);

// "mean", "max", "sum".
const std::vector<std::string>& AggregateNames();
std::optional<AggregateKind> AggregateKindFromName(const std::string& name);
// The per-signal values combined in their order (a sum from the first);
// `values` is non-empty.
double CombineStats(AggregateKind kind, const std::vector<double>& values);

// A window's samples by index from its first: the reversal lag reads the
// stretch around each turning point of the reference again once it knows
// how wide that stretch is (a quarter of the spacing to the neighbouring
// turning points, unknown until the next one).
class StatSamples {
 public:
  virtual ~StatSamples() = default;
  // Fills t_s, e (= y - r) and r of samples [begin, begin + count), all of
  // them already fed to the accumulator.
  virtual void Read(size_t begin, size_t count, double* t_s, double* e,
                    double* r) const = 0;
};

// Finds the turning points of a sequence fed one value at a time: strict
// local extrema after skipping flat runs; a flat run counts once, at its
// middle sample, so a sampled sine's peak is found where it is.
class TurningPointFinder {
 public:
  // Feeds sample `i` (0, 1, 2, ...); returns the index of a turning point
  // that this sample completes.
  std::optional<size_t> Add(double v);

 private:
  size_t n_ = 0;
  double prev_ = 0.0;
  int last_sign_ = 0;
  size_t flat_start_ = 0;
};

// ComputeStat one sample at a time: the one implementation of the
// statistics (ComputeStat feeds it from vectors). Feed the window's samples
// in time order; `samples` (not owned, may be null unless kind is
// kReversalLag) reads them again. Memory stays fixed however many samples
// are fed; sums run in the order of the definitions.
class StatAccumulator {
 public:
  StatAccumulator(StatKind kind, const StatSamples* samples);
  void Add(double t_s, double y, double r);
  // Throws std::invalid_argument as ComputeStat.
  double Result();

 private:
  // Adds the lag at turning point turns_[1] (its neighbours turns_[0] and
  // turns_[2], when there are), over samples [0, end).
  void ScoreTurn(size_t end);

  StatKind kind_;
  const StatSamples* samples_;
  size_t n_ = 0;
  double acc_ = 0.0;
  // Reversal lag: the last three turning points (-1: none), the sum of the
  // lags and how many.
  TurningPointFinder finder_;
  long turns_[3] = {-1, -1, -1};
  bool any_turn_ = false;
  double lag_sum_ = 0.0;
  int used_ = 0;
  // Increment and energy: the previous sample's y, |y r| and time; the
  // second difference also the one before.
  double prev_y_ = 0.0, prev_power_ = 0.0, prev_t_s_ = 0.0, prev2_y_ = 0.0;
  // Band crossings: max |r| so far and the side (-1, +1; 0: none yet) the
  // error was last beyond the band on.
  double max_abs_r_ = 0.0;
  int side_ = 0;
};

// Samples with t0_s <= t <= t1_s (t1 unset: to the end) are used; the mean
// statistics weigh samples equally (the trace is uniformly sampled).
// `reference` is ignored (may be empty) unless StatNeedsReference.
// Throws std::invalid_argument for sizes that differ, an empty window, a
// reversal lag with no reversal of the reference in the window, or an
// increment with fewer than 2 samples.
double ComputeStat(StatKind kind, const std::vector<double>& t_s,
                   const std::vector<double>& y,
                   const std::vector<double>& reference, double t0_s,
                   std::optional<double> t1_s);

// Times of the reference's turning points (strict local extrema after
// skipping flat runs) inside [t0, t1], for tests and plots.
std::vector<double> TurningPoints(const std::vector<double>& t_s,
                                  const std::vector<double>& r, double t0_s,
                                  std::optional<double> t1_s);

}  // namespace ortholab
