// RiccatiIpmSolver's driver: options, the infeasible / NaN contract, cold
// and warm starts over closed-loop sequences of MPC-shaped QPs (timings are
// printed, never asserted) and state reused between solves. The
// allocations of a warm solve: alloc_test.cc.
#include "qp/riccati_ipm.h"

#include <gtest/gtest.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "mpc_shaped_qp.h"
#include "qp/riccati_kernels.h"
#include "riccati_test_util.h"

namespace ortholab {
namespace {

TEST(RiccatiIpmTest, RejectsBadOptions) {
  QpSolverOptions o;
  o.max_iterations = 0;
  EXPECT_THROW(RiccatiIpmSolver{o}, std::invalid_argument);
  o = QpSolverOptions();
  o.tolerance = -1.0;
  EXPECT_THROW(RiccatiIpmSolver{o}, std::invalid_argument);
  EXPECT_EQ(RiccatiIpmSolver().name(), "riccati_ipm");
}

TEST(RiccatiIpmTest, RejectsBadTuning) {
  IpmOptions ipm;
  ipm.step_to_boundary = 1.5;
  try {
    RiccatiIpmSolver solver({}, ipm);
    FAIL() << "accepted step_to_boundary = 1.5";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("IpmOptions.step_to_boundary"),
              std::string::npos)
        << e.what();
  }
  ipm = IpmOptions();
  ipm.close_max_iterations = 0;
  EXPECT_THROW(RiccatiIpmSolver({}, ipm), std::invalid_argument);
  ipm = IpmOptions();
  ipm.slack_floor = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(RiccatiIpmSolver({}, ipm), std::invalid_argument);
  EXPECT_NO_THROW(RiccatiIpmSolver({}, IpmOptions::Preset(IpmMode::kRobust)));
}

TEST(RiccatiIpmTest, InfeasibleBoundsReported) {
  RiccatiIpmSolver solver;
  // Unreachable terminal state: x' = x + u, |u| <= 1, x_N >= N + 10.
  OcpQp qp;
  qp.Resize(5, 1, 1, 0);
  for (int k = 0; k < 5; ++k) {
    qp.A[k](0, 0) = 1.0;
    qp.B[k](0, 0) = 1.0;
    qp.R[k](0, 0) = 1.0;
    qp.lbu[k](0) = -1.0;
    qp.ubu[k](0) = 1.0;
  }
  qp.Q[5](0, 0) = 1.0;
  qp.lbx[5](0) = 15.0;
  OcpQpSolution sol = solver.Solve(qp);
  EXPECT_EQ(sol.status, QpStatus::kInfeasible) << QpStatusName(sol.status);

  // Box against a general row: u in [0, 1] but 2 u >= 3.
  OcpQp g;
  g.Resize(2, 1, 1, 1);
  for (int k = 0; k < 2; ++k) {
    g.A[k](0, 0) = 1.0;
    g.B[k](0, 0) = 1.0;
    g.R[k](0, 0) = 1.0;
    g.lbu[k](0) = 0.0;
    g.ubu[k](0) = 1.0;
  }
  g.Q[2](0, 0) = 1.0;
  g.D[1](0, 0) = 2.0;
  g.lg[1](0) = 3.0;
  sol = solver.Solve(g);
  EXPECT_EQ(sol.status, QpStatus::kInfeasible) << QpStatusName(sol.status);

  // lb > ub (an unvalidated problem).
  OcpQp c = g;
  c.lg[1](0) = -kInf;
  c.lbu[0](0) = 2.0;
  sol = solver.Solve(c);
  EXPECT_EQ(sol.status, QpStatus::kInfeasible);

  // MPC-shaped: the end effector must jump far away within 2 ms.
  OcpQp mpc = MakeMpcShapedQp(2, 50, 5);
  for (int k = 2; k <= mpc.N; ++k) mpc.ug[k].tail(2).array() -= 2.0;
  sol = solver.Solve(mpc);
  EXPECT_EQ(sol.status, QpStatus::kInfeasible) << QpStatusName(sol.status);
  EXPECT_LE(sol.iterations, QpSolverOptions().max_iterations);
}

TEST(RiccatiIpmTest, NanInputIsNumericalError) {
  RiccatiIpmSolver solver;
  OcpQp qp = MakeMpcShapedQp(2, 10, 3);
  qp.Q[4](0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver.Solve(qp).status, QpStatus::kNumericalError);
  OcpQp q2 = MakeMpcShapedQp(2, 10, 3);
  q2.x0(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver.Solve(q2).status, QpStatus::kNumericalError);
  OcpQp q3 = MakeMpcShapedQp(2, 10, 3);
  q3.lbu[2](0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver.Solve(q3).status, QpStatus::kNumericalError);
  // The solver still works afterwards.
  EXPECT_EQ(solver.Solve(MakeMpcShapedQp(2, 10, 3)).status, QpStatus::kSolved);
}

double ThreadCpuUs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct LoopStats {
  std::vector<double> solve_us;
  std::vector<double> iterations;
  int solved = 0;
};

// Closed-loop MPC: solve, apply u_0 to the plant, move the reference by a
// stage, repeat. Cold and warm solvers run side by side on the same states.
LoopStats RunClosedLoop(int m, int steps, uint64_t seed, bool warm,
                        double* max_x_diff_vs_cold = nullptr,
                        double* max_obj_rel_diff = nullptr,
                        bool close_warm_start = true) {
  MpcShapedQpGenerator gen(m, 50, seed);
  QpSolverOptions o;
  o.warm_start = warm;
  o.close_warm_start = close_warm_start;
  RiccatiIpmSolver solver(o), cold([&] {
    QpSolverOptions c = o;
    c.warm_start = false;
    return c;
  }());
  LoopStats st;
  Eigen::VectorXd x = gen.initial_state();
  for (int s = 0; s < steps; ++s) {
    const OcpQp qp = gen.Make(s, x);
    // Thread CPU time: the test machine is shared, wall time is not ours.
    const double t0 = ThreadCpuUs();
    const OcpQpSolution sol = solver.Solve(qp);
    st.solve_us.push_back(ThreadCpuUs() - t0);
    st.iterations.push_back(sol.iterations);
    if (sol.status == QpStatus::kSolved) ++st.solved;
    if (max_x_diff_vs_cold != nullptr && s % 5 == 0) {
      const OcpQpSolution ref = cold.Solve(qp);
      *max_x_diff_vs_cold = std::max(
          *max_x_diff_vs_cold, (sol.u[0] - ref.u[0]).cwiseAbs().maxCoeff());
      *max_obj_rel_diff =
          std::max(*max_obj_rel_diff, std::abs(sol.objective - ref.objective) /
                                          std::abs(ref.objective));
    }
    x = gen.Step(x, sol.u[0]);
  }
  return st;
}

void Print(const char* label, int m, const LoopStats& st) {
  std::cout << label << " m=" << m << " solved " << st.solved << "/"
            << st.solve_us.size() << " median " << Median(st.solve_us)
            << " us, max "
            << *std::max_element(st.solve_us.begin(), st.solve_us.end())
            << " us, iterations median " << Median(st.iterations) << " max "
            << *std::max_element(st.iterations.begin(), st.iterations.end())
            << "\n";
}

TEST(RiccatiIpmTest, WarmStartOnShiftedProblemConverges) {
  for (int m : {2, 7}) {
    double du0 = 0.0, dobj = 0.0;
    const LoopStats warm = RunClosedLoop(m, 40, 31, true, &du0, &dobj);
    const LoopStats cold = RunClosedLoop(m, 40, 31, false);
    Print("warm", m, warm);
    Print("cold", m, cold);
    std::cout << "warm vs cold: max |du_0| " << du0 << " Nm, max objective "
              << "rel. diff " << dobj << "\n";
    EXPECT_EQ(warm.solved, 40);
    EXPECT_EQ(cold.solved, 40);
    // Both stop at the same optimum up to the tolerance: at mu = 1e-8
    // (objective scaled by 1/1.8e8) the barrier moves dtau_0, whose
    // curvature is ~5e-7 scaled, by up to ~1e-8 / 5e-7 = 0.02 Nm, and the
    // objective (~2e7) by ~n_bounds * mu / sigma ~ 1e-7 relative.
    EXPECT_LE(du0, 0.05);
    EXPECT_LE(dobj, 1e-6);
    double sw = 0, sc = 0;
    for (double v : warm.iterations) sw += v;
    for (double v : cold.iterations) sc += v;
    // Iteration counts are deterministic (not timings): warm start must not
    // cost iterations, else options.warm_start would be pointless.
    EXPECT_LE(sw, sc);
    RecordProperty("warm_mean_iterations_m" + std::to_string(m),
                   std::to_string(sw / 40));
    RecordProperty("cold_mean_iterations_m" + std::to_string(m),
                   std::to_string(sc / 40));
  }
}

// The close warm start (small multipliers kept, slack floors capped by
// complementarity, fallback to conservative floors when it stalls) against
// conservative floors only, on the generator's closed loop, whose QPs move
// more per step than the MPC's (the close start pays off on the MPC's own
// loops: mpc_test). Here it must reach the same optimum and its fallback
// must bound what a stalled close start costs (docs/PERFORMANCE.md has the
// figures). Iteration counts are deterministic.
TEST(RiccatiIpmTest, CloseWarmStartFallbackBoundsItsCost) {
  for (int m : {2, 7}) {
    double du_close = 0, dobj_close = 0, du_cons = 0, dobj_cons = 0;
    const LoopStats close =
        RunClosedLoop(m, 100, 41, true, &du_close, &dobj_close, true);
    const LoopStats cons =
        RunClosedLoop(m, 100, 41, true, &du_cons, &dobj_cons, false);
    Print("close", m, close);
    Print("conservative", m, cons);
    std::cout << "vs cold: close |du_0| " << du_close << " obj " << dobj_close
              << ", conservative |du_0| " << du_cons << " obj " << dobj_cons
              << "\n";
    EXPECT_EQ(close.solved, 100);
    EXPECT_EQ(cons.solved, 100);
    // The first input against cold solves of the same QPs, as in the test
    // above. (Not the objective's relative difference: along this loop one
    // QP's objective is small enough that both warm starts differ from its
    // cold solve by ~4e-5 relative, within the tolerance's duality gap.)
    EXPECT_LE(du_close, 0.05);
    double s_close = 0, s_cons = 0;
    for (double v : close.iterations) s_close += v;
    for (double v : cons.iterations) s_cons += v;
    EXPECT_LE(s_close, 1.2 * s_cons) << "m=" << m;
    RecordProperty("close_mean_iterations_m" + std::to_string(m),
                   std::to_string(s_close / 100));
    RecordProperty("conservative_mean_iterations_m" + std::to_string(m),
                   std::to_string(s_cons / 100));
  }
}

// The polish (QpSolverOptions::polish, riccati_polish_test.cc) against the
// same solver without it on the same closed-loop QPs (the plant follows
// the plain solver): until a polish is accepted the two solve alike, bit
// for bit (the next warm start is the unpolished iterate); then the
// polished solver finishes from the last exact answer's active set when
// it can. Each polished answer that differs from the plain one is feasible
// with non-negative multipliers (the generator's QPs are degenerate: many
// sets are not confirmed and the IPM's answer stands); summed over the loop
// its first input is no further from a 1000x tighter cold solve.
TEST(RiccatiIpmTest, PolishKeepsTheWarmStartsAndFallsBackOrStaysFeasible) {
  int accepted = 0, same = 0, finishes = 0;
  for (int m : {2, 7}) {
    MpcShapedQpGenerator gen(m, 50, 43);
    QpSolverOptions o, t;
    o.polish = true;
    t.tolerance = 1e-11;
    t.max_iterations = 200;
    t.warm_start = false;
    RiccatiIpmSolver plain, polished(o), tight(t);
    Eigen::VectorXd x = gen.initial_state();
    double err_plain = 0.0, err_polished = 0.0;
    bool any_exact = false;
    int iters_plain = 0, iters_polished = 0;
    for (int s = 0; s < 40; ++s) {
      const OcpQp qp = gen.Make(s, x);
      const OcpQpSolution a = plain.Solve(qp);
      const OcpQpSolution b = polished.Solve(qp);
      const OcpQpSolution ref = tight.Solve(qp);
      ASSERT_EQ(a.status, QpStatus::kSolved) << "step " << s;
      ASSERT_EQ(b.status, QpStatus::kSolved) << "step " << s;
      ASSERT_EQ(ref.status, QpStatus::kSolved) << "step " << s;
      iters_plain += a.iterations;
      iters_polished += b.iterations;
      finishes += polished.last_structure().active_set_finish;
      if (!any_exact) EXPECT_EQ(a.iterations, b.iterations) << "step " << s;
      if (MaxDiff(a.u, b.u) == 0.0) {
        ++same;
        ExpectBitIdentical(a, b, "rejected polish");
      } else {
        ++accepted;
        any_exact = true;
        const KktResiduals ka = ComputeKktResiduals(qp, a);
        const KktResiduals kb = ComputeKktResiduals(qp, b);
        EXPECT_LE(kb.equality, std::max(ka.equality, 1e-9));
        EXPECT_LE(kb.inequality, std::max(ka.inequality, 1e-9));
        EXPECT_EQ(kb.dual_sign, 0.0);
      }
      err_plain += (a.u[0].head(m) - ref.u[0].head(m)).cwiseAbs().maxCoeff();
      err_polished += (b.u[0].head(m) - ref.u[0].head(m)).cwiseAbs().maxCoeff();
      x = gen.Step(x, a.u[0]);
    }
    std::cout << "m=" << m << " sum |dtau_0 - tight| (N m): plain " << err_plain
              << ", polished " << err_polished << "; iterations plain "
              << iters_plain << ", polished " << iters_polished << "\n";
    EXPECT_LE(err_polished, err_plain) << "m=" << m;
  }
  std::cout << "polish accepted " << accepted << ", the plain answer " << same
            << " of 80; active-set finishes " << finishes << "\n";
  EXPECT_GT(accepted, 0);
  EXPECT_GT(same, 0);
  // Some answers come from the active-set finish (counted among the
  // accepted ones above, so feasible with non-negative multipliers).
  EXPECT_GT(finishes, 0);
}

// The two kernel paths (kernel_isa.h) on the same closed loop of
// MPC-shaped QPs (the fixed-size kernels, m = 2 and 7; the plant follows
// the portable solver): each path gives the same bits when run again, the
// AVX2 path's rounding differs from the portable one's, and the answers
// agree to well within the tolerance.
TEST(RiccatiIpmTest, KernelPathsAgreeAndEachRepeatsItsBits) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "no AVX2 with FMA";
  for (int m : {2, 7}) {
    MpcShapedQpGenerator gen(m, 50, 47);
    RiccatiIpmSolver portable, portable2, avx2, avx2b;
    portable.set_kernel_isa(KernelIsa::kPortable);
    portable2.set_kernel_isa(KernelIsa::kPortable);
    avx2.set_kernel_isa(KernelIsa::kAvx2Fma);
    avx2b.set_kernel_isa(KernelIsa::kAvx2Fma);
    Eigen::VectorXd x = gen.initial_state();
    int differ = 0;
    for (int s = 0; s < 20; ++s) {
      const OcpQp qp = gen.Make(s, x);
      const OcpQpSolution p = portable.Solve(qp), p2 = portable2.Solve(qp);
      const OcpQpSolution a = avx2.Solve(qp), a2 = avx2b.Solve(qp);
      ASSERT_EQ(p.status, QpStatus::kSolved) << "step " << s;
      ASSERT_EQ(a.status, QpStatus::kSolved) << "step " << s;
      ASSERT_GT(portable.last_structure().fixed_kernel_nx, 0);
      ExpectBitIdentical(p, p2, "portable path again");
      ExpectBitIdentical(a, a2, "avx2 path again");
      differ += MaxDiff(p.u, a.u) > 0.0;
      // Below kAvx2SweepFromSize the AVX2 path runs the portable sweep.
      if (m < riccati::kAvx2SweepFromSize) ExpectBitIdentical(p, a, "m < 4");
      EXPECT_NEAR(a.objective, p.objective,
                  1e-8 * std::max(1.0, std::abs(p.objective)))
          << "m=" << m << " step " << s;
      EXPECT_LE(MaxDiff(p.u, a.u), 1e-3) << "m=" << m << " step " << s;
      x = gen.Step(x, p.u[0]);
    }
    if (m >= riccati::kAvx2SweepFromSize) {
      EXPECT_GT(differ, 0) << "m=" << m << ": the AVX2 path was not taken";
    }
  }
}

TEST(RiccatiIpmTest, ClosedLoopSequenceAllSolved) {
  for (int m : {2, 7}) {
    const LoopStats st = RunClosedLoop(m, 200, 41, true, nullptr);
    Print("closed-loop", m, st);
    EXPECT_EQ(st.solved, 200);
    RecordProperty("median_solve_us_m" + std::to_string(m),
                   std::to_string(Median(st.solve_us)));
  }
}

// Work buffers and detected structure kept from the previous solve (same
// row count, stages shared with the one before) must give exactly what a
// fresh solver gives, both when the structure is unchanged and when it
// changes between solves (rows dropped, an eliminated input coupled into
// the dynamics at one stage, a stage that no longer equals its neighbour).
TEST(RiccatiIpmTest, ReusedStateMatchesFreshSolverAcrossStructureChanges) {
  QpSolverOptions cold;
  cold.warm_start = false;
  for (int m : {2, 7}) {
    const OcpQp base = MakeMpcShapedQp(m, 50, 91u);
    std::vector<OcpQp> qps;
    qps.push_back(base);
    OcpQp fewer_rows = base;  // fewer rows: the row count changes
    for (int k = 5; k < 15; ++k) {
      fewer_rows.lbx[k].setConstant(-kInf);
      fewer_rows.ubx[k].setConstant(kInf);
    }
    qps.push_back(fewer_rows);
    OcpQp one_side = base;  // same row count, one side of some rows gone
    for (int k = 20; k < 30; ++k) one_side.ubu[k].setConstant(kInf);
    qps.push_back(one_side);
    // An input with a zero B column (eliminated) entering one stage's B.
    OcpQp coupled = base;
    int zero_col = -1;
    for (int i = 0; i < base.nu && zero_col < 0; ++i) {
      if (base.B[0].col(i).isZero(0.0)) zero_col = i;
    }
    ASSERT_GE(zero_col, 0) << "m=" << m;  // the MPC shape has one
    coupled.B[17](0, zero_col) = 1e-3;
    qps.push_back(coupled);
    OcpQp stage_differs = base;
    stage_differs.A[33].topLeftCorner(2 * m, 2 * m) *= 1.01;
    qps.push_back(stage_differs);
    qps.push_back(base);  // back to the first structure

    RiccatiIpmSolver reused(cold);
    std::vector<int> eliminated;
    for (size_t q = 0; q < qps.size(); ++q) {
      for (int pass = 0; pass < 2; ++pass) {  // changed, then unchanged
        const OcpQpSolution a = reused.Solve(qps[q]);
        eliminated.push_back(reused.last_structure().eliminated_inputs);
        RiccatiIpmSolver fresh(cold);
        const OcpQpSolution b = fresh.Solve(qps[q]);
        ASSERT_EQ(a.status, QpStatus::kSolved) << "m=" << m << " qp=" << q;
        EXPECT_EQ(reused.last_structure().eliminated_inputs,
                  fresh.last_structure().eliminated_inputs);
        EXPECT_EQ(reused.last_structure().substituted_states,
                  fresh.last_structure().substituted_states);
        EXPECT_EQ(reused.last_structure().fixed_kernel_nx,
                  fresh.last_structure().fixed_kernel_nx);
        ExpectBitIdentical(a, b,
                           "m=" + std::to_string(m) +
                               " qp=" + std::to_string(q) +
                               " pass=" + std::to_string(pass));
        ExpectKktSmall(qps[q], a);
      }
    }
    // The coupled input is no longer eliminated: the change was detected.
    EXPECT_LT(eliminated[6], eliminated[0]) << "m=" << m;
    EXPECT_EQ(eliminated.back(), eliminated[0]);
  }
}

// A sequence solved with OcpQp::changed declaring the Hessian and the
// constraints unchanged gives bit for bit what full solves give, and a
// solver reuses what it derived: a bound changed behind a declaration of
// "unchanged" is not read, and is read as soon as it is declared.
TEST(RiccatiIpmTest, DeclaredChangesReuseTheRestBitForBit) {
  for (int m : {2, 7}) {
    MpcShapedQpGenerator gen(m, 50, 47);
    RiccatiIpmSolver full, hinted;
    Eigen::VectorXd x = gen.initial_state();
    for (int s = 0; s < 30; ++s) {
      const OcpQp qp = gen.Make(s, x);
      OcpQp declared = qp;
      if (s > 0) declared.changed = {false, false};
      const OcpQpSolution a = full.Solve(qp);
      const OcpQpSolution b = hinted.Solve(declared);
      ASSERT_EQ(a.status, QpStatus::kSolved) << "m=" << m << " step " << s;
      ExpectBitIdentical(
          a, b, "m=" + std::to_string(m) + " step " + std::to_string(s));
      x = gen.Step(x, a.u[0]);
    }
    // The first input's box tightened to 0.1 N m behind a declaration of
    // "unchanged": the hinted solver answers the old bounds' QP, bit for
    // bit; declared, it answers the new one.
    const OcpQp plain = gen.Make(30, x);
    OcpQp tight = plain;
    for (int k = 0; k < tight.N; ++k) {
      tight.lbu[k].head(m).setConstant(-0.1);
      tight.ubu[k].head(m).setConstant(0.1);
    }
    const OcpQpSolution old_bounds = full.Solve(plain);
    tight.changed = {false, false};
    const OcpQpSolution stale = hinted.Solve(tight);
    ExpectBitIdentical(old_bounds, stale, "stale m=" + std::to_string(m));
    tight.changed = OcpQpChanges();
    const OcpQpSolution new_bounds = full.Solve(tight);
    tight.changed = {false, true};
    const OcpQpSolution read = hinted.Solve(tight);
    ExpectBitIdentical(new_bounds, read, "read m=" + std::to_string(m));
    ASSERT_EQ(read.status, QpStatus::kSolved);
    EXPECT_LE(read.u[0].head(m).cwiseAbs().maxCoeff(), 0.1 + 1e-9);
    EXPECT_GT(stale.u[0].head(m).cwiseAbs().maxCoeff(), 0.1 + 1e-3)
        << "m=" << m << ": the tightened box should bind";
    // Reset drops what was kept: the declaration then has nothing to
    // reuse, and the answer is a fresh solver's.
    OcpQp looser = tight;
    for (int k = 0; k < looser.N; ++k) {
      looser.lbu[k].head(m).setConstant(-0.2);
      looser.ubu[k].head(m).setConstant(0.2);
    }
    looser.changed = {false, false};
    hinted.Reset();
    RiccatiIpmSolver fresh;
    ExpectBitIdentical(fresh.Solve(looser), hinted.Solve(looser),
                       "after Reset m=" + std::to_string(m));
  }
}

// The active-set finish keeps the last exact answer in the solver's own
// units and shifts it by a row map while the rows stand; rows rebuilt
// (constraints declared changed) write it out as a solution first, the
// round trip the warm start otherwise reads. A solver whose rows are
// rebuilt every step must therefore give bit for bit the answers of one
// that keeps them, and of one whose rows are rebuilt on some steps only,
// through finishes and failed finishes (the interior point's fallback).
TEST(RiccatiIpmTest, KeptExactAnswerMatchesTheRoundTripBitForBit) {
  int finishes = 0, fallbacks = 0;
  for (int m : {2, 7}) {
    MpcShapedQpGenerator gen(m, 50, 53);
    QpSolverOptions o;
    o.polish = true;
    RiccatiIpmSolver round_trip(o), kept(o), mixed(o);
    Eigen::VectorXd x = gen.initial_state();
    bool exact = false;
    for (int s = 0; s < 40; ++s) {
      const OcpQp qp = gen.Make(s, x);
      OcpQp declared = qp, some = qp;
      if (s > 0) declared.changed = {false, false};
      if (s > 0 && s % 5 != 3) some.changed = {false, false};
      const OcpQpSolution a = round_trip.Solve(qp);
      const OcpQpSolution b = kept.Solve(declared);
      const OcpQpSolution c = mixed.Solve(some);
      ASSERT_EQ(a.status, QpStatus::kSolved) << "m=" << m << " step " << s;
      const std::string at =
          "m=" + std::to_string(m) + " step " + std::to_string(s);
      ExpectBitIdentical(a, b, "kept " + at);
      ExpectBitIdentical(a, c, "mixed " + at);
      if (kept.last_structure().active_set_finish) {
        ++finishes;
        exact = true;
      } else if (exact) {
        ++fallbacks;  // a finish tried and failed, or no exact answer
      }
      x = gen.Step(x, a.u[0]);
    }
  }
  std::cout << "finishes " << finishes << ", interior-point solves after "
            << "the first exact answer " << fallbacks << " of 80\n";
  EXPECT_GT(finishes, 0);
  EXPECT_GT(fallbacks, 0);
}

}  // namespace
}  // namespace ortholab
