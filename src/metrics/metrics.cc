#include "metrics/metrics.h"

#include <cmath>
#include <cstddef>
#include <sstream>
#include <stdexcept>
#include <string>

#include "core/text.h"

namespace ortholab {
namespace {

// A broken invariant of the accumulator's call order (a programming error).
#define ORTHOLAB_METRICS_CHECK(cond)                                    \
  do {                                                                  \
    if (!(cond)) throw std::logic_error("metrics: call order: " #cond); \
  } while (0)

// std::fmax and std::fmin inline: the libm calls are a large part of Add.
// For numbers the result is x86's maxsd/minsd (the second argument when
// they compare equal, so the sign of a zero is as libm's on x86-64); NaN
// goes to libm.
inline double Max(double x, double y) {
  if (std::isnan(x) || std::isnan(y)) return std::fmax(x, y);
  return x > y ? x : y;
}
inline double Min(double x, double y) {
  if (std::isnan(x) || std::isnan(y)) return std::fmin(x, y);
  return x < y ? x : y;
}

[[noreturn]] void Fail(const std::string& what) {
  throw std::invalid_argument("metrics: " + what);
}

void CheckConfig(const MetricsConfig& c) {
  if (!std::isfinite(c.t0_s)) Fail("t0 must be finite");
  if (c.t1_s && !std::isfinite(*c.t1_s)) Fail("t1 must be finite");
  if (c.t1_s && *c.t1_s < c.t0_s) {
    Fail("t1 (" + FormatNumber(*c.t1_s, 17) + " s) is before t0 (" +
         FormatNumber(c.t0_s, 17) + " s)");
  }
  // !(x > 0) also rejects NaN.
  if (!(c.band_fraction > 0.0) || !std::isfinite(c.band_fraction)) {
    Fail("band_fraction must be > 0, got " + FormatNumber(c.band_fraction, 17));
  }
  if (c.steady_window_s &&
      (!(*c.steady_window_s >= 0.0) || !std::isfinite(*c.steady_window_s))) {
    Fail("steady_window_s must be >= 0, got " +
         FormatNumber(*c.steady_window_s, 17));
  }
  if (!std::isfinite(c.baseline)) Fail("baseline must be finite");
  if (c.scale && (!(*c.scale > 0.0) || !std::isfinite(*c.scale))) {
    Fail("metrics.scale must be > 0, got " + FormatNumber(*c.scale, 17));
  }
  for (double w : c.weights) {
    if (!std::isfinite(w)) Fail("AH weights must be finite");
  }
}

}  // namespace

MetricsAccumulator::MetricsAccumulator(const MetricsConfig& config)
    : config_(config) {
  CheckConfig(config_);
}

void MetricsAccumulator::Add(double t_s, double y, double r) {
  const size_t i = n_++;
  if (!time_error_) {
    if (!std::isfinite(t_s)) {
      time_error_ = "time is not finite at sample " + std::to_string(i);
    } else if (i > 0 && !(t_s > prev_t_s_)) {
      time_error_ = "time is not strictly increasing at sample " +
                    std::to_string(i) + " (t = " + FormatNumber(t_s, 17) +
                    " s after " + FormatNumber(prev_t_s_, 17) + " s)";
    }
  }
  prev_t_s_ = t_s;
  // With strictly increasing times (else EndForward throws) the window is
  // the samples with t0 <= t <= t1.
  if (t_s < config_.t0_s || (config_.t1_s && t_s > *config_.t1_s)) return;
  if (count_ == 0) {
    first_ = i;
    t_first_s_ = t_s;
  }
  ++count_;
  last_ = i;
  t_last_s_ = t_s;
  r_last_ = r;
  if (!finite_error_ && (!std::isfinite(y) || !std::isfinite(r))) {
    finite_error_ =
        "signal or reference is not finite at t = " + FormatNumber(t_s, 17) +
        " s";
  }
  r_max_ = Max(r_max_, std::fabs(r - config_.baseline));
  r_lo_ = Min(r_lo_, r - config_.baseline);
  r_hi_ = Max(r_hi_, r - config_.baseline);
  const double e = y - r;
  // The overshoot's direction is known at the end: keep both signs.
  max_pos_ = Max(max_pos_, 1.0 * e);
  max_neg_ = Max(max_neg_, -1.0 * e);
  if (config_.from_peak) {
    if (count_ == 1 || std::fabs(e) > std::fabs(peak_e_)) {
      peak_e_ = e;
      peak_t_s_ = t_s;
      after_peak_ = 0.0;
    } else {
      const double other_side = peak_e_ > 0.0 ? -e : (peak_e_ < 0.0 ? e : 0.0);
      after_peak_ = Max(after_peak_, other_side);
    }
  }
  max_error_ = Max(max_error_, std::fabs(e));
  sum_sq_ += e * e;
}

void MetricsAccumulator::EndForward() {
  if (time_error_) Fail(*time_error_);
  if (count_ < 2) {
    Fail("window [" + FormatNumber(config_.t0_s, 17) + ", " +
         (config_.t1_s ? FormatNumber(*config_.t1_s, 17) : std::string("end")) +
         "] s holds " + std::to_string(count_) +
         " sample(s); at least 2 are needed");
  }
  if (finite_error_) Fail(*finite_error_);

  Metrics& m = m_;
  m.samples = static_cast<int>(count_);
  m.t0_s = t_first_s_;
  m.t1_s = t_last_s_;
  if (config_.scale) {
    m.scale = *config_.scale;
  } else {
    if (!(r_max_ > 0.0)) {
      Fail("reference never leaves the baseline (" +
           FormatNumber(config_.baseline, 17) +
           ") in the window, so the scale is 0; set metrics.scale");
    }
    m.scale = r_max_;
  }
  m.band_abs = config_.band_fraction * m.scale;
  // Overshoot and settling describe a move of the reference away from rest
  // in one direction; a recovery from a peak is scored on the error instead.
  if (!config_.from_peak && r_lo_ == 0.0 && r_hi_ == 0.0) {
    m.step_na_reason = "the reference stays at the baseline (" +
                       FormatNumber(config_.baseline, 17) +
                       "): no move to overshoot or settle after";
  } else if (!config_.from_peak && r_lo_ < 0.0 && r_hi_ > 0.0) {
    m.step_na_reason = "the reference crosses the baseline (" +
                       FormatNumber(config_.baseline, 17) +
                       "): no single direction to overshoot in, no final "
                       "value to settle at";
  }

  // Overshoot is error in the direction of the final reference move, so a
  // downward step overshoots when y goes below r.
  const bool down = r_last_ - config_.baseline < 0.0;
  m.max_error = max_error_;
  m.overshoot_pct = 100.0 * (down ? max_neg_ : max_pos_) / m.scale;
  if (config_.from_peak) {
    // The recovery from the peak: its overshoot crosses the reference.
    m.overshoot_pct = 100.0 * after_peak_ / m.scale;
    m.peak_error = peak_e_;
    m.peak_time_s = peak_t_s_;
  }
  m.rms_error = std::sqrt(sum_sq_ / static_cast<double>(count_));

  const double steady_s = config_.steady_window_s
                              ? *config_.steady_window_s
                              : 0.1 * (t_last_s_ - t_first_s_);
  steady_start_s_ = t_last_s_ - steady_s;
  back_i_ = last_;
  ended_ = true;
}

bool MetricsAccumulator::AddBackward(double t_s, double e) {
  if (!ended_ || (steady_done_ && settle_done_)) return false;
  const size_t i = back_i_;
  // Steady error: back from the end; the last sample is always included.
  if (!steady_done_) {
    if (i != last_ && t_s < steady_start_s_) {
      steady_done_ = true;
    } else {
      steady_sum_ += std::fabs(e);
      ++steady_n_;
    }
  }
  // Settled from the first sample after the last one outside the band.
  if (!settle_done_) {
    if (std::fabs(e) > m_.band_abs) {
      if (i != last_) t_settle_s_ = back_prev_t_s_;
      settle_done_ = true;
    } else if (i == first_) {
      t_settle_s_ = t_s;
    }
  }
  back_prev_t_s_ = t_s;
  if (i == first_) {
    steady_done_ = settle_done_ = true;
  } else {
    --back_i_;
  }
  return !(steady_done_ && settle_done_);
}

Metrics MetricsAccumulator::Result() const {
  ORTHOLAB_METRICS_CHECK(ended_ && steady_done_ && settle_done_);
  Metrics m = m_;
  m.steady_error = steady_sum_ / steady_n_;
  // Settling is counted from the window's start, or from the peak: the
  // peak is outside the band unless every sample is inside (then 0).
  const double t_from_s = config_.from_peak ? peak_t_s_ : t_first_s_;
  if (t_settle_s_) m.settling_time_s = std::fmax(0.0, *t_settle_s_ - t_from_s);
  m.settled = m.settling_time_s.has_value();
  // An unsettled response enters AH with the rest of the window as its
  // settling time (censored): AH stays comparable, and is a lower bound.
  const auto& w = config_.weights;
  const double t_settle_s =
      m.settled ? *m.settling_time_s : t_last_s_ - t_from_s;
  m.ah = w[0] * m.overshoot_pct + w[1] * m.steady_error + w[2] * t_settle_s;
  return m;
}

Metrics ComputeMetrics(const std::vector<double>& t_s,
                       const std::vector<double>& signal,
                       const std::vector<double>& reference,
                       const MetricsConfig& config) {
  MetricsAccumulator acc(config);
  const std::size_t n = t_s.size();
  if (signal.size() != n || reference.size() != n) {
    Fail("time, signal and reference lengths differ (" + std::to_string(n) +
         ", " + std::to_string(signal.size()) + ", " +
         std::to_string(reference.size()) + ")");
  }
  for (std::size_t i = 0; i < n; ++i) acc.Add(t_s[i], signal[i], reference[i]);
  acc.EndForward();
  for (std::size_t i = acc.last() + 1; i-- > acc.first();) {
    if (!acc.AddBackward(t_s[i], signal[i] - reference[i])) break;
  }
  return acc.Result();
}

nlohmann::json MetricsToJson(const Metrics& m) {
  auto opt = [](const std::optional<double>& v) -> nlohmann::json {
    return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
  };
  const bool step = m.step_na_reason.empty();
  const nlohmann::json na(nullptr);
  nlohmann::json j{
      {"overshoot_pct", step ? nlohmann::json(m.overshoot_pct) : na},
      {"steady_error", m.steady_error},
      {"settling_time_s", step ? opt(m.settling_time_s) : na},
      {"settled", step ? nlohmann::json(m.settled) : na},
      {"ah", step ? opt(m.ah) : na},
      {"rms_error", m.rms_error},
      {"max_error", m.max_error},
      {"t0_s", m.t0_s},
      {"t1_s", m.t1_s},
      {"scale", m.scale},
      {"band_abs", m.band_abs},
      {"samples", m.samples},
  };
  if (!step) j["step_metrics_na"] = m.step_na_reason;
  if (m.peak_error) j["peak_error"] = *m.peak_error;
  if (m.peak_time_s) j["peak_time_s"] = *m.peak_time_s;
  return j;
}

}  // namespace ortholab
