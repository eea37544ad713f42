#include "experiment/compute_timer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <limits>
#include <vector>

namespace ortholab {
namespace {

using std::chrono::nanoseconds;

// The nearest-rank quantile num / den of `v` (sorted here).
uint64_t NearestRank(std::vector<uint64_t> v, long num, long den) {
  std::sort(v.begin(), v.end());
  const long n = static_cast<long>(v.size());
  return v[std::max(1L, (n * num + den - 1) / den) - 1];
}

TEST(ComputeTimerTest, ExactQuantilesAreNearestRankAndOverPeriodIsCounted) {
  // 1..100 us in a scrambled order; the period 90 us: 91..100 are over it.
  ComputeTimer timer(100, 90e-6);
  for (int i = 0; i < 100; ++i)
    timer.Add(nanoseconds(1000L * (1 + (i * 37) % 100)));
  const ComputeTiming t = timer.Summary();
  EXPECT_TRUE(t.exact);
  EXPECT_EQ(t.calls, 100);
  EXPECT_DOUBLE_EQ(t.period_s, 90e-6);
  EXPECT_DOUBLE_EQ(t.p50_us, 50.0);
  EXPECT_DOUBLE_EQ(t.p99_us, 99.0);
  EXPECT_DOUBLE_EQ(t.max_us, 100.0);
  EXPECT_DOUBLE_EQ(t.mean_us, 50.5);
  EXPECT_EQ(t.over_period, 10);
}

TEST(ComputeTimerTest, ACallOfExactlyThePeriodIsNotOverIt) {
  ComputeTimer timer(3, 1e-3);
  timer.Add(nanoseconds(1000000));
  timer.Add(nanoseconds(1000001));
  timer.Add(nanoseconds(5));
  EXPECT_EQ(timer.Summary().over_period, 1);
}

TEST(ComputeTimerTest, NoCallsGiveZeroes) {
  ComputeTimer timer(0, 1e-3);
  const ComputeTiming t = timer.Summary();
  EXPECT_EQ(t.calls, 0);
  EXPECT_EQ(t.over_period, 0);
  EXPECT_EQ(t.max_us, 0.0);
}

TEST(ComputeTimerTest, BucketsAreOrderedAndTheirTopIsWithinAFractionOf128) {
  std::vector<uint64_t> values = {0, 1, 127, 128, 129, 255, 256, 257, 1023};
  for (int e = 10; e < 64; ++e) {
    const uint64_t p = uint64_t{1} << e;
    values.insert(values.end(), {p - 1, p, p + 1, p + p / 3});
  }
  values.push_back(std::numeric_limits<uint64_t>::max());
  std::sort(values.begin(), values.end());
  size_t last = 0;
  for (uint64_t v : values) {
    const size_t b = ComputeTimer::Bucket(v);
    EXPECT_GE(b, last) << v;
    last = b;
    const uint64_t top = ComputeTimer::BucketTop(b);
    EXPECT_GE(top, v) << v;
    EXPECT_LE(top - v, v / 128) << v;  // exact below 256 ns
    if (b > 0) EXPECT_LT(ComputeTimer::BucketTop(b - 1), v) << v;
  }
}

TEST(ComputeTimerTest, ALongRunUsesTheHistogramWithinItsResolution) {
  // More calls than are kept one by one: a histogram of fixed size.
  const long n = kExactComputeCalls + 5000;
  ComputeTimer timer(n, 100e-6);
  std::vector<uint64_t> all;
  uint64_t x = 12345;
  for (long i = 0; i < n; ++i) {
    x = x * 6364136223846793005ULL + 1442695040888963407ULL;
    // 2-60 us with a tail of 1 % to 2 ms.
    uint64_t ns = 2000 + (x >> 40) % 58000;
    if ((x >> 20) % 100 == 0) ns = 2000000 + (x >> 33) % 1000;
    all.push_back(ns);
    timer.Add(nanoseconds(ns));
  }
  const ComputeTiming t = timer.Summary();
  EXPECT_FALSE(t.exact);
  EXPECT_EQ(t.calls, n);
  const long over = std::count_if(all.begin(), all.end(),
                                  [](uint64_t v) { return v > 100000; });
  EXPECT_EQ(t.over_period, over);
  EXPECT_DOUBLE_EQ(t.max_us, *std::max_element(all.begin(), all.end()) * 1e-3);
  for (auto [q, got] : {std::pair<long, double>{50, t.p50_us},
                        std::pair<long, double>{99, t.p99_us}}) {
    const double exact_us = NearestRank(all, q, 100) * 1e-3;
    EXPECT_GE(got, exact_us) << "p" << q;
    EXPECT_LE(got, exact_us * (1 + 1.0 / 128)) << "p" << q;
  }
  EXPECT_LE(t.p50_us, t.p99_us);
  EXPECT_LE(t.p99_us, t.max_us);
}

TEST(ComputeTimerTest, MoreCallsThanExpectedStillCountEveryCall) {
  ComputeTimer timer(4, 1e-3);
  for (int i = 1; i <= 10; ++i) timer.Add(nanoseconds(1000 * i));
  const ComputeTiming t = timer.Summary();
  EXPECT_EQ(t.calls, 10);
  EXPECT_FALSE(t.exact);
  EXPECT_DOUBLE_EQ(t.max_us, 10.0);
  EXPECT_GE(t.p50_us, 5.0);
  EXPECT_LE(t.p50_us, 5.0 * (1 + 1.0 / 128));
}

// Each clock times a 2 ms spin on steady_clock to within 2 % (the TSC's
// rate is calibrated; a wrong rate or unit is off by a factor).
TEST(ComputeTimerTest, BothClocksTimeAKnownSpan) {
  for (bool tsc : {true, false}) {
    ComputeTimer timer(1, 1e-3, tsc);
    EXPECT_EQ(timer.uses_tsc(), tsc && CpuHasInvariantTsc());
    double best_us = 1e300;
    for (int rep = 0; rep < 5; ++rep) {
      ComputeTimer one(1, 1e-3, tsc);
      const auto t0 = std::chrono::steady_clock::now();
      const uint64_t start = one.Now();
      while (std::chrono::steady_clock::now() - t0 <
             std::chrono::milliseconds(2)) {
      }
      one.Stop(start);
      const ComputeTiming t = one.Summary();
      EXPECT_EQ(t.calls, 1);
      EXPECT_EQ(t.over_period, 1) << "2 ms is over the 1 ms period";
      best_us = std::min(best_us, t.max_us);
    }
    EXPECT_GE(best_us, 2000.0 * 0.98) << "tsc " << tsc;
    EXPECT_LE(best_us, 2000.0 * 1.02) << "tsc " << tsc;
  }
}

}  // namespace
}  // namespace ortholab
