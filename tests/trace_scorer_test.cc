#include "metrics/trace_scorer.h"

#include <dirent.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "metrics/spill.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::TempDir;

// Bitwise equality, so -0.0 != 0.0 and NaN == NaN.
bool Same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void ExpectSameMetrics(const Metrics& a, const Metrics& b) {
  EXPECT_TRUE(Same(a.overshoot_pct, b.overshoot_pct));
  EXPECT_TRUE(Same(a.steady_error, b.steady_error));
  EXPECT_EQ(a.settling_time_s.has_value(), b.settling_time_s.has_value());
  if (a.settling_time_s && b.settling_time_s) {
    EXPECT_TRUE(Same(*a.settling_time_s, *b.settling_time_s));
  }
  EXPECT_EQ(a.settled, b.settled);
  EXPECT_TRUE(Same(*a.ah, *b.ah));
  EXPECT_TRUE(Same(a.rms_error, b.rms_error));
  EXPECT_TRUE(Same(a.max_error, b.max_error));
  EXPECT_TRUE(Same(a.t0_s, b.t0_s));
  EXPECT_TRUE(Same(a.t1_s, b.t1_s));
  EXPECT_TRUE(Same(a.scale, b.scale));
  EXPECT_TRUE(Same(a.band_abs, b.band_abs));
  EXPECT_EQ(a.samples, b.samples);
}

// Files in a folder (to see that the spill file is unlinked at once).
int FilesIn(const std::string& dir) {
  int n = 0;
  DIR* d = opendir(dir.c_str());
  while (dirent* e = readdir(d)) {
    if (std::strcmp(e->d_name, ".") != 0 && std::strcmp(e->d_name, "..") != 0)
      ++n;
  }
  closedir(d);
  return n;
}

class ScopedTmpdir {
 public:
  explicit ScopedTmpdir(const std::string& dir) {
    const char* old = getenv("TMPDIR");
    if (old) old_ = old;
    had_ = old != nullptr;
    setenv("TMPDIR", dir.c_str(), 1);
  }
  ~ScopedTmpdir() {
    if (had_) {
      setenv("TMPDIR", old_.c_str(), 1);
    } else {
      unsetenv("TMPDIR");
    }
  }

 private:
  std::string old_;
  bool had_ = false;
};

TEST(SpillStoreTest, ReadsBackAcrossMemoryAndFileAndLeavesNoFile) {
  TempDir dir;
  ScopedTmpdir tmp(dir.path());
  SpillStore s(3, 10 * 3 * sizeof(double));  // 10 records in memory
  std::vector<double> rec(3);
  for (int i = 0; i < 95; ++i) {
    rec = {i * 1.0, -i * 1.0, i * 0.5};
    s.Append(rec.data());
    if (i == 9) EXPECT_FALSE(s.on_disk());
  }
  EXPECT_TRUE(s.on_disk());
  EXPECT_EQ(s.size(), 95u);
  EXPECT_EQ(FilesIn(dir.path()), 0) << "the spill file must be unlinked";
  // Spans the file and the write buffer.
  std::vector<double> out(3 * 95);
  s.Read(0, 95, out.data());
  for (int i = 0; i < 95; ++i) {
    EXPECT_EQ(out[3 * i], i * 1.0);
    EXPECT_EQ(out[3 * i + 1], -i * 1.0);
    EXPECT_EQ(out[3 * i + 2], i * 0.5);
  }
  s.Read(88, 3, out.data());
  EXPECT_EQ(out[0], 88.0);
  EXPECT_THROW(s.Read(94, 2, out.data()), std::logic_error);
}

TEST(SpillStoreTest, AShortRunHoldsAFewKiBAndALongOneItsWholeBuffer) {
  TempDir dir;
  ScopedTmpdir tmp(dir.path());
  constexpr size_t kMemory = 256 << 10;  // 16384 records of 2 in memory
  SpillStore s(2, kMemory);
  EXPECT_EQ(s.buffer_bytes(), 0u);
  std::vector<double> rec(2);
  const int n = 40000;  // the first buffer, the whole one, then the file
  for (int i = 0; i < n; ++i) {
    rec = {i * 1.0, i * -0.25};
    s.Append(rec.data());
    if (i == 9) {
      // A 10-step run: not the default 4 MiB (nor this 256 KiB).
      EXPECT_LE(s.buffer_bytes(), SpillStore::kFirstBytes);
      EXPECT_GT(s.buffer_bytes(), 0u);
    }
    if (i == 16383) {
      EXPECT_EQ(s.buffer_bytes(), kMemory);
      EXPECT_FALSE(s.on_disk());
    }
  }
  EXPECT_TRUE(s.on_disk());
  std::vector<double> out(2 * n);
  s.Read(0, n, out.data());
  for (int i = 0; i < n; ++i) {
    ASSERT_EQ(out[2 * i], i * 1.0) << i;
    ASSERT_EQ(out[2 * i + 1], i * -0.25) << i;
  }
}

TEST(SpillStoreTest, AnUnwritableFolderIsARuntimeError) {
  ScopedTmpdir tmp("/nonexistent/folder");
  SpillStore s(1, sizeof(double));
  double v = 1;
  s.Append(&v);
  EXPECT_THROW(s.Append(&v), std::runtime_error);
}

// A trace with a time column, a noisy step response, a sine reference and
// a signal that lags it, scored both by the scorer (with a small spill
// memory, so the file is used) and by ComputeMetrics/ComputeStat.
struct Trace3 {
  std::vector<double> t, step_ref, step_y, sine_ref, sine_y;
  std::vector<std::vector<double>> Rows() const {
    std::vector<std::vector<double>> rows;
    for (size_t i = 0; i < t.size(); ++i)
      rows.push_back({t[i], step_ref[i], step_y[i], sine_ref[i], sine_y[i]});
    return rows;
  }
};

Trace3 MakeTrace(size_t n, unsigned seed) {
  Trace3 tr;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (size_t i = 0; i < n; ++i) {
    const double t = i * 0.001;
    tr.t.push_back(t);
    tr.step_ref.push_back(t < 0.2 ? 0.0 : -3.0);
    tr.step_y.push_back(t < 0.2 ? 0.0
                                : -3.0 * (1 - std::exp(-(t - 0.2) / 0.05) *
                                                  std::cos(40 * (t - 0.2))) +
                                      noise(rng));
    tr.sine_ref.push_back(std::sin(2 * M_PI * t / 0.37));
    tr.sine_y.push_back(0.9 * std::sin(2 * M_PI * (t - 0.004) / 0.37) +
                        noise(rng));
  }
  return tr;
}

TEST(TraceScorerTest, EqualsTheVectorFunctionsBitForBit) {
  TempDir dir;
  ScopedTmpdir tmp(dir.path());
  const Trace3 tr = MakeTrace(5000, 7);
  std::vector<ScoredWindow> windows;
  std::vector<MetricsConfig> configs(5);
  configs[1].t0_s = 0.2;
  configs[2].t0_s = 0.2;
  configs[2].t1_s = 3.3;
  configs[2].steady_window_s = 0.5;
  configs[2].band_fraction = 0.005;
  configs[3].t0_s = 4.999;  // the last sample only: too few
  configs[4].scale = 2.0;
  configs[4].baseline = 0.5;
  for (size_t i = 0; i < configs.size(); ++i) {
    ScoredWindow w;
    w.config = configs[i];
    w.signal = 2;
    w.reference.column = 1;
    windows.push_back(w);
  }
  ScoredWindow constant;
  constant.config.t0_s = 0.3;
  constant.signal = 2;
  constant.reference.value = -3.0;
  windows.push_back(constant);
  ScoredWindow bad;  // a config error is that window's error
  bad.config.band_fraction = -1;
  bad.signal = 2;
  bad.reference.column = 1;
  windows.push_back(bad);

  std::vector<ScoredStat> stats;
  for (const std::string& name : StatNames()) {
    ScoredStat s;
    s.kind = *StatKindFromName(name);
    s.signal = 4;
    s.reference.column = 3;
    s.t0_s = 0.1;
    stats.push_back(s);
    s.t1_s = 2.0;
    stats.push_back(s);
  }
  ScoredStat lag_const;  // a constant reference has no turning point
  lag_const.kind = StatKind::kReversalLag;
  lag_const.signal = 4;
  lag_const.reference.value = 0.0;
  stats.push_back(lag_const);
  ScoredStat no_ref;  // needs a reference, has none
  no_ref.kind = StatKind::kRmsError;
  no_ref.signal = 4;
  stats.push_back(no_ref);

  TraceScorer scorer(windows, stats, 1000);
  for (const auto& row : tr.Rows()) scorer.Row(row.data());
  EXPECT_TRUE(scorer.spilled_to_disk());
  EXPECT_EQ(FilesIn(dir.path()), 0);
  TraceScorer::Result got = scorer.Finish();

  ASSERT_EQ(got.windows.size(), windows.size());
  for (size_t i = 0; i < windows.size(); ++i) {
    std::vector<double> r = tr.step_ref;
    if (windows[i].reference.value) r.assign(r.size(), -3.0);
    try {
      Metrics want = ComputeMetrics(tr.t, tr.step_y, r, windows[i].config);
      ASSERT_TRUE(got.windows[i].has_value()) << i << got.window_errors[i];
      ExpectSameMetrics(*got.windows[i], want);
    } catch (const std::invalid_argument& e) {
      EXPECT_FALSE(got.windows[i].has_value()) << i;
      EXPECT_EQ(got.window_errors[i], e.what());
    }
  }
  EXPECT_FALSE(got.windows[3]);
  EXPECT_FALSE(got.windows[6]);
  ASSERT_EQ(got.stats.size(), stats.size());
  for (size_t i = 0; i < stats.size(); ++i) {
    std::vector<double> r;
    if (stats[i].reference.column) r = tr.sine_ref;
    if (stats[i].reference.value)
      r.assign(tr.t.size(), *stats[i].reference.value);
    try {
      double want = ComputeStat(stats[i].kind, tr.t, tr.sine_y, r,
                                stats[i].t0_s, stats[i].t1_s);
      ASSERT_TRUE(got.stats[i].has_value()) << i;
      EXPECT_TRUE(Same(*got.stats[i], want)) << i;
    } catch (const std::invalid_argument&) {
      EXPECT_FALSE(got.stats[i].has_value()) << i;
    }
  }
  // The lag is found (about 4 ms) and the two that cannot be are unset.
  const size_t lag = 2 * static_cast<size_t>(StatKind::kReversalLag);
  ASSERT_TRUE(got.stats[lag].has_value());
  EXPECT_NEAR(*got.stats[lag], 0.004, 0.001);
  EXPECT_FALSE(got.stats[stats.size() - 2]);
  EXPECT_FALSE(got.stats[stats.size() - 1]);
}

TEST(TraceScorerTest, RandomTracesEqualTheVectorFunctions) {
  // Random windows and memory sizes over short random traces, also with
  // zero errors (signed zeros) and long flat runs of the reference.
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const size_t n = 2 + rng() % 300;
    std::vector<double> t(n), y(n), r(n);
    double level = 0;
    for (size_t i = 0; i < n; ++i) {
      t[i] = 0.01 * i;
      if (u(rng) < 0.1) level = std::round(4 * u(rng) - 2);
      r[i] = trial % 2 ? level : std::sin(0.3 * i);
      y[i] = u(rng) < 0.2 ? r[i] : r[i] + 0.3 * (u(rng) - 0.5);
    }
    ScoredWindow w;
    w.config.t0_s = u(rng) < 0.5 ? 0.0 : t[rng() % n];
    if (u(rng) < 0.5) w.config.t1_s = w.config.t0_s + 3 * u(rng);
    if (u(rng) < 0.3) w.config.steady_window_s = u(rng);
    w.config.band_fraction = 0.01 + 0.2 * u(rng);
    w.signal = 2;
    w.reference.column = 1;
    std::vector<ScoredStat> stats;
    for (const std::string& name : StatNames()) {
      ScoredStat s;
      s.kind = *StatKindFromName(name);
      s.signal = 2;
      s.reference.column = 1;
      s.t0_s = u(rng) < 0.5 ? 0.0 : t[rng() % n];
      if (u(rng) < 0.5) s.t1_s = s.t0_s + 3 * u(rng);
      stats.push_back(s);
    }
    TraceScorer scorer({w}, stats, 8 + rng() % 4000);
    for (size_t i = 0; i < n; ++i) {
      const double row[3] = {t[i], r[i], y[i]};
      scorer.Row(row);
    }
    TraceScorer::Result got = scorer.Finish();
    try {
      ExpectSameMetrics(*got.windows.at(0), ComputeMetrics(t, y, r, w.config));
    } catch (const std::invalid_argument& e) {
      EXPECT_FALSE(got.windows[0].has_value());
      EXPECT_EQ(got.window_errors[0], e.what());
    } catch (const std::bad_optional_access&) {
      ADD_FAILURE() << "trial " << trial << ": " << got.window_errors[0];
    }
    for (size_t i = 0; i < stats.size(); ++i) {
      try {
        double want =
            ComputeStat(stats[i].kind, t, y, r, stats[i].t0_s, stats[i].t1_s);
        ASSERT_TRUE(got.stats[i].has_value()) << trial << " " << i;
        EXPECT_TRUE(Same(*got.stats[i], want)) << trial << " " << i;
      } catch (const std::invalid_argument&) {
        EXPECT_FALSE(got.stats[i].has_value()) << trial << " " << i;
      }
    }
  }
}

}  // namespace
}  // namespace ortholab
