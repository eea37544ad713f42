// The QP solver factory, and the two backends cross-checked on random
// MPC-shaped QPs: Riccati IPM and ALGLIB's sparse IPM are independent
// implementations, so agreement checks both.
#include "qp/qp_solver.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

#include "mpc_shaped_qp.h"
#include "riccati_test_util.h"

namespace ortholab {
namespace {

TEST(QpSolverTest, FactoryBuildsEachNamedSolver) {
  EXPECT_EQ(QpSolverNames(), (std::vector<std::string>{"riccati", "alglib"}));
  EXPECT_EQ(MakeQpSolver("alglib", {})->name(), "alglib");
  EXPECT_EQ(MakeQpSolver("riccati", {})->name(), "riccati_ipm");
}

TEST(QpSolverTest, UnknownNameListsTheValidOnes) {
  try {
    MakeQpSolver("osqp", {});
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "unknown QP solver \"osqp\": expected one of \"riccati\", "
                 "\"alglib\"");
  }
}

TEST(QpSolverTest, BadOptionsAreRejectedByTheSolver) {
  QpSolverOptions bad;
  bad.tolerance = -1.0;
  for (const std::string& name : QpSolverNames()) {
    EXPECT_THROW(MakeQpSolver(name, bad), std::invalid_argument) << name;
  }
}

class QpSolverAgreementTest
    : public ::testing::TestWithParam<std::tuple<int, uint64_t>> {};

TEST_P(QpSolverAgreementTest, RiccatiAndAlglibAgree) {
  const auto [m, seed] = GetParam();
  const OcpQp qp = MakeMpcShapedQp(m, 50, seed);
  const OcpQpSolution ric = MakeQpSolver("riccati", {})->Solve(qp);
  const OcpQpSolution alg = MakeQpSolver("alglib", {})->Solve(qp);
  ASSERT_EQ(ric.status, QpStatus::kSolved);
  ASSERT_EQ(alg.status, QpStatus::kSolved);

  // Both stop at tolerance 1e-8; measured relative differences 6e-8 to
  // 1.5e-7 (the Riccati IPM's remaining duality gap at 1e-8).
  const double f = std::abs(alg.objective);
  EXPECT_NEAR(ric.objective, alg.objective, 1e-6 * std::max(1.0, f));

  // Entry by entry the solutions differ by up to O(1) (|x| ~ 50): the cost
  // has curvature 0.02 in u and none in some states, so a 1e-7 objective
  // gap moves them that far. Compare in the cost's own metric instead:
  // for feasible z and the optimum z*, f(z) - f(z*) >= 1/2 |z - z*|_H^2
  // (convexity plus first-order optimality), so two answers each within
  // eps |f| of the optimum satisfy |z1 - z2|_H^2 <= 8 eps |f|, with eps the
  // 1e-6 objective tolerance above. Measured: at most 2.5e-4 of that bound.
  double d_h_d = 0.0;
  for (int k = 0; k < qp.N; ++k) {
    const Eigen::VectorXd du = ric.u[k] - alg.u[k];
    const Eigen::VectorXd dx = ric.x[k] - alg.x[k];  // dx_0 = 0
    d_h_d += dx.dot(qp.Q[k] * dx) + 2.0 * du.dot(qp.S[k] * dx) +
             du.dot(qp.R[k] * du);
  }
  const Eigen::VectorXd dx_n = ric.x[qp.N] - alg.x[qp.N];
  d_h_d += dx_n.dot(qp.Q[qp.N] * dx_n);
  std::printf(
      "m=%d seed=%d: relative objective difference %.1e, |dz|_H^2 %.1e "
      "(bound %.1e), max |dx| %.1e, max |du| %.1e\n",
      m, static_cast<int>(seed), std::abs(ric.objective - alg.objective) / f,
      d_h_d, 8e-6 * f, MaxDiff(ric.x, alg.x), MaxDiff(ric.u, alg.u));
  EXPECT_LE(d_h_d, 8e-6 * f);
  // Both answers are feasible to rounding (the bound above assumes it).
  EXPECT_LT(ComputeKktResiduals(qp, alg).equality, 1e-7);
  EXPECT_LT(ComputeKktResiduals(qp, ric).equality, 1e-7);
}

INSTANTIATE_TEST_SUITE_P(
    QpSolver, QpSolverAgreementTest,
    ::testing::Combine(::testing::Values(2, 7),
                       ::testing::Values<uint64_t>(1, 2, 3)),
    [](const auto& info) {
      return "m" + std::to_string(std::get<0>(info.param)) + "_seed" +
             std::to_string(std::get<1>(info.param));
    });

// Soft constraints (OcpQp::soft) reach both backends: the Riccati solver
// natively, ALGLIB through PackSoftConstraints, each answer in the soft
// layout (inputs, then slacks and their multipliers apart). With the
// end-effector bounds tightened past the reachable set the slacks open and
// the Riccati answer stays feasible. (ALGLIB's own residuals on this QP,
// whose slack weight is 1e12, are not compared: its IPM stops with the
// dynamics violated by ~1e-5.)
TEST(QpSolverTest, SoftConstraintsReachBothBackends) {
  for (int m : {2}) {  // at 7 joints this seed never reaches the bounds
    OcpQp qp = MakeMpcShapedQp(m, 50, 4u);
    // Tightened where the slacks act; the terminal stage (no slack) free.
    for (int k = 0; k < qp.N; ++k) qp.ug[k].tail(2).array() -= 0.1;
    qp.ug[qp.N].tail(2).setConstant(std::numeric_limits<double>::infinity());
    for (int row : {m, m + 1}) qp.soft.push_back({{}, {row}, 1e12, 1e9});
    qp.Validate();
    const OcpQpSolution ric = MakeQpSolver("riccati", {})->Solve(qp);
    const OcpQpSolution alg = MakeQpSolver("alglib", {})->Solve(qp);
    ASSERT_EQ(ric.status, QpStatus::kSolved) << "m=" << m;
    ASSERT_EQ(alg.status, QpStatus::kSolved) << "m=" << m;
    for (const OcpQpSolution* sol : {&ric, &alg}) {
      ASSERT_EQ(sol->s.size(), static_cast<size_t>(qp.N)) << "m=" << m;
      ASSERT_GE(sol->lam_s.size(), static_cast<size_t>(qp.N)) << "m=" << m;
      EXPECT_EQ(sol->u[0].size(), qp.nu) << "m=" << m;
      EXPECT_EQ(sol->s[0].size(), 2) << "m=" << m;
      EXPECT_EQ(sol->lam_lbu[0].size(), qp.nu) << "m=" << m;
    }
    double s_max = 0.0;
    for (int k = 0; k < qp.N; ++k) s_max = std::max(s_max, ric.s[k].maxCoeff());
    EXPECT_GT(s_max, 1e-3) << "m=" << m;
    const KktResiduals r = ComputeKktResiduals(qp, ric);
    EXPECT_LT(r.equality, 1e-9) << "m=" << m;
    EXPECT_LT(r.inequality, 1e-9) << "m=" << m;
    EXPECT_LE(r.dual_sign, 0.0) << "m=" << m;
  }
}

}  // namespace
}  // namespace ortholab
