// `ortholab bench mpc`: the MPC's QP solves on QPs captured from its closed
// loop (ours and ALGLIB's on the same QPs), for paper B's problem (2 joints)
// and for all 7 joints, and the closed loop's real-time factor.
// `ortholab bench lin`: the Stirling linearisation's time per call, central
// (paper) and forward scheme side by side, on states of the same loops.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "app/commands.h"
#include "controllers/mpc.h"
#include "controllers/registry.h"
#include "core/error.h"
#include "core/files.h"
#include "experiment/observation.h"
#include "experiment/runner.h"
#include "model/linearize.h"
#include "qp/kernel_isa.h"
#include "qp/qp_solver.h"
#include "qp/riccati_ipm.h"
#include "report/result.h"

namespace ortholab {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The q-quantile (0 <= q <= 1) by the nearest rank: the smallest value with
// at least q of the values at or below it.
double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t rank = static_cast<size_t>(std::ceil(q * v.size()));
  return v[std::min(v.size() - 1, rank > 0 ? rank - 1 : 0)];
}

// Median, p99 and max of solve times, and how many exceed the control
// period (a real controller's budget per step).
Json TimeStats(const std::vector<double>& us, double period_s) {
  const double period_us = 1e6 * period_s;
  const long over = std::count_if(us.begin(), us.end(),
                                  [&](double t) { return t > period_us; });
  return {
      {"median_us", Median(us)},
      {"p99_us", Quantile(us, 0.99)},
      {"max_us", us.empty() ? 0.0 : *std::max_element(us.begin(), us.end())},
      {"period_us", period_us},
      {"steps_over_period", over}};
}

// Runs the experiment's MPC in a plain loop (no logging) for `steps` steps
// and keeps a copy of every QP it solved.
std::vector<OcpQp> CaptureQps(const ExperimentSpec& spec, const mjModel* base,
                              int steps) {
  if (spec.controller.type != "mpc") {
    throw InputError(
        spec.file, "controller.type",
        "bench mpc needs an mpc controller, got " + spec.controller.type);
  }
  Plant plant(base);
  mjModel* m = plant.model();
  mjData* d = plant.data();
  mj_resetData(m, d);
  for (size_t i = 0; i < spec.environment.initial.size(); ++i) {
    BoundSetting(spec.environment.initial[i], m, d, spec.file,
                 "environment.initial." + std::to_string(i))
        .Apply();
  }
  mj_forward(m, d);
  ControllerContext context;
  context.period_s = m->opt.timestep;
  std::unique_ptr<Controller> c =
      MakeController(spec.controller, context, spec.file, "controller");
  auto* mpc = dynamic_cast<MpcController*>(c.get());
  ORTHOLAB_CHECK(mpc != nullptr, "mpc controller expected");
  // Sensors without noise, plus any joint channel (qpos.J) the MPC binds.
  Observer observer(SensorsSpec{}, plant, spec.file);
  BindControllerChannels(ControllerSpecToJson(spec.controller), &plant);
  ResetController(*c, plant, spec.file);
  const std::vector<ReferenceChannel> refs = RunReferences(spec, *c, m);
  std::vector<double> ref(c->reference_size()), ctrl(m->nu, 0.0),
      obs(observer.size());
  std::vector<OcpQp> qps;
  qps.reserve(steps);
  observer.SampleJoints(d);
  for (int k = 0; k < steps; ++k) {
    const double t_s = k * m->opt.timestep;
    observer.Observe(m, d, obs.data());
    mj_step1(m, d);
    observer.SampleJoints(d);
    for (size_t i = 0; i < ref.size(); ++i) ref[i] = refs[i].At(t_s);
    Observation o{t_s, obs.data(), observer.size(), m, d};
    c->Compute(o, ref, k == 0 ? 0.0 : m->opt.timestep, ctrl.data());
    qps.push_back(mpc->last_qp());
    for (int i = 0; i < m->nu; ++i) d->ctrl[i] = ctrl[i];
    FinishStep(m, d);
  }
  return qps;
}

// Flops of the Riccati solver's dense kernels for the reduced dimensions
// it found (nx states, nu kept inputs, an nr x nc block of A, B's identity
// rows skipped or not), per stage: of a factored stage, of a backward and
// a forward vector pass, of the step of pi. Counted from the kernels of
// riccati_factor.cc, 2 per multiply-add, triangles as such; row-wise work
// (barrier weights, gradient, row steps) is O(rows) and left out.
struct RiccatiFlops {
  double stage, backward, forward, pi;
};

RiccatiFlops RiccatiStageFlops(int nx, int nu, int nr, int nc,
                               bool identity_rows) {
  const double btp =
      identity_rows ? 2.0 * nu * nr * nx + nu * nx : 2.0 * nu * nx * nx;
  const double rb =
      identity_rows ? 2.0 * nu * nu * nr + nu * nu : 2.0 * nu * nu * nx;
  RiccatiFlops f;
  f.stage = 2.0 * nx * nx            // P rdyn
            + btp + rb               // B'P, B'PB
            + 2.0 * nc * nr * nu     // A'PB
            + 2.0 * nr * nr * nc     // P A
            + nc * (nc + 1.0) * nr   // A'PA, lower
            + nu * nu * nu / 3.0     // Cholesky
            + nx * nu * nu           // S' L^-T
            + nx * (nx + 1.0) * nu;  // P update, lower
  f.backward = 4.0 * nx * nu + nu * nu + 2.0 * nr * nc;
  f.forward = 4.0 * nx * nu + nu * nu + 2.0 * nr * nc;
  f.pi = 2.0 * nx * nx;
  return f;
}

// The dense work one solve did, from the solver's counters before and
// after it (RiccatiIpmSolver::Structure), in flops.
double SolveFlops(const RiccatiFlops& f, int N,
                  const RiccatiIpmSolver::Structure& before,
                  const RiccatiIpmSolver::Structure& after) {
  return f.stage *
             (after.factored_stages_total - before.factored_stages_total) +
         f.backward *
             (after.backward_stages_total - before.backward_stages_total) +
         f.forward *
             (after.forward_stages_total - before.forward_stages_total) +
         N * f.pi * (after.pi_passes_total - before.pi_passes_total);
}

Json BenchProblem(const std::string& label, const std::string& file,
                  const BenchMpcOptions& o) {
  ExperimentSpec spec = LoadExperiment(file);
  ModelPtr model = LoadExperimentModel(spec);
  std::vector<OcpQp> qps = CaptureQps(spec, model.get(), o.steps);
  const OcpQp& shape = qps.front();
  const double period_s = model->opt.timestep;  // the control period

  // Ours: the sequence in closed-loop order (warm starts chain as they do
  // in the controller), repeated; each QP's best time counts.
  QpSolverOptions opts;
  opts.max_iterations =
      spec.controller.ConfigJson().value("qp_max_iterations", 50);
  opts.tolerance = spec.controller.ConfigJson().value("qp_tolerance", 1e-8);
  opts.polish =
      spec.controller.ConfigJson().value("qp_polish", MpcConfig{}.qp_polish);
  // The dense kernels' flops per stage for the dimensions the solver
  // reduces this problem to.
  RiccatiFlops flop_model{};
  {
    std::unique_ptr<QpSolver> solver = MakeQpSolver("riccati", opts);
    OcpQpSolution s;
    solver->SolveInto(qps.front(), &s);
    const auto* ric = dynamic_cast<const RiccatiIpmSolver*>(solver.get());
    if (ric != nullptr) {
      const RiccatiIpmSolver::Structure& st = ric->last_structure();
      const int nu = shape.nu + shape.ns() - st.eliminated_inputs;
      flop_model = RiccatiStageFlops(shape.nx, nu, st.a_rows, st.a_cols,
                                     st.identity_b_rows > 0);
    }
  }
  // Best time per QP and the first repeat's answers and iterations.
  struct Timed {
    std::vector<double> best_us;
    std::vector<OcpQpSolution> sol;
    std::vector<int> iterations;
    // The polish's and finish's active-set rounds and factored stages.
    std::vector<double> rounds, stages;
    // The dense kernels' flops of each solve (SolveFlops).
    std::vector<double> flops;
    // Of the rounds, the local ones (RiccatiIpmSolver::set_local_rounds).
    std::vector<double> local_rounds;
    // Sides held along growing runs (RiccatiIpmSolver::set_extend_runs).
    std::vector<double> extended;
  };
  // in_place: each QP copied into one working OcpQp just before its
  // (timed) solve, so that its data is as warm as the controller's, which
  // writes its QP in place every step; otherwise each of the separate
  // copies (up to 1 MB each) comes from memory.
  auto time_solves = [&](const QpSolverOptions& so, bool in_place,
                         KernelIsa isa = ActiveKernelIsa()) {
    Timed t{std::vector<double>(qps.size(), 1e300),
            std::vector<OcpQpSolution>(qps.size()),
            std::vector<int>(qps.size(), 0),
            std::vector<double>(qps.size(), 0.0),
            std::vector<double>(qps.size(), 0.0),
            std::vector<double>(qps.size(), 0.0),
            std::vector<double>(qps.size(), 0.0),
            std::vector<double>(qps.size(), 0.0)};
    OcpQpSolution s;
    OcpQp work = qps.front();
    for (int r = 0; r < o.repeats; ++r) {
      std::unique_ptr<QpSolver> solver = MakeQpSolver("riccati", so);
      auto* ric = dynamic_cast<RiccatiIpmSolver*>(solver.get());
      if (ric != nullptr) ric->set_kernel_isa(isa);
      for (size_t i = 0; i < qps.size(); ++i) {
        if (in_place) work = qps[i];
        const OcpQp& qp = in_place ? work : qps[i];
        RiccatiIpmSolver::Structure before;
        if (ric != nullptr) before = ric->last_structure();
        // Into one solution, as the controller solves.
        auto t0 = Clock::now();
        solver->SolveInto(qp, &s);
        auto t1 = Clock::now();
        t.best_us[i] = std::min(t.best_us[i], 1e6 * Seconds(t0, t1));
        if (r == 0) {
          t.iterations[i] = s.iterations;
          t.sol[i] = s;
          if (ric != nullptr) {
            const RiccatiIpmSolver::Structure& after = ric->last_structure();
            t.rounds[i] = after.polish_rounds;
            t.stages[i] = after.polish_factored_stages;
            t.local_rounds[i] = after.polish_local_rounds;
            t.extended[i] = after.polish_extended_sides;
            t.flops[i] = SolveFlops(flop_model, qp.N, before, after);
          }
        }
      }
    }
    return t;
  };
  auto mean_iterations = [](const std::vector<int>& it) {
    double sum = 0.0;
    for (int v : it) sum += v;
    return sum / std::max<size_t>(1, it.size());
  };
  Timed timed = time_solves(opts, false);
  const std::vector<double>& best_us = timed.best_us;
  const std::vector<OcpQpSolution>& ours = timed.sol;
  const std::vector<int>& iterations = timed.iterations;
  int solved = 0, iters_max = 0;
  for (size_t i = 0; i < qps.size(); ++i) {
    solved += ours[i].status == QpStatus::kSolved;
    iters_max = std::max(iters_max, iterations[i]);
  }
  const double iters_mean = mean_iterations(iterations);
  // With the polish on: the same QPs without it (the warm starts are the
  // same, so the difference is the polish's own cost).
  Json unpolished = nullptr;
  if (opts.polish) {
    QpSolverOptions plain = opts;
    plain.polish = false;
    const Timed t = time_solves(plain, false);
    unpolished = {{"median_us", Median(t.best_us)},
                  {"mean_iterations", mean_iterations(t.iterations)}};
  }
  // The same sequence as the controller solves it (in place).
  const Timed in_place = time_solves(opts, true);
  const std::vector<double>& in_place_us = in_place.best_us;
  int finished = 0;
  for (const int it : in_place.iterations) finished += it == 0;
  // The polish's and finish's rounds per QP, and the factorisations they
  // cost (factored stages over the N + 1 of a full sweep).
  auto mean = [](const std::vector<double>& v) {
    double sum = 0.0;
    for (double x : v) sum += x;
    return sum / std::max<size_t>(1, v.size());
  };
  std::vector<double> polish_factorisations(qps.size());
  for (size_t i = 0; i < qps.size(); ++i) {
    polish_factorisations[i] = in_place.stages[i] / (shape.N + 1);
  }
  const Json polish_rounds = {
      {"mean", mean(in_place.rounds)},
      {"median", Median(in_place.rounds)},
      {"p99", Quantile(in_place.rounds, 0.99)},
      {"max",
       *std::max_element(in_place.rounds.begin(), in_place.rounds.end())},
      {"mean_local", mean(in_place.local_rounds)},
      {"max_local", *std::max_element(in_place.local_rounds.begin(),
                                      in_place.local_rounds.end())},
      {"extended_sides", std::accumulate(in_place.extended.begin(),
                                         in_place.extended.end(), 0.0)},
      {"mean_factorisations", mean(polish_factorisations)},
      {"p99_factorisations", Quantile(polish_factorisations, 0.99)}};
  // The kernels' rate on the QPs: their flops (SolveFlops) over the solve
  // times (best of the repeats), in total and as the slope of the least
  // squares fit time = setup + flops / rate over the QPs (the setup, row
  // passes and checks are in the intercept as far as they do not grow
  // with the factorisations).
  auto flop_rate = [&](const Timed& t) {
    double sf = 0, st = 0, sff = 0, sft = 0;
    const double n_qps = static_cast<double>(qps.size());
    for (size_t i = 0; i < qps.size(); ++i) {
      const double f = 1e-3 * t.flops[i];  // kflop
      sf += f;
      st += t.best_us[i];
      sff += f * f;
      sft += f * t.best_us[i];
    }
    const double var = sff - sf * sf / n_qps;
    const double us_per_kflop = var > 0 ? (sft - sf * st / n_qps) / var : 0.0;
    return Json{
        {"mean_kflop", sf / n_qps},
        {"full_sweep_kflop", 1e-3 * flop_model.stage * shape.N},
        {"gflops_per_s", st > 0 ? sf / st : 0.0},  // kflop / us
        {"fit_setup_us", (st - us_per_kflop * sf) / n_qps},
        {"fit_gflops_per_s", us_per_kflop > 0 ? 1.0 / us_per_kflop : 0.0}};
  };
  // The factorisation alone on a path: full sweeps on the barrier weights
  // of the last QP's solve (the best of batches), against a sweep's flops;
  // the kernels' own rate, without the solve's other passes.
  auto sweep_rate = [&](KernelIsa isa) {
    std::unique_ptr<QpSolver> solver = MakeQpSolver("riccati", opts);
    auto* ric = dynamic_cast<RiccatiIpmSolver*>(solver.get());
    if (ric == nullptr) return Json(nullptr);
    ric->set_kernel_isa(isa);
    OcpQpSolution s;
    solver->SolveInto(qps.back(), &s);
    constexpr int kBatch = 20, kBatches = 10;
    double best_us = 1e300;
    for (int b = 0; b < kBatches; ++b) {
      const auto t0 = Clock::now();
      for (int i = 0; i < kBatch; ++i) {
        if (!ric->FactorLastSolve()) return Json(nullptr);
      }
      best_us = std::min(best_us, 1e6 * Seconds(t0, Clock::now()) / kBatch);
    }
    const double kflop = 1e-3 * flop_model.stage * shape.N;
    return Json{
        {"us", best_us}, {"kflop", kflop}, {"gflops_per_s", kflop / best_us}};
  };
  // Each kernel path this CPU runs, in place (kernel_isa.h); the path the
  // closed loop took is the one the figures above use.
  Json paths = Json::object();
  for (KernelIsa isa : {KernelIsa::kPortable, KernelIsa::kAvx2Fma}) {
    if (isa == KernelIsa::kAvx2Fma && !CpuHasAvx2Fma()) continue;
    const Timed t = time_solves(opts, true, isa);
    Json j = TimeStats(t.best_us, period_s);
    j["mean_iterations"] = mean_iterations(t.iterations);
    j["flops"] = flop_rate(t);
    j["sweep"] = sweep_rate(isa);
    paths[KernelIsaName(isa)] = j;
  }
  // Accuracy of what the MPC applies: the first torque increment against
  // cold solves to a 1000x and a 1e5x tighter tolerance. The cost is flat
  // along some input directions (torque weight 0.02 against state weights
  // 1e8), so a solve that passes its tolerance can still apply a different
  // torque; the 1000x one is itself 0.02 N m from the optimum (the 1e5x
  // one and the polished 1000x one agree).
  const int joints = shape.nx / 3;
  auto first_dtau_error = [&](double factor) {
    QpSolverOptions ref_opts = opts;
    ref_opts.tolerance =
        factor * spec.controller.ConfigJson().value("qp_tolerance", 1e-8);
    ref_opts.polish = false;
    ref_opts.max_iterations = 200;
    ref_opts.warm_start = false;
    std::unique_ptr<QpSolver> ref_solver = MakeQpSolver("riccati", ref_opts);
    double max_err = 0, sum_err = 0;
    int ref_solved = 0;
    for (size_t i = 0; i < qps.size(); ++i) {
      OcpQpSolution s = ref_solver->Solve(qps[i]);
      if (s.status != QpStatus::kSolved || ours[i].u.empty()) continue;
      ++ref_solved;
      const double e = (s.u[0].head(joints) - ours[i].u[0].head(joints))
                           .lpNorm<Eigen::Infinity>();
      max_err = std::max(max_err, e);
      sum_err += e;
    }
    return Json{{"tolerance", ref_opts.tolerance},
                {"solved", ref_solved},
                {"mean_abs_error_Nm", sum_err / std::max(1, ref_solved)},
                {"max_abs_error_Nm", max_err}};
  };
  // ALGLIB on an evenly spaced subset of the same QPs.
  const int n_ref = std::min<int>(o.alglib_samples, qps.size());
  std::vector<double> alglib_us;
  double max_rel_obj = 0, max_du = 0;
  int alglib_solved = 0;
  std::unique_ptr<QpSolver> alglib = MakeQpSolver("alglib", opts);
  for (int j = 0; j < n_ref; ++j) {
    size_t i = (qps.size() * j) / n_ref;
    auto t0 = Clock::now();
    OcpQpSolution s = alglib->Solve(qps[i]);
    alglib_us.push_back(1e6 * Seconds(t0, Clock::now()));
    if (s.status != QpStatus::kSolved) continue;
    ++alglib_solved;
    double scale = std::max(1.0, std::fabs(s.objective));
    max_rel_obj = std::max(max_rel_obj,
                           std::fabs(s.objective - ours[i].objective) / scale);
    max_du =
        std::max(max_du, (s.u[0] - ours[i].u[0]).lpNorm<Eigen::Infinity>());
  }
  // Each QP in closed-loop order (what sets the tails): its best time
  // (us, as median_us counts it), in place, and what its solve did.
  Json per_qp = nullptr;
  if (o.per_qp) {
    per_qp = Json::array();
    for (size_t i = 0; i < qps.size(); ++i) {
      per_qp.push_back({{"us", best_us[i]},
                        {"in_place_us", in_place_us[i]},
                        {"iterations", in_place.iterations[i]},
                        {"rounds", in_place.rounds[i]},
                        {"local_rounds", in_place.local_rounds[i]},
                        {"extended_sides", in_place.extended[i]},
                        {"factored_stages", in_place.stages[i]}});
    }
  }
  return {
      {"problem", label},
      {"experiment", file},
      {"joints", shape.nx / 3},
      {"horizon", shape.N},
      {"nx", shape.nx},
      {"nu", shape.nu},
      {"ng", shape.ng},
      {"qps", qps.size()},
      {"riccati_ipm",
       {{"median_us", Median(best_us)},
        {"p99_us", Quantile(best_us, 0.99)},
        {"max_us", *std::max_element(best_us.begin(), best_us.end())},
        {"solved", solved},
        {"in_place", TimeStats(in_place_us, period_s)},
        {"mean_iterations", iters_mean},
        {"active_set_finishes", finished},
        {"polish_rounds", polish_rounds},
        {"max_iterations", iters_max},
        {"kernel_isa", KernelIsaName(ActiveKernelIsa())},
        {"flops", flop_rate(timed)},
        {"kernel_paths", paths},
        {"first_dtau_vs_tight_solve", first_dtau_error(1e-3)},
        {"first_dtau_vs_tighter_solve", first_dtau_error(1e-5)},
        {"without_polish", unpolished},
        {"per_qp", per_qp}}},
      {"alglib",
       {{"samples", n_ref},
        {"solved", alglib_solved},
        {"median_us", Median(alglib_us)},
        {"max_us", alglib_us.empty()
                       ? 0.0
                       : *std::max_element(alglib_us.begin(), alglib_us.end())},
        {"max_objective_rel_diff", max_rel_obj},
        {"max_first_input_diff", max_du}}},
      {"speedup_median", Median(alglib_us) / std::max(1e-9, Median(best_us))}};
}

// The closed loop as `ortholab run` runs it (logging, health checks).
Json ClosedLoop(const std::string& file, const BenchMpcOptions& o) {
  ExperimentSpec spec = LoadExperiment(file);
  if (o.closed_loop_duration_s > 0) spec.duration_s = o.closed_loop_duration_s;
  ModelPtr model = LoadExperimentModel(spec);
  RunOutput out = RunExperiment(spec, model.get());
  if (out.status != RunStatus::kOk) {
    throw InputError(spec.file, "",
                     std::string("closed-loop run ended ") +
                         RunStatusName(out.status) + ": " + out.message);
  }
  return {
      {"experiment", spec.name},
      {"steps", out.steps},
      {"sim_time_s", out.steps * model->opt.timestep},
      {"wall_time_s", out.wall_time_s},
      {"realtime_factor", out.steps * model->opt.timestep / out.wall_time_s}};
}

}  // namespace

int CommandBenchMpc(const BenchMpcOptions& o) {
  if (o.steps < 1) throw InputError("--steps", "", "expected an integer >= 1");
  if (o.repeats < 1)
    throw InputError("--repeats", "", "expected an integer >= 1");
  if (o.alglib_samples < 0)
    throw InputError("--alglib-samples", "", "expected an integer >= 0");
  Json problems = Json::array();
  problems.push_back(BenchProblem("paper (2 joints)", o.experiment, o));
  problems.back()["closed_loop"] = ClosedLoop(o.experiment, o);
  if (!o.experiment_all.empty()) {
    problems.push_back(BenchProblem("all 7 joints", o.experiment_all, o));
    problems.back()["closed_loop"] = ClosedLoop(o.experiment_all, o);
  }
  Json j = {{"problems", problems}, {"versions", VersionsJson()}};
  std::printf("%s", DumpJson(j).c_str());
  return kExitOk;
}

namespace {

// Copies of the run's data every `stride` steps of the experiment's closed
// loop (as `run` runs it, over `duration_s` simulated seconds).
std::vector<DataPtr> CaptureStates(const ExperimentSpec& spec,
                                   const mjModel* base, double duration_s,
                                   int samples, ModelPtr* run_model) {
  ExperimentSpec s = spec;
  s.duration_s = duration_s;
  const long steps = std::lround(duration_s / base->opt.timestep);
  const long stride = std::max<long>(1, steps / samples);
  std::vector<DataPtr> states;
  RunLoopOptions options;
  options.keep_trace = false;
  options.on_step = [&](const mjModel* m, mjData* d, long step, const auto&,
                        const double*, bool failed) {
    if (failed || step % stride != 0 ||
        static_cast<int>(states.size()) >= samples)
      return;
    if (!*run_model) run_model->reset(mj_copyModel(nullptr, m));
    states.emplace_back(mj_makeData(m));
    mj_copyData(states.back().get(), m, d);
  };
  RunOutput out = RunExperiment(s, base, options);
  if (out.status != RunStatus::kOk) {
    throw InputError(spec.file, "",
                     std::string("capture run ended ") +
                         RunStatusName(out.status) + ": " + out.message);
  }
  return states;
}

Json BenchLinearization(const std::string& file, const BenchLinOptions& o) {
  ExperimentSpec spec = LoadExperiment(file);
  if (spec.controller.type != "mpc") {
    throw InputError(
        spec.file, "controller.type",
        "bench lin needs an mpc controller, got " + spec.controller.type);
  }
  ModelPtr model = LoadExperimentModel(spec);
  ModelPtr run_model;
  std::vector<DataPtr> states =
      CaptureStates(spec, model.get(), o.duration_s, o.samples, &run_model);
  ORTHOLAB_CHECK(!states.empty() && run_model, "no state captured");
  const mjModel* m = run_model.get();
  std::vector<int> joints, actuators;
  const Json c = spec.controller.ConfigJson();
  for (const auto& name : c.at("joints")) {
    joints.push_back(
        mj_name2id(m, mjOBJ_JOINT, name.get<std::string>().c_str()));
  }
  for (const auto& name : c.at("actuators")) {
    actuators.push_back(
        mj_name2id(m, mjOBJ_ACTUATOR, name.get<std::string>().c_str()));
  }
  const int site = mj_name2id(m, mjOBJ_SITE, "ee");
  const std::vector<int> axes =
      site >= 0 ? std::vector<int>{0, 1} : std::vector<int>{};
  const double k_s = c.value("k_s", 1e-6);
  Json schemes = Json::object();
  std::vector<LinearModel> central;
  double central_median_us = 0;
  for (const std::string& name : DifferenceSchemeNames()) {
    StirlingConfig config{k_s};
    ORTHOLAB_CHECK(ParseDifferenceScheme(name, &config.scheme), "scheme");
    StirlingLinearizer lin(m, joints, actuators, site, axes, config);
    std::vector<double> best_us(states.size(), 1e300);
    double max_dA = 0, max_dB = 0, max_A = 0, max_B = 0;
    for (size_t i = 0; i < states.size(); ++i) {
      Eigen::VectorXd tau(actuators.size());
      for (size_t k = 0; k < actuators.size(); ++k)
        tau(k) = states[i]->ctrl[actuators[k]];
      for (int r = 0; r < o.repeats; ++r) {
        auto t0 = Clock::now();
        lin.Linearize(states[i].get(), tau);
        best_us[i] = std::min(best_us[i], 1e6 * Seconds(t0, Clock::now()));
      }
      const LinearModel& lm = lin.Linearize(states[i].get(), tau);
      if (name == "central") {
        central.push_back(lm);
        continue;
      }
      max_dA = std::max(max_dA, (lm.A - central[i].A).cwiseAbs().maxCoeff());
      max_dB = std::max(max_dB, (lm.B - central[i].B).cwiseAbs().maxCoeff());
      max_A = std::max(max_A, central[i].A.cwiseAbs().maxCoeff());
      max_B = std::max(max_B, central[i].B.cwiseAbs().maxCoeff());
    }
    const double median_us = Median(best_us);
    Json j = {{"median_us", median_us},
              {"max_us", *std::max_element(best_us.begin(), best_us.end())}};
    if (name == "central") {
      central_median_us = median_us;
    } else {
      j["speedup_vs_central"] = central_median_us / std::max(1e-9, median_us);
      j["max_abs_diff_A_vs_central"] = max_dA;
      j["max_abs_diff_B_vs_central"] = max_dB;
      j["max_abs_A"] = max_A;
      j["max_abs_B"] = max_B;
    }
    schemes[name] = j;
  }
  return {{"experiment", file},
          {"joints", joints.size()},
          {"states", states.size()},
          {"repeats", o.repeats},
          {"k_s", k_s},
          {"schemes", schemes}};
}

}  // namespace

int CommandBenchLin(const BenchLinOptions& o) {
  if (o.samples < 1)
    throw InputError("--samples", "", "expected an integer >= 1");
  if (o.repeats < 1)
    throw InputError("--repeats", "", "expected an integer >= 1");
  if (!(o.duration_s > 0))
    throw InputError("--duration", "", "expected a number > 0");
  Json problems = Json::array();
  problems.push_back(BenchLinearization(o.experiment, o));
  if (!o.experiment_all.empty())
    problems.push_back(BenchLinearization(o.experiment_all, o));
  Json j = {{"problems", problems}, {"versions", VersionsJson()}};
  std::printf("%s", DumpJson(j).c_str());
  return kExitOk;
}

}  // namespace ortholab
