// The exact active-set polish of the Riccati solver (QpSolverOptions::
// polish, src/qp/riccati_polish.cc): on a QP whose cost is nearly flat
// along the inputs it lands on the exact optimum (a dense solve with the
// same active set) where the converged IPM is still held off by its
// barrier; its active bounds stay active and exact; a set it cannot
// confirm leaves the IPM's answer bit for bit; the warm starts do not
// change.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <iostream>
#include <string>
#include <vector>

#include "mpc_shaped_qp.h"
#include "qp/riccati_ipm.h"
#include "riccati_test_util.h"

namespace ortholab {
namespace {

// A mass pushed towards a target by a force |u| <= 1 N over N = 40 steps
// of 1 ms (x = [p, v, u_prev], p' = p + dt v, v' = v + dt u), a force
// increment bound |u_k - u_{k-1}| <= du_max as a general row over x and u,
// and an input weight of 1e-9 against the position weight 1: the force
// moves the cost by about dt^2 per N, a flat direction as the MPC's fast
// torque changes are.
OcpQp FlatPushQp(double dt, double target, double du_max) {
  const int N = 40;
  OcpQp qp;
  qp.Resize(N, 3, 1, 1);
  for (int k = 0; k < N; ++k) {
    qp.A[k] << 1, dt, 0, 0, 1, 0, 0, 0, 0;
    qp.B[k] << 0, dt, 1;
    qp.R[k](0, 0) = 1e-9;
    qp.lbu[k](0) = -1.0;
    qp.ubu[k](0) = 1.0;
    qp.C[k](0, 2) = -1.0;
    qp.D[k](0, 0) = 1.0;
    qp.lg[k](0) = -du_max;
    qp.ug[k](0) = du_max;
  }
  for (int k = 1; k <= N; ++k) {
    qp.Q[k](0, 0) = 1.0;
    qp.q[k](0) = -target;
  }
  qp.x0.setZero();
  return qp;
}

// Cold solves (no warm start) with room for the tight tolerances.
QpSolverOptions ColdOptions(bool polish, double tolerance) {
  QpSolverOptions o;
  o.polish = polish;
  o.tolerance = tolerance;
  o.max_iterations = 200;
  o.warm_start = false;
  return o;
}

OcpQpSolution Solve(const OcpQp& qp, bool polish, double tolerance) {
  RiccatiIpmSolver solver(ColdOptions(polish, tolerance));
  return solver.Solve(qp);
}

// Each solver's answer to qp, in order; a failure names `at` when one is
// not solved.
std::vector<OcpQpSolution> SolveEach(
    const OcpQp& qp, std::initializer_list<RiccatiIpmSolver*> solvers,
    const std::string& at) {
  std::vector<OcpQpSolution> out;
  for (RiccatiIpmSolver* solver : solvers) {
    out.push_back(solver->Solve(qp));
    EXPECT_EQ(out.back().status, QpStatus::kSolved)
        << at << ", solver " << out.size();
  }
  return out;
}

double MaxInputDiff(const OcpQpSolution& a, const OcpQpSolution& b) {
  double d = 0.0;
  for (size_t k = 0; k < a.u.size(); ++k) {
    d = std::max(d, (a.u[k] - b.u[k]).cwiseAbs().maxCoeff());
  }
  return d;
}

// Both with the increment rows loose (only force bounds active) and with
// them holding the first steps (general rows over x and u active).
TEST(RiccatiPolishTest, FlatQpLandsOnTheTightOptimum) {
  for (const auto& [target, du_max] : {std::pair{1e-3, 10.0}, {1.0, 0.3}}) {
    const OcpQp qp = FlatPushQp(1e-3, target, du_max);
    const OcpQpSolution plain = Solve(qp, false, 1e-8);
    const OcpQpSolution polished = Solve(qp, true, 1e-8);
    const OcpQpSolution tight = Solve(qp, false, 1e-13);
    ASSERT_EQ(plain.status, QpStatus::kSolved);
    ASSERT_EQ(polished.status, QpStatus::kSolved);
    ASSERT_EQ(tight.status, QpStatus::kSolved);
    EXPECT_EQ(polished.iterations, plain.iterations);
    const double err_plain = MaxInputDiff(plain, tight);
    const double err_polished = MaxInputDiff(polished, tight);
    std::cout << "target " << target << " m, du_max " << du_max
              << " N: max |u - u(1e-13 solve)| (N): plain " << err_plain
              << ", polished " << err_polished << "\n";
    // The barrier holds the plain answer off by tenths of the range.
    EXPECT_GT(err_plain, 0.1);
    EXPECT_LT(err_polished, 1e-4);
  }
}

// The answer's active sides are on their bounds to 1e-3 of the tolerance,
// its inactive multipliers are exactly zero and its KKT residuals pass.
TEST(RiccatiPolishTest, ActiveBoundsStayActiveAndExact) {
  const OcpQp qp = FlatPushQp(1e-3, 1.0, 0.3);
  const OcpQpSolution polished = Solve(qp, true, 1e-8);
  const OcpQpSolution tight = Solve(qp, false, 1e-13);
  ASSERT_EQ(polished.status, QpStatus::kSolved);
  int at_force = 0, at_rate = 0;
  for (int k = 0; k < qp.N; ++k) {
    const double u = polished.u[k](0);
    const double rate = u - polished.x[k](2);
    if (std::abs(tight.u[k](0) - 1.0) < 1e-6) {
      ++at_force;
      EXPECT_NEAR(u, 1.0, 1e-11) << "stage " << k;
      EXPECT_GT(polished.lam_ubu[k](0), 0.0) << "stage " << k;
    } else {
      EXPECT_EQ(polished.lam_ubu[k](0), 0.0) << "stage " << k;
    }
    EXPECT_EQ(polished.lam_lbu[k](0), 0.0) << "stage " << k;
    if (k > 0 && std::abs(tight.u[k](0) - tight.u[k - 1](0) - 0.3) < 1e-6) {
      ++at_rate;
      EXPECT_NEAR(rate, 0.3, 1e-11) << "stage " << k;
      EXPECT_GT(polished.lam_ug[k](0), 0.0) << "stage " << k;
    }
  }
  EXPECT_GE(at_force, 10);
  EXPECT_GE(at_rate, 2);
  const KktResiduals r = ComputeKktResiduals(qp, polished);
  EXPECT_LE(r.equality, 1e-12);
  EXPECT_LE(r.inequality, 1e-11);
  EXPECT_EQ(r.dual_sign, 0.0);
  EXPECT_LE(r.stationarity, 1e-10);
}

// Here the first set's answer violates rows and the rounds do not confirm
// a set: the IPM's answer stands, bit for bit.
TEST(RiccatiPolishTest, UnconfirmedSetLeavesTheIpmAnswer) {
  const OcpQp qp = FlatPushQp(1e-2, 1.0, 0.3);
  const OcpQpSolution plain = Solve(qp, false, 1e-8);
  const OcpQpSolution polished = Solve(qp, true, 1e-8);
  ASSERT_EQ(plain.status, QpStatus::kSolved);
  ExpectBitIdentical(polished, plain, "rejected polish");
}

// Polish rounds that reuse the earlier rounds (factors of the unchanged
// stages, a repeated held set ends the rounds) against rounds that factor
// every stage and run to the limit, on closed loops: the MPC-shaped QPs (m
// = 2 and 7, the plant following the polished solver; seed 48's 2-joint
// loop has a finish whose rounds cycle at step 78) and the pushed mass.
// Every answer has the same bits, no solve needs more rounds, fewer stages
// are factored, and some solves stop early; the MPC-shaped finishes of
// more than one round land on the 1e-13 solve's first input.
TEST(RiccatiPolishTest, ReusedRoundsKeepTheBitsAndFinishExactly) {
  int multi_round_finishes = 0, stopped_early = 0;
  long stages_reused = 0, stages_full = 0;
  struct Loop {
    int m;  // 0: the pushed mass
    uint64_t seed;
    int steps;
  };
  for (const Loop& loop :
       {Loop{0, 0, 40}, {2, 43, 40}, {7, 43, 40}, {2, 48, 80}}) {
    const int m = loop.m;
    MpcShapedQpGenerator gen(std::max(m, 1), 50, loop.seed);
    OcpQp push = FlatPushQp(1e-3, 1.0, 0.3);
    QpSolverOptions o;
    o.polish = true;
    RiccatiIpmSolver reused(o), full(o), tight(ColdOptions(false, 1e-13));
    full.set_reuse_rounds(false);
    // The rounds alone (the last set's candidate:
    // LastHeldSetFinishesASteadyPhaseInOneRound).
    reused.set_try_last_set(false);
    Eigen::VectorXd x = m > 0 ? gen.initial_state() : push.x0;
    for (int s = 0; s < loop.steps; ++s) {
      if (m == 0) push.x0 = x;
      const OcpQp qp = m > 0 ? gen.Make(s, x) : push;
      const OcpQpSolution a = reused.Solve(qp);
      const OcpQpSolution b = full.Solve(qp);
      ASSERT_EQ(a.status, QpStatus::kSolved) << "m=" << m << " step " << s;
      ExpectBitIdentical(
          a, b, "m=" + std::to_string(m) + " step " + std::to_string(s));
      const RiccatiIpmSolver::Structure& sa = reused.last_structure();
      const RiccatiIpmSolver::Structure& sb = full.last_structure();
      EXPECT_LE(sa.polish_rounds, sb.polish_rounds) << "step " << s;
      EXPECT_EQ(sb.polish_factored_stages, sb.polish_rounds * (qp.N + 1));
      stopped_early += sa.polish_rounds < sb.polish_rounds;
      stages_reused += sa.polish_factored_stages;
      stages_full += sb.polish_factored_stages;
      if (m > 0 && sa.active_set_finish && sa.polish_rounds > 1) {
        ++multi_round_finishes;
        const OcpQpSolution ref = tight.Solve(qp);
        ASSERT_EQ(ref.status, QpStatus::kSolved);
        EXPECT_LT((a.u[0].head(m) - ref.u[0].head(m)).cwiseAbs().maxCoeff(),
                  1e-4)
            << "m=" << m << " step " << s;
      }
      x = m > 0 ? gen.Step(x, a.u[0])
                : Eigen::VectorXd(qp.A[0] * x + qp.B[0] * a.u[0]);
    }
  }
  std::cout << "stages factored " << stages_reused << " (full sweeps "
            << stages_full << "), solves whose rounds stopped early "
            << stopped_early << ", multi-round finishes "
            << multi_round_finishes << "\n";
  EXPECT_LT(stages_reused, stages_full);
  EXPECT_GT(stopped_early, 0);
  EXPECT_GT(multi_round_finishes, 0);
}

// Local rounds (set_local_rounds): a round whose set changed only at the
// horizon's first stages checks the rows there first. On the MPC-shaped
// closed loops their answers are those of the rounds that check every row,
// bit for bit, some rounds are local, and they stop their forward passes
// early (fewer forward stages over the loop).
TEST(RiccatiPolishTest, LocalRoundsKeepTheBitsAndStopTheirPassEarly) {
  long stages_local = 0, stages_every_row = 0;
  int finishes = 0, local_rounds = 0;
  for (const uint64_t seed : {43u, 48u}) {
    for (const int m : {2, 7}) {
      MpcShapedQpGenerator gen(m, 50, seed);
      QpSolverOptions o;
      o.polish = true;
      RiccatiIpmSolver local(o), every_row(o);
      every_row.set_local_rounds(false);
      Eigen::VectorXd x = gen.initial_state();
      for (int s = 0; s < 60; ++s) {
        const OcpQp qp = gen.Make(s, x);
        const long before_a = local.last_structure().forward_stages_total;
        const long before_b = every_row.last_structure().forward_stages_total;
        const OcpQpSolution a = local.Solve(qp);
        const OcpQpSolution b = every_row.Solve(qp);
        const std::string at = "m=" + std::to_string(m) + " seed " +
                               std::to_string(seed) + " step " +
                               std::to_string(s);
        ASSERT_EQ(a.status, QpStatus::kSolved) << at;
        ExpectBitIdentical(a, b, at);
        finishes += local.last_structure().active_set_finish;
        local_rounds += local.last_structure().polish_local_rounds;
        EXPECT_EQ(every_row.last_structure().polish_local_rounds, 0) << at;
        stages_local += local.last_structure().forward_stages_total - before_a;
        stages_every_row +=
            every_row.last_structure().forward_stages_total - before_b;
        x = gen.Step(x, a.u[0]);
      }
    }
  }
  std::cout << "finishes " << finishes << ", local rounds " << local_rounds
            << ", forward stages with local rounds " << stages_local
            << ", every row checked " << stages_every_row << "\n";
  EXPECT_GT(finishes, 0);
  EXPECT_GT(local_rounds, 0);
  EXPECT_LT(stages_local, stages_every_row);
}

// A double integrator pushed to the origin by a force |u| <= 1 with a
// clear input weight: the force saturates over runs of stages, every
// multiplier of an active bound well positive (no flat direction).
OcpQp SaturatedPushQp() {
  const int N = 20;
  const double dt = 0.05;
  OcpQp qp;
  qp.Resize(N, 2, 1, 0);
  for (int k = 0; k < N; ++k) {
    qp.A[k] << 1, dt, 0, 1;
    qp.B[k] << 0.5 * dt * dt, dt;
    qp.R[k](0, 0) = 1e-2;
    qp.lbu[k](0) = -1.0;
    qp.ubu[k](0) = 1.0;
  }
  for (int k = 1; k <= N; ++k) {
    qp.Q[k](0, 0) = 1.0;
    qp.Q[k](1, 1) = 0.1;
  }
  qp.x0 << -1.0, 0.0;
  return qp;
}

// The saturated push in closed loop (the plant moved by each answer's
// first force) with a tighter force bound |u| <= 0.2 on the horizon's last
// five stages, which the optimum holds (a terminal constraint that stays
// with the horizon's end, as the MPC's end-of-horizon sides do): the
// shifted set holds the stage before them and repeats the last stage's
// side, and each round that fixes a side there factors the whole horizon.
// The finish's first set takes the horizon's last stages from the last
// answer's set unshifted: its finishes factor fewer stages than with the
// shifted set alone (and the same QPs' tight optimum).
TEST(RiccatiPolishTest, LastSetTailCutsTheFinishesFactorisations) {
  OcpQp qp = SaturatedPushQp();
  qp.x0 << -2.0, 0.0;
  for (int k = qp.N - 5; k < qp.N; ++k) {
    qp.lbu[k](0) = -0.2;
    qp.ubu[k](0) = 0.2;
  }
  QpSolverOptions o;
  o.polish = true;
  RiccatiIpmSolver with_tail(o), shifted_only(o),
      tight(ColdOptions(false, 1e-13));
  shifted_only.set_try_last_set(false);
  long stages_tail = 0, stages_shifted = 0;
  int finishes = 0;
  for (int s = 0; s < 20; ++s) {
    const std::string at = "step " + std::to_string(s);
    const std::vector<OcpQpSolution> ans =
        SolveEach(qp, {&with_tail, &shifted_only, &tight}, at);
    const OcpQpSolution& a = ans[0];
    const OcpQpSolution& ref = ans[2];
    const RiccatiIpmSolver::Structure& sa = with_tail.last_structure();
    const RiccatiIpmSolver::Structure& sb = shifted_only.last_structure();
    if (s > 0) {
      EXPECT_TRUE(sa.active_set_finish) << at;
      finishes += sa.active_set_finish;
      stages_tail += sa.polish_factored_stages;
      stages_shifted += sb.polish_factored_stages;
    }
    EXPECT_LT((a.u[0] - ref.u[0]).cwiseAbs().maxCoeff(), 1e-6) << at;
    qp.x0 = qp.A[0] * qp.x0 + qp.B[0] * a.u[0];
  }
  std::cout << "finishes " << finishes << ", stages factored with the last "
            << "set's tail " << stages_tail << ", shifted set only "
            << stages_shifted << "\n";
  EXPECT_LT(stages_tail, stages_shifted);
}

// A steady phase: the same QP solved again and again (the plant held), so
// the optimum's active set stays at the same stages of the horizon, where
// the shifted set (the last answer's sides moved a stage earlier) is off at
// the ends of the saturated runs. With the last held set tried (first once
// it was the answer), the finishes take one round and give the shifted
// rounds' answer (the same set) bit for bit; without it, more rounds.
TEST(RiccatiPolishTest, LastHeldSetFinishesASteadyPhaseInOneRound) {
  const OcpQp qp = SaturatedPushQp();
  QpSolverOptions o;
  o.polish = true;
  RiccatiIpmSolver with_last(o), shifted_only(o);
  shifted_only.set_try_last_set(false);
  const OcpQpSolution ref =
      RiccatiIpmSolver(ColdOptions(false, 1e-13)).Solve(qp);
  ASSERT_EQ(ref.status, QpStatus::kSolved);
  int rounds_with = 0, rounds_without = 0, one_round = 0;
  for (int s = 0; s < 8; ++s) {
    const OcpQpSolution a = with_last.Solve(qp);
    const OcpQpSolution b = shifted_only.Solve(qp);
    const std::string at = "solve " + std::to_string(s);
    ASSERT_EQ(a.status, QpStatus::kSolved) << at;
    ASSERT_EQ(b.status, QpStatus::kSolved) << at;
    const RiccatiIpmSolver::Structure& sa = with_last.last_structure();
    const RiccatiIpmSolver::Structure& sb = shifted_only.last_structure();
    if (s == 0) continue;  // the cold solve
    rounds_with += sa.polish_rounds;
    rounds_without += sb.polish_rounds;
    one_round += sa.active_set_finish && sa.polish_rounds == 1;
    EXPECT_TRUE(sa.active_set_finish) << at;
    EXPECT_LT((a.u[0] - ref.u[0]).cwiseAbs().maxCoeff(), 1e-6) << at;
    if (sb.active_set_finish) ExpectBitIdentical(a, b, at);
  }
  EXPECT_GE(one_round, 6);
  EXPECT_LT(rounds_with, rounds_without);
}
// The saturated push with its force bound just inside the unbounded
// optimum's largest force (by 1e-7 of it): the held side's multiplier is
// tiny, as the MPC's are (1e-10 .. 1e-6), so the polish's first vector
// solve leaves it within the refinement's stop and the round takes that
// answer: one backward pass per round (the solve without the polish runs
// the same iterations), on the tight optimum.
TEST(RiccatiPolishTest, PolishWithinTheMissSkipsRefinement) {
  OcpQp qp = SaturatedPushQp();
  for (int k = 0; k < qp.N; ++k) {
    qp.lbu[k](0) = -10.0;
    qp.ubu[k](0) = 10.0;
  }
  const OcpQpSolution free =
      RiccatiIpmSolver(ColdOptions(false, 1e-13)).Solve(qp);
  ASSERT_EQ(free.status, QpStatus::kSolved);
  const double bound = (1.0 - 1e-7) * MaxAbs(free.u);
  for (int k = 0; k < qp.N; ++k) {
    qp.lbu[k](0) = -bound;
    qp.ubu[k](0) = bound;
  }
  RiccatiIpmSolver polished(ColdOptions(true, 1e-8)),
      plain(ColdOptions(false, 1e-8)), tight(ColdOptions(false, 1e-13));
  const OcpQpSolution a = polished.Solve(qp);
  const OcpQpSolution b = plain.Solve(qp);
  const OcpQpSolution ref = tight.Solve(qp);
  ASSERT_EQ(a.status, QpStatus::kSolved);
  ASSERT_EQ(b.status, QpStatus::kSolved);
  ASSERT_EQ(ref.status, QpStatus::kSolved);
  const RiccatiIpmSolver::Structure& sa = polished.last_structure();
  ASSERT_EQ(a.iterations, b.iterations);
  ASSERT_GE(sa.polish_rounds, 1);
  EXPECT_EQ(
      sa.backward_passes_total - plain.last_structure().backward_passes_total,
      sa.polish_rounds);
  // As close as FlatQpLandsOnTheTightOptimum's polished answers.
  EXPECT_LT(MaxInputDiff(a, ref), 1e-5);
}

// A torque ramped to a target at the horizon's end: tau' = tau + u, the
// increment |u| <= du_max per stage, a weight q on tau at every stage
// keeping it low until late and a terminal weight pulling tau_N to the
// target, so the increments saturate over a run at the horizon's end (as
// the MPC's torque increments do in its starts).
OcpQp TorqueRampQp(double q, double r, double du_max, double target) {
  const int N = 30;
  OcpQp qp;
  qp.Resize(N, 1, 1, 0);
  for (int k = 0; k < N; ++k) {
    qp.A[k] << 1;
    qp.B[k] << 1;
    qp.R[k](0, 0) = r;
    qp.lbu[k](0) = -du_max;
    qp.ubu[k](0) = du_max;
  }
  for (int k = 1; k < N; ++k) qp.Q[k](0, 0) = q;
  qp.Q[N](0, 0) = 1e3;
  qp.q[N](0) = -1e3 * target;
  qp.x0.setZero();
  return qp;
}

// The ramp's target raised from 1 to 1.5 and to 2 between two solves: the
// finish from the first answer finds the longer run a stage per round,
// each round factoring the horizon below it. Extending the growing run
// (set_extend_runs) finishes in fewer rounds and factored stages, on the
// same optimum (the 1e-13 solve's, to 1e-8).
TEST(RiccatiPolishTest, GrowingRunIsExtendedAndFinishesInFewerRounds) {
  for (const double target : {1.5, 2.0}) {
    QpSolverOptions o;
    o.polish = true;
    RiccatiIpmSolver extended(o), plain(o), tight(ColdOptions(false, 1e-13));
    plain.set_extend_runs(false);
    const OcpQp first = TorqueRampQp(1.0, 1e-3, 0.1, 1.0);
    ASSERT_EQ(extended.Solve(first).status, QpStatus::kSolved);
    ASSERT_EQ(plain.Solve(first).status, QpStatus::kSolved);
    const OcpQp qp = TorqueRampQp(1.0, 1e-3, 0.1, target);
    const std::string at = "target " + std::to_string(target);
    const std::vector<OcpQpSolution> ans =
        SolveEach(qp, {&extended, &plain, &tight}, at);
    const OcpQpSolution &a = ans[0], &b = ans[1], &ref = ans[2];
    const RiccatiIpmSolver::Structure& sa = extended.last_structure();
    const RiccatiIpmSolver::Structure& sb = plain.last_structure();
    std::cout << at << ": rounds " << sa.polish_rounds << " / "
              << sb.polish_rounds << ", stages " << sa.polish_factored_stages
              << " / " << sb.polish_factored_stages << ", extended sides "
              << sa.polish_extended_sides << "\n";
    EXPECT_TRUE(sa.active_set_finish) << at;
    EXPECT_TRUE(sb.active_set_finish) << at;
    EXPECT_GT(sa.polish_extended_sides, 0) << at;
    EXPECT_EQ(sb.polish_extended_sides, 0) << at;
    EXPECT_LT(sa.polish_rounds, sb.polish_rounds) << at;
    EXPECT_LT(sa.polish_factored_stages, sb.polish_factored_stages) << at;
    EXPECT_LT(MaxInputDiff(a, ref), 1e-8) << at;
    EXPECT_LT(MaxInputDiff(b, ref), 1e-8) << at;
  }
}

// A flat ramp (q = 1e-6, r = 1e-12: the torque's path barely moves the
// cost) in closed loop with its target moving: held sides sit on their
// bounds with multipliers at their rounding, whose sign decides nothing.
// Counting a seeded side's multiplier as non-negative down to its rounding
// (set_sign_tolerance) finishes more of the loop's QPs than counting it
// from 0, which drops such a side, finds it violated when free and stops
// at the repeated set (then the interior point); every finish is a KKT
// point to the tolerance.
TEST(RiccatiPolishTest, SignToleranceFinishesTheFlatRamp) {
  QpSolverOptions o;
  o.polish = true;
  RiccatiIpmSolver with_tolerance(o), from_zero(o);
  from_zero.set_sign_tolerance(false);
  OcpQp qp = TorqueRampQp(1e-6, 1e-12, 0.05, 1.0);
  int finishes = 0, finishes_from_zero = 0;
  for (int s = 0; s < 60; ++s) {
    qp.q[qp.N](0) = -1e3 * (1.0 + 0.5 * std::sin(0.2 * s));
    const OcpQpSolution a = with_tolerance.Solve(qp);
    const OcpQpSolution b = from_zero.Solve(qp);
    const std::string at = "step " + std::to_string(s);
    ASSERT_EQ(a.status, QpStatus::kSolved) << at;
    ASSERT_EQ(b.status, QpStatus::kSolved) << at;
    finishes += with_tolerance.last_structure().active_set_finish;
    finishes_from_zero += from_zero.last_structure().active_set_finish;
    if (with_tolerance.last_structure().active_set_finish) {
      const KktResiduals r = ComputeKktResiduals(qp, a);
      EXPECT_LE(r.stationarity, 1e-8) << at;
      EXPECT_LE(r.equality, 1e-12) << at;
      EXPECT_LE(r.inequality, 1e-8) << at;
      EXPECT_EQ(r.dual_sign, 0.0) << at;
    }
    qp.x0 = qp.A[0] * qp.x0 + qp.B[0] * a.u[0];
  }
  std::cout << "finishes " << finishes << " (from zero " << finishes_from_zero
            << ") of 59 warm solves\n";
  EXPECT_GE(finishes, 58);
  EXPECT_GT(finishes, finishes_from_zero);
}

}  // namespace
}  // namespace ortholab
