// The interior-point core: closed-form answers, KKT conditions and a dense
// active-set check on MPC-shaped QPs, residuals scaled after each step
// against recomputed ones, and the tuning presets.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "mpc_shaped_qp.h"
#include "qp/ipm_options.h"
#include "qp/riccati_ipm.h"
#include "riccati_test_util.h"

namespace ortholab {
namespace {

// x' = x + u, x0 = 0, cost 1/2 (x1 - 3)^2 + 1/2 0.1 u^2, u <= 1: the bound
// is active, u = 1, x1 = 1, pi = dV/dx1 = -2, lam_ubu = -(R u + pi) = 1.9.
TEST(RiccatiIpmTest, BoxConstrainedScalarAnalytic) {
  OcpQp qp;
  qp.Resize(1, 1, 1, 0);
  qp.A[0](0, 0) = 1.0;
  qp.B[0](0, 0) = 1.0;
  qp.R[0](0, 0) = 0.1;
  qp.Q[1](0, 0) = 1.0;
  qp.q[1](0) = -3.0;
  qp.ubu[0](0) = 1.0;
  qp.lbu[0](0) = -5.0;
  qp.Validate();
  RiccatiIpmSolver solver;
  const OcpQpSolution sol = solver.Solve(qp);
  ASSERT_EQ(sol.status, QpStatus::kSolved);
  // Tolerance 1e-8 on the residuals: the answer is exact to ~1e-8.
  EXPECT_NEAR(sol.u[0](0), 1.0, 1e-7);
  EXPECT_NEAR(sol.x[1](0), 1.0, 1e-7);
  EXPECT_NEAR(sol.pi[0](0), -2.0, 1e-7);
  EXPECT_NEAR(sol.lam_ubu[0](0), 1.9, 1e-7);
  EXPECT_NEAR(sol.lam_lbu[0](0), 0.0, 1e-7);

  // A state bound instead: x1 >= 4 with u free pushes u to 4,
  // u stationarity gives pi = -R u = -0.4, x1 stationarity
  // lam_lbx = (x1 - 3) - pi = 1.4.
  qp.ubu[0](0) = kInf;
  qp.lbu[0](0) = -kInf;
  qp.lbx[1](0) = 4.0;
  const OcpQpSolution s2 = solver.Solve(qp);
  ASSERT_EQ(s2.status, QpStatus::kSolved);
  EXPECT_NEAR(s2.u[0](0), 4.0, 1e-7);
  EXPECT_NEAR(s2.pi[0](0), -0.4, 1e-7);
  EXPECT_NEAR(s2.lam_lbx[1](0), 1.4, 1e-7);
}

TEST(RiccatiIpmTest, MpcShapedSolvesWithSmallKkt) {
  for (int m : {2, 7}) {
    for (uint64_t seed : {11u, 12u, 13u}) {
      const OcpQp qp = MakeMpcShapedQp(m, 50, seed);
      qp.Validate();
      RiccatiIpmSolver solver;
      const OcpQpSolution sol = solver.Solve(qp);
      ASSERT_EQ(sol.status, QpStatus::kSolved)
          << "m=" << m << " seed=" << seed << " " << QpStatusName(sol.status);
      ExpectKktSmall(qp, sol);
      std::cout << "m=" << m << " seed=" << seed
                << " iterations=" << sol.iterations << "\n";
    }
  }
}

// With the active set the IPM found fixed as equalities, the dense KKT
// solve must reproduce its answer; together with the sign of the
// multipliers (checked by ComputeKktResiduals) this certifies optimality
// independently of the Riccati code.
TEST(RiccatiIpmTest, MpcShapedMatchesDenseActiveSetSolve) {
  for (uint64_t seed : {21u, 22u}) {
    const OcpQp qp = MakeMpcShapedQp(2, 12, seed);
    RiccatiIpmSolver solver;
    const OcpQpSolution sol = solver.Solve(qp);
    ASSERT_EQ(sol.status, QpStatus::kSolved);
    const std::vector<ActiveRow> act = ActiveSet(qp, sol);
    EXPECT_GT(act.size(), 0u) << "the test problem should activate bounds";
    const DenseResult ref = DenseSolve(qp, act);
    // Relative to the largest entry; rank-deficient active sets are solved
    // in the least-squares sense so only x and u are compared.
    EXPECT_LE(MaxDiff(sol.x, ref.x), 1e-6 * std::max(1.0, MaxAbs(ref.x)));
    EXPECT_LE(MaxDiff(sol.u, ref.u), 1e-6 * std::max(1.0, MaxAbs(ref.u)));
  }
}

// Residuals scaled by (1 - alpha) after each step against residuals
// recomputed from the iterate every iteration: the same iterates up to
// rounding, so the same iteration counts and answers, cold and warm. The
// rounding differs more than between the kernels (the scaled residuals are
// the Newton systems' right-hand sides) and these QPs leave u ill-determined
// at the 1e-8 tolerance (both paths are ~1 away from a 1e-11 solution, by
// the same amount to six digits), hence u to 1e-7 relative here.
TEST(RiccatiIpmTest, ScaledResidualsMatchRecomputedResiduals) {
  for (int m : {2, 7}) {
    for (uint64_t seed : {81u, 82u}) {
      const OcpQp qp = MakeMpcShapedQp(m, 50, seed);
      RiccatiIpmSolver scaled, exact;
      exact.set_exact_residuals(true);
      for (int pass = 0; pass < 2; ++pass) {  // cold, then warm-started
        const OcpQpSolution a = scaled.Solve(qp);
        const OcpQpSolution b = exact.Solve(qp);
        ASSERT_EQ(a.status, QpStatus::kSolved) << "m=" << m;
        ASSERT_EQ(b.status, QpStatus::kSolved) << "m=" << m;
        EXPECT_EQ(scaled.last_structure().warm_started, pass == 1);
        EXPECT_EQ(a.iterations, b.iterations)
            << "m=" << m << " seed=" << seed << " pass=" << pass;
        ExpectKktSmall(qp, a);
        ExpectKktSmall(qp, b);
        ExpectSameAnswer(a, b, 1e-8, 1e-7, "m=" + std::to_string(m));
      }
    }
  }
}

TEST(IpmOptionsTest, DefaultPresetIsTheDefault) {
  const IpmOptions o, d = IpmOptions::Preset(IpmMode::kDefault);
  EXPECT_EQ(d.step_to_boundary, o.step_to_boundary);
  EXPECT_EQ(d.large_multiplier, o.large_multiplier);
  EXPECT_EQ(d.close_slack_floor, o.close_slack_floor);
  EXPECT_EQ(d.close_multiplier_floor, o.close_multiplier_floor);
  EXPECT_EQ(d.close_complementarity, o.close_complementarity);
  EXPECT_EQ(d.close_min_step, o.close_min_step);
  EXPECT_EQ(d.close_max_iterations, o.close_max_iterations);
  EXPECT_EQ(d.slack_floor, o.slack_floor);
  EXPECT_EQ(d.multiplier_floor, o.multiplier_floor);
  EXPECT_EQ(d.deep_complementarity, o.deep_complementarity);
  EXPECT_EQ(o.step_to_boundary, 0.995);
  EXPECT_EQ(o.close_max_iterations, 10);
  const IpmOptions r = IpmOptions::Preset(IpmMode::kRobust);
  EXPECT_LT(r.step_to_boundary, o.step_to_boundary);
  EXPECT_GT(r.close_min_step, o.close_min_step);
  EXPECT_LT(r.close_max_iterations, o.close_max_iterations);
  EXPECT_NO_THROW(r.Validate());
}

// Both presets along the same closed loop: every QP solved to the KKT
// tolerance at the same optimum, and the robust preset's shorter steps
// reach the solver (its iteration counts differ).
TEST(IpmOptionsTest, PresetsReachTheSameOptimum) {
  for (int m : {2, 7}) {
    MpcShapedQpGenerator gen(m, 50, 43u);
    RiccatiIpmSolver fast({}, IpmOptions::Preset(IpmMode::kDefault));
    RiccatiIpmSolver robust({}, IpmOptions::Preset(IpmMode::kRobust));
    Eigen::VectorXd x = gen.initial_state();
    int it_fast = 0, it_robust = 0;
    for (int s = 0; s < 20; ++s) {
      const OcpQp qp = gen.Make(s, x);
      const OcpQpSolution a = fast.Solve(qp);
      const OcpQpSolution b = robust.Solve(qp);
      ASSERT_EQ(a.status, QpStatus::kSolved) << "m=" << m << " step " << s;
      ASSERT_EQ(b.status, QpStatus::kSolved) << "m=" << m << " step " << s;
      ExpectKktSmall(qp, b);
      EXPECT_LE(std::abs(a.objective - b.objective),
                1e-6 * std::max(1.0, std::abs(a.objective)))
          << "m=" << m << " step " << s;
      it_fast += a.iterations;
      it_robust += b.iterations;
      x = gen.Step(x, a.u[0]);
    }
    std::cout << "m=" << m << " iterations default " << it_fast << ", robust "
              << it_robust << "\n";
    EXPECT_NE(it_fast, it_robust) << "m=" << m;
  }
}

}  // namespace
}  // namespace ortholab
