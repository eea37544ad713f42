// Step-response and tracking metrics over a sampled trace. No MuJoCo, no
// I/O. Definitions are in docs/metrics.md; keep them in sync.
#pragma once

#include <array>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace ortholab {

// How to score one signal against one reference over one time window.
struct MetricsConfig {
  double t0_s = 0.0;            // window start (inclusive)
  std::optional<double> t1_s;   // window end (inclusive); unset = end of trace
  double band_fraction = 0.02;  // settling band, fraction of the scale
  // Steady-error window: the last steady_window_s seconds of the window;
  // unset = the last 10 % of the window.
  std::optional<double> steady_window_s;
  // Rest value of the signal; the scale is measured from it.
  double baseline = 0.0;
  // Size of the reference move; unset = max |r(t) - baseline| in the window.
  std::optional<double> scale;
  // AH weights on (overshoot_pct, steady_error, settling_time_s).
  std::array<double, 3> weights = {0.3, 0.5, 0.2};
  // Score the recovery from the window's largest |error| (a disturbance such
  // as a stiffness change): overshoot is the error's largest excursion to the
  // other side after that peak, and settling is counted from the peak.
  bool from_peak = false;
};

struct Metrics {
  double overshoot_pct = 0.0;
  double steady_error = 0.0;
  std::optional<double> settling_time_s;  // unset: never settled
  bool settled = false;
  // Always set: an unsettled response counts the whole window as t_s.
  std::optional<double> ah;
  double rms_error = 0.0;
  double max_error = 0.0;
  // Echo of what was used, so a reader can check the numbers.
  double t0_s = 0.0;
  double t1_s = 0.0;
  double scale = 0.0;
  double band_abs = 0.0;  // absolute band = band_fraction * scale
  // Empty when the step-response metrics (overshoot_pct, settling_time_s,
  // settled, ah) fit the reference; else why not (a reference at rest, or
  // one that crosses the baseline), and MetricsToJson writes them as null.
  std::string step_na_reason;
  int samples = 0;
  // from_peak only: the error at the window's largest |error| and its time.
  std::optional<double> peak_error;
  std::optional<double> peak_time_s;
};

// ComputeMetrics one sample at a time, for traces too long to hold: the one
// implementation of the metrics (ComputeMetrics feeds it from vectors).
//
//   MetricsAccumulator acc(config);          // throws for a bad config
//   for each sample i: acc.Add(t[i], y[i], r[i]);
//   acc.EndForward();                        // throws what ComputeMetrics does
//   for i = acc.last() down to acc.first():  // the window, back from its end
//     if (!acc.AddBackward(t[i], y[i] - r[i])) break;
//   Metrics m = acc.Result();
//
// The forward pass keeps a fixed number of sums and extrema. The steady
// error sums |e| back from the last sample and the settling time looks for
// the last sample outside a band that depends on the whole window's scale,
// so both need the window's samples a second time, from its end: the
// caller keeps them (in vectors, or spilled to a file for a long run).
// Sums run in the same order as the definitions: results are bit-identical
// however the samples are stored.
class MetricsAccumulator {
 public:
  explicit MetricsAccumulator(const MetricsConfig& config);

  // Every sample of the trace, in order (those outside the window too: the
  // times of all of them are checked).
  void Add(double t_s, double y, double r);
  // Ends the forward pass; throws std::invalid_argument as ComputeMetrics.
  void EndForward();
  // After EndForward: the window as indices into the Add sequence.
  size_t first() const { return first_; }
  size_t last() const { return last_; }
  // The window's samples from last() back; e = y - r. Returns false once
  // no earlier sample can change the result.
  bool AddBackward(double t_s, double e);
  // After the backward pass.
  Metrics Result() const;

 private:
  MetricsConfig config_;
  // Forward pass.
  size_t n_ = 0;
  double prev_t_s_ = 0.0;
  std::optional<std::string> time_error_, finite_error_;
  size_t count_ = 0, first_ = 0, last_ = 0;
  double t_first_s_ = 0.0, t_last_s_ = 0.0, r_last_ = 0.0;
  // Signed extremes of r - baseline: whether the reference moves, and to
  // one side only.
  double r_lo_ = 0.0, r_hi_ = 0.0;
  double r_max_ = 0.0, max_pos_ = 0.0, max_neg_ = 0.0, max_error_ = 0.0;
  double sum_sq_ = 0.0;
  // from_peak: the first sample of largest |e|, and the largest excursion
  // to the other side after it.
  double peak_e_ = 0.0, peak_t_s_ = 0.0, after_peak_ = 0.0;
  bool ended_ = false;
  // Backward pass.
  Metrics m_;
  double steady_start_s_ = 0.0;
  size_t back_i_ = 0;  // index of the next sample AddBackward expects
  double back_prev_t_s_ = 0.0;
  bool steady_done_ = false, settle_done_ = false;
  double steady_sum_ = 0.0;
  int steady_n_ = 0;
  std::optional<double> t_settle_s_;  // time of the first sample kept inside
};

// Throws std::invalid_argument with a one-line message for inputs that make
// the metrics meaningless (sizes differ, fewer than 2 samples in the window,
// non-increasing time, zero scale, band_fraction <= 0, window empty).
Metrics ComputeMetrics(const std::vector<double>& t_s,
                       const std::vector<double>& signal,
                       const std::vector<double>& reference,
                       const MetricsConfig& config);

// JSON object with the keys above; unset optionals are null, and so are the
// step-response metrics when step_na_reason is set (then under the key
// "step_metrics_na").
nlohmann::json MetricsToJson(const Metrics& m);

}  // namespace ortholab
