// Google Benchmark micro-benchmarks of the pieces a whole run is made of:
// a bare mj_step, the run loop on the same model, scoring a trace, reading a
// spec, and the small fixed-size matrix products of the Riccati solver's
// kernels (their GFLOP/s is the attainable peak docs/PERFORMANCE.md compares
// the solver with). The ratio of BM_RunLoop to BM_BareStep (same model, same
// steps) is the run loop's overhead; `ortholab bench loop` reports the same
// ratio for a whole experiment. Run from the repository root (shipped
// experiments).
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <cmath>
#include <string>
#include <vector>

#include "core/paths.h"
#include "experiment/runner.h"
#include "experiment/spec.h"
#include "metrics/metrics.h"
#include "plant/plant.h"

namespace ortholab {
namespace {

// The shipped 1-DoF spring experiment, found from the build or source tree.
const char kSpec[] = "experiments/spring_1dof_impedance.json";

ExperimentSpec LoadSpec(double duration_s) {
  std::string path = ResolveSpecPath(kSpec, ".");
  ExperimentSpec spec = LoadExperiment(path.empty() ? kSpec : path);
  spec.duration_s = duration_s;
  return spec;
}

// mj_step on the experiment's model, 1000 steps per iteration.
void BM_BareStep(benchmark::State& state) {
  ExperimentSpec spec = LoadSpec(1.0);
  ModelPtr model = LoadExperimentModel(spec);
  Plant plant(model.get());
  if (spec.timestep_s) plant.model()->opt.timestep = *spec.timestep_s;
  for (auto _ : state) {
    for (int k = 0; k < 1000; ++k) mj_step(plant.model(), plant.data());
  }
  state.SetItemsProcessed(state.iterations() * 1000);
}
BENCHMARK(BM_BareStep)->Unit(benchmark::kMicrosecond);

// The run loop (controller, observation, metrics, health checks) over the
// steps of 1 s, without keeping the trace.
void BM_RunLoop(benchmark::State& state) {
  ExperimentSpec spec = LoadSpec(1.0);
  ModelPtr model = LoadExperimentModel(spec);
  RunLoopOptions options;
  options.keep_trace = false;
  long steps = 0;
  for (auto _ : state) {
    RunOutput out = RunExperiment(spec, model.get(), options);
    steps += out.steps;
    benchmark::DoNotOptimize(out.metrics);
  }
  state.SetItemsProcessed(steps);
}
BENCHMARK(BM_RunLoop)->Unit(benchmark::kMillisecond);

// ComputeMetrics over n samples of a damped step response.
void BM_ComputeMetrics(benchmark::State& state) {
  const size_t n = static_cast<size_t>(state.range(0));
  std::vector<double> t(n), y(n), r(n, 1.0);
  for (size_t i = 0; i < n; ++i) {
    t[i] = 1e-3 * static_cast<double>(i);
    y[i] = 1.0 - std::exp(-5.0 * t[i]) * std::cos(20.0 * t[i]);
  }
  MetricsConfig config;
  for (auto _ : state) {
    Metrics m = ComputeMetrics(t, y, r, config);
    benchmark::DoNotOptimize(m);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(n));
}
BENCHMARK(BM_ComputeMetrics)->Arg(1000)->Arg(100000);

// Reading and validating a shipped spec (the model is not loaded).
void BM_LoadExperiment(benchmark::State& state) {
  for (auto _ : state) {
    ExperimentSpec spec = LoadSpec(1.0);
    benchmark::DoNotOptimize(spec);
  }
}
BENCHMARK(BM_LoadExperiment)->Unit(benchmark::kMicrosecond);

// C += A B with compile-time sizes (M x K times K x N), as the Riccati
// kernels multiply (coefficient-based lazy products). 64 independent
// products per iteration keep the data in L1 while hiding the latency of
// one chain; the FLOPS counter is 2 M K N per product.
template <int M, int K, int N>
void BM_FixedGemm(benchmark::State& state) {
  constexpr int kBatch = 64;
  std::vector<Eigen::Matrix<double, M, K>> a(kBatch);
  std::vector<Eigen::Matrix<double, K, N>> b(kBatch);
  std::vector<Eigen::Matrix<double, M, N>> c(kBatch);
  for (int i = 0; i < kBatch; ++i) {
    a[i].setRandom();
    b[i].setRandom();
    c[i].setZero();
  }
  for (auto _ : state) {
    for (int i = 0; i < kBatch; ++i) c[i].noalias() += a[i].lazyProduct(b[i]);
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  state.counters["FLOPS"] = benchmark::Counter(
      2.0 * M * K * N * kBatch * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}
// The 7-joint kernel's shapes (nx = 21, kept inputs 7, A block 14) and the
// 2-joint one's (6, 2, 4).
BENCHMARK_TEMPLATE(BM_FixedGemm, 7, 21, 21);
BENCHMARK_TEMPLATE(BM_FixedGemm, 14, 14, 14);
BENCHMARK_TEMPLATE(BM_FixedGemm, 21, 7, 21);
BENCHMARK_TEMPLATE(BM_FixedGemm, 2, 6, 6);
BENCHMARK_TEMPLATE(BM_FixedGemm, 4, 4, 4);
BENCHMARK_TEMPLATE(BM_FixedGemm, 6, 2, 6);
// A larger square product: the best this build reaches on small matrices.
BENCHMARK_TEMPLATE(BM_FixedGemm, 32, 32, 32);

}  // namespace
}  // namespace ortholab

BENCHMARK_MAIN();
