// The controller's compute time per call over one run, for its real-time
// feasibility (timing.json, docs/sweep.md): nearest-rank p50 and p99, max,
// mean, and the calls that took longer than the control period, in memory
// bounded whatever the run's length.
#pragma once

#include <chrono>
#include <cstdint>
#include <vector>

namespace ortholab {

// At most this many calls are kept one by one (exact quantiles; 512 KiB);
// a run with more calls counts them in ComputeTimer's fixed histogram.
inline constexpr long kExactComputeCalls = 1L << 16;
// The histogram's sub-buckets per power of two of nanoseconds: a quantile
// from it is at most 1/128 (0.8 %) above the exact one (times under 128 ns
// are exact).
inline constexpr int kComputeHistogramSubBuckets = 128;

// What ComputeTimer measured.
struct ComputeTiming {
  long calls = 0;         // controller calls timed
  double period_s = 0.0;  // the control period they are held against
  double mean_us = 0.0, p50_us = 0.0, p99_us = 0.0, max_us = 0.0;
  long over_period = 0;  // calls whose compute time exceeded period_s
  bool exact = true;     // quantiles exact; else histogram upper bounds
  bool tsc = false;      // timed by the time-stamp counter; else steady_clock
};

// Whether this CPU's time-stamp counter is invariant (a constant rate that
// runs in every power state: CPUID 0x80000007 EDX bit 8, Linux's
// constant_tsc and nonstop_tsc), so that it can time the calls.
bool CpuHasInvariantTsc();
// The time-stamp counter's period in ns, calibrated against steady_clock;
// 0 when the counter is not invariant. Both found once per process, on
// first use (neither changes).
double ProcessNsPerTick();

class ComputeTimer {
 public:
  // `expected_calls`: the run's controller calls (sizes the buffer, or
  // chooses the histogram beyond kExactComputeCalls); `period_s` the
  // control period. `use_tsc`: Now() reads the time-stamp counter (10 ns
  // against steady_clock's 25 ns on a KVM guest), converted with a rate
  // calibrated once per process against steady_clock; ignored (steady_clock)
  // when the CPU's counter is not invariant.
  ComputeTimer(long expected_calls, double period_s, bool use_tsc = true);

  // A reading of the timer's clock, in its ticks (for Stop).
  uint64_t Now() const {
#if defined(__x86_64__)
    if (use_tsc_) return __builtin_ia32_rdtsc();
#endif
    return static_cast<uint64_t>(
        std::chrono::steady_clock::now().time_since_epoch().count());
  }
  // Counts the call that began at `start` (a Now()) and ends now.
  void Stop(uint64_t start) {
    const uint64_t ticks = Now() - start;
    AddNs(use_tsc_
              ? static_cast<uint64_t>(static_cast<double>(ticks) * ns_per_tick_)
              : ticks);
  }
  // Whether Now() reads the time-stamp counter.
  bool uses_tsc() const { return use_tsc_; }

  // One call's compute time. Constant time, no allocation.
  void Add(std::chrono::nanoseconds d) {
    AddNs(d.count() > 0 ? static_cast<uint64_t>(d.count()) : 0);
  }
  void AddNs(uint64_t ns) {
    ++calls_;
    sum_ns_ += static_cast<double>(ns);
    if (ns > max_ns_) max_ns_ = ns;
    over_period_ += ns > period_ns_;
    if (!histogram_.empty()) {
      ++histogram_[Bucket(ns)];
    } else if (samples_.size() < samples_.capacity()) {
      samples_.push_back(ns);  // reserved: no allocation
    } else {
      ToHistogram(ns);  // more calls than expected
    }
  }

  // The summary so far (orders the kept samples).
  ComputeTiming Summary();

  // The histogram bucket of `ns` and the largest value it holds (public
  // for the tests).
  static size_t Bucket(uint64_t ns);
  static uint64_t BucketTop(size_t bucket);

 private:
  // The nearest-rank quantile num / den: the smallest value that at least
  // ceil(calls * num / den) of the calls do not exceed.
  uint64_t Quantile(long num, long den);
  // Moves the kept samples into the histogram, then counts `ns` there.
  void ToHistogram(uint64_t ns);

  bool use_tsc_;
  double ns_per_tick_;  // the counter's calibrated period (use_tsc_)
  double period_s_;
  uint64_t period_ns_;
  long calls_ = 0;
  double sum_ns_ = 0.0;
  uint64_t max_ns_ = 0;
  long over_period_ = 0;
  std::vector<uint64_t> samples_;    // exact mode
  std::vector<uint64_t> histogram_;  // histogram mode (non-empty)
};

}  // namespace ortholab
