#include "experiment/compute_timer.h"

#include <algorithm>
#include <cmath>
#if defined(__x86_64__)
#include <cpuid.h>
#endif

namespace ortholab {
namespace {

// Buckets: values below 2 * kSub exactly, then kSub per power of two up to
// 2^64 ns.
constexpr uint64_t kSub = kComputeHistogramSubBuckets;
constexpr int kSubBits = 7;
static_assert(kSub == 1u << kSubBits, "sub-buckets are a power of two");
constexpr size_t kBuckets = (64 - kSubBits + 1) * kSub;

double Us(uint64_t ns) { return static_cast<double>(ns) / 1000.0; }

// The spin the counter's rate is measured over: each process pays it once,
// on its first timed call (a whole `run` of a cheap controller lasts
// 200 ms).
constexpr auto kCalibrationSpan = std::chrono::microseconds(250);

// Nanoseconds per time-stamp-counter tick: steady_clock's and the
// counter's advance over kCalibrationSpan. Each end is a clock reading
// between two counter readings (their midpoint), the closest of 8 pairs so
// that a preemption inside a pair does not move it: each end is good to
// about 10 ns, the rate to about 1e-4.
double MeasureNsPerTick() {
#if defined(__x86_64__)
  using Clock = std::chrono::steady_clock;
  auto pair = [](double* tsc) {
    Clock::time_point best_t;
    uint64_t best_width = ~uint64_t{0};
    for (int i = 0; i < 8; ++i) {
      const uint64_t a = __builtin_ia32_rdtsc();
      const Clock::time_point t = Clock::now();
      const uint64_t b = __builtin_ia32_rdtsc();
      if (b - a < best_width) {
        best_width = b - a;
        best_t = t;
        *tsc = 0.5 * (static_cast<double>(a) + static_cast<double>(b));
      }
    }
    return best_t;
  };
  double tsc0 = 0.0, tsc1 = 0.0;
  const Clock::time_point t0 = pair(&tsc0);
  while (Clock::now() - t0 < kCalibrationSpan) {
  }
  const Clock::time_point t1 = pair(&tsc1);
  const double ns = std::chrono::duration<double, std::nano>(t1 - t0).count();
  return tsc1 > tsc0 ? ns / (tsc1 - tsc0) : 0.0;
#else
  return 0.0;
#endif
}

}  // namespace

double ProcessNsPerTick() {
  // CPUID is a trap to the hypervisor on a virtual machine: once, with the
  // calibration, per process.
  static const double ns_per_tick =
      CpuHasInvariantTsc() ? MeasureNsPerTick() : 0.0;
  return ns_per_tick;
}

bool CpuHasInvariantTsc() {
#if defined(__x86_64__)
  unsigned eax = 0, ebx = 0, ecx = 0, edx = 0;
  if (!__get_cpuid(0x80000000u, &eax, &ebx, &ecx, &edx) || eax < 0x80000007u)
    return false;
  __get_cpuid(0x80000007u, &eax, &ebx, &ecx, &edx);
  return (edx >> 8) & 1u;
#else
  return false;
#endif
}

ComputeTimer::ComputeTimer(long expected_calls, double period_s, bool use_tsc)
    : use_tsc_(use_tsc && ProcessNsPerTick() > 0.0),
      ns_per_tick_(use_tsc_ ? ProcessNsPerTick() : 0.0),
      period_s_(period_s),
      period_ns_(static_cast<uint64_t>(std::llround(period_s * 1e9))) {
  if (expected_calls <= kExactComputeCalls) {
    samples_.reserve(static_cast<size_t>(std::max(1L, expected_calls)));
  } else {
    histogram_.assign(kBuckets, 0);
  }
}

size_t ComputeTimer::Bucket(uint64_t ns) {
  // shift = 0 below 2^(kSubBits + 1); then the top kSubBits + 1 bits of ns
  // (128..255) after `shift` more are dropped.
  const int top = ns == 0 ? 0 : 63 - __builtin_clzll(ns);
  const int shift = top > kSubBits ? top - kSubBits : 0;
  return static_cast<size_t>(shift) * kSub + static_cast<size_t>(ns >> shift);
}

uint64_t ComputeTimer::BucketTop(size_t bucket) {
  if (bucket < 2 * kSub) return bucket;
  const int shift = static_cast<int>(bucket / kSub) - 1;
  const uint64_t low = static_cast<uint64_t>(bucket - shift * kSub) << shift;
  return low + ((uint64_t{1} << shift) - 1);
}

void ComputeTimer::ToHistogram(uint64_t ns) {
  histogram_.assign(kBuckets, 0);
  for (uint64_t s : samples_) ++histogram_[Bucket(s)];
  ++histogram_[Bucket(ns)];
  samples_ = {};
}

uint64_t ComputeTimer::Quantile(long num, long den) {
  const long rank = std::max(1L, (calls_ * num + den - 1) / den);  // 1-based
  if (histogram_.empty()) {
    auto nth = samples_.begin() + (rank - 1);
    std::nth_element(samples_.begin(), nth, samples_.end());
    return *nth;
  }
  long seen = 0;
  for (size_t b = 0; b < histogram_.size(); ++b) {
    seen += static_cast<long>(histogram_[b]);
    if (seen >= rank) return std::min(BucketTop(b), max_ns_);
  }
  return max_ns_;
}

ComputeTiming ComputeTimer::Summary() {
  ComputeTiming t;
  t.calls = calls_;
  t.period_s = period_s_;
  t.over_period = over_period_;
  t.exact = histogram_.empty();
  t.tsc = use_tsc_;
  if (calls_ == 0) return t;
  t.mean_us = sum_ns_ / static_cast<double>(calls_) / 1000.0;
  t.p50_us = Us(Quantile(1, 2));
  t.p99_us = Us(Quantile(99, 100));
  t.max_us = Us(max_ns_);
  return t;
}

}  // namespace ortholab
