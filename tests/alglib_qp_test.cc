// AlglibQpSolver on QPs with a known optimum: a box-constrained scalar LQ,
// an equality-only LQR against a dense KKT solve, decoupled channels with
// weights spread over ten decades against scalar Riccati recursions, an
// infeasible problem, and the KKT residuals of its answers (which checks the
// multiplier mapping from ALGLIB's convention).
#include "qp/alglib_qp.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <random>
#include <stdexcept>

#include "core/error.h"
#include "mpc_shaped_qp.h"
#include "qp_test_problems.h"

namespace ortholab {
namespace {

constexpr AlglibQpAlgorithm kBoth[] = {AlglibQpAlgorithm::kSparseIpm,
                                       AlglibQpAlgorithm::kDenseIpm};

class AlglibQpTest : public ::testing::TestWithParam<AlglibQpAlgorithm> {
 protected:
  OcpQpSolution Solve(const OcpQp& qp) {
    qp.Validate();
    AlglibQpSolver solver(QpSolverOptions{}, GetParam());
    return solver.Solve(qp);
  }
};

TEST(AlglibQpSolverTest, NameAndOptionChecks) {
  AlglibQpSolver solver(QpSolverOptions{});
  EXPECT_EQ(solver.name(), "alglib");
  EXPECT_EQ(solver.algorithm(), AlglibQpAlgorithm::kSparseIpm);
  EXPECT_STREQ(AlglibQpAlgorithmName(AlglibQpAlgorithm::kDenseIpm),
               "dense_ipm");
  QpSolverOptions bad;
  bad.tolerance = 0.0;
  EXPECT_THROW(AlglibQpSolver{bad}, std::invalid_argument);
}

// ALGLIB is in a module beside libortholab (not linked into it): found
// there, and a missing or foreign module is bad input naming the file.
TEST(AlglibQpSolverTest, TheModuleIsLoadedFromBesideLibortholab) {
  const std::vector<std::string> paths = AlglibModulePaths();
  ASSERT_EQ(paths.size(), 6u);
  for (const std::string& p : paths)
    EXPECT_EQ(std::filesystem::path(p).filename(), "libortholab_alglib.so");
  // This test binary sits in build/tests/, the module in build/.
  EXPECT_TRUE(std::filesystem::exists(paths[1])) << paths[1];
  // Then where the Python package's extension finds it: BUILD/python/
  // ortholab/../.. and P/LIBDIR/python3/dist-packages/ortholab/../../..
  const std::filesystem::path dir =
      std::filesystem::path(paths[0]).parent_path();
  EXPECT_EQ(paths[3],
            (dir / ".." / ".." / "libortholab_alglib.so").lexically_normal());
  EXPECT_EQ(
      paths[4],
      (dir / ".." / ".." / ".." / "libortholab_alglib.so").lexically_normal());
  EXPECT_EQ(paths[5], "libortholab_alglib.so");
  EXPECT_NE(LoadAlglibBackend({paths[1]}), nullptr);
}

TEST(AlglibQpSolverTest, AMissingOrForeignModuleIsInputError) {
  const std::string missing = "/nonexistent/libortholab_alglib.so";
  try {
    // libz loads, but is not the module.
    LoadAlglibBackend({missing, "libz.so.1"});
    ADD_FAILURE() << "loaded " << missing << " or libz";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "qp_solver");
    EXPECT_NE(e.message().find(missing), std::string::npos) << e.message();
    EXPECT_NE(e.message().find("libz.so.1 has no ortholab_alglib_solve_v1"),
              std::string::npos)
        << e.message();
    EXPECT_NE(e.message().find("\"riccati\""), std::string::npos)
        << e.message();
  }
  // The first that loads wins.
  EXPECT_NE(LoadAlglibBackend({missing, AlglibModulePaths()[1]}), nullptr);
}

TEST_P(AlglibQpTest, ScalarLqWithAnActiveInputBound) {
  // Unconstrained optimum u0 = -1/2; with u0 >= -1/4: u0 = -1/4, x1 = 3/4,
  // pi0 = 3/4, lam_lbu = 1/2 (see OcpQpTest.KktResidualsAtAnActiveLower...).
  OcpQp qp = ScalarTestQp();
  qp.lbu[0] << -0.25;
  qp.ubu[0] << 2.0;
  const OcpQpSolution s = Solve(qp);
  ASSERT_EQ(s.status, QpStatus::kSolved);
  // An IPM stopped at tolerance 1e-8 leaves the active bound's slack at
  // about tolerance / lam = 2e-8; 1e-7 allows for that, not for a wrong
  // active set (error 0.25).
  EXPECT_NEAR(s.u[0](0), -0.25, 1e-7);
  EXPECT_NEAR(s.x[1](0), 0.75, 1e-7);
  EXPECT_NEAR(s.pi[0](0), 0.75, 1e-7);
  EXPECT_NEAR(s.lam_lbu[0](0), 0.5, 1e-7);
  EXPECT_NEAR(s.lam_ubu[0](0), 0.0, 1e-7);
  EXPECT_NEAR(s.objective, 0.5 * 0.0625 + 0.5 * 0.5625, 1e-7);
}

TEST_P(AlglibQpTest, ActiveStateBoundAndGeneralRow) {
  // x1 >= 0.8 through a box (lam_lbx = 0.6, see OcpQpTest), then x1 <= 0.3
  // through a general row C_1 x1 <= 0.3 (lam_ug = 0.4).
  OcpQp qp = ScalarTestQp();
  qp.lbx[1] << 0.8;
  OcpQpSolution s = Solve(qp);
  ASSERT_EQ(s.status, QpStatus::kSolved);
  EXPECT_NEAR(s.x[1](0), 0.8, 1e-7);
  EXPECT_NEAR(s.lam_lbx[1](0), 0.6, 1e-7);

  qp = ScalarTestQp(1);
  qp.C[1] << 1.0;
  qp.ug[1] << 0.3;
  s = Solve(qp);
  ASSERT_EQ(s.status, QpStatus::kSolved);
  EXPECT_NEAR(s.x[1](0), 0.3, 1e-7);
  EXPECT_NEAR(s.u[0](0), -0.7, 1e-7);
  EXPECT_NEAR(s.lam_ug[1](0), 0.4, 1e-7);
  EXPECT_NEAR(s.lam_lg[1](0), 0.0, 1e-7);
}

TEST_P(AlglibQpTest, EqualityOnlyLqrMatchesADenseKktSolve) {
  const int N = 8;
  std::mt19937 rng(11);
  const OcpQp qp = RandomCoupledLq(N, 3, 2, 0.5, &rng);
  const OcpQpSolution ref = DenseKktSolution(qp);

  const OcpQpSolution s = Solve(qp);
  ASSERT_EQ(s.status, QpStatus::kSolved);
  // No inequalities: the IPM reduces to Newton steps on a linear system,
  // so its answer is the KKT solution to rounding times the conditioning
  // (entries O(1..10) here): 1e-8 is a thousand times the observed error.
  double err = 0.0;
  for (int k = 0; k < N; ++k) {
    err = std::max(err, (s.u[k] - ref.u[k]).cwiseAbs().maxCoeff());
    err = std::max(err, (s.x[k + 1] - ref.x[k + 1]).cwiseAbs().maxCoeff());
    err = std::max(err, (s.pi[k] - ref.pi[k]).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(err, 1e-8);
}

// Four decoupled integrator channels x_i' = x_i + u_i with (Q_i, R_i) from
// 1e-2 to 1e8, each a scalar LQR whose optimum a scalar Riccati recursion
// gives to rounding. Loose box bounds (inactive) keep the IPM honest.
TEST_P(AlglibQpTest, WeightsSpreadOverTenDecadesAreSolvedAccurately) {
  const int N = 20, n = 4;
  const double q_w[n] = {1e-2, 1e8, 1.0, 1e4};
  const double r_w[n] = {1.0, 1.0, 1e-2, 1e8};
  OcpQp qp;
  qp.Resize(N, n, n, 0);
  qp.x0 << 1.0, -2.0, 0.5, 3.0;
  for (int k = 0; k <= N; ++k) {
    qp.Q[k] = Eigen::Vector4d(q_w).asDiagonal();
    qp.R[k] = Eigen::Vector4d(r_w).asDiagonal();
    qp.lbu[k].setConstant(-100.0);
    qp.ubu[k].setConstant(100.0);
    if (k < N) {
      qp.A[k].setIdentity();
      qp.B[k].setIdentity();
    }
  }
  const OcpQpSolution s = Solve(qp);
  ASSERT_EQ(s.status, QpStatus::kSolved);

  for (int i = 0; i < n; ++i) {
    // P_N = Q, P_k = Q + P - P^2 / (R + P), u_k = -P_{k+1} x_k / (R + P_{k+1}).
    std::vector<double> P(N + 1);
    P[N] = q_w[i];
    for (int k = N - 1; k >= 0; --k) {
      P[k] = q_w[i] + P[k + 1] * r_w[i] / (r_w[i] + P[k + 1]);
    }
    // Errors and sizes in the channel's natural units sqrt(weight) * value,
    // in which every channel's cost is a plain sum of squares; the channels'
    // sizes still differ (0.1 to 300), so compare relative to each one.
    double x = qp.x0(i), worst = 0.0, size = 0.0;
    for (int k = 0; k < N; ++k) {
      const double u = -P[k + 1] * x / (r_w[i] + P[k + 1]);
      worst = std::max(worst, std::abs(s.u[k](i) - u) * std::sqrt(r_w[i]));
      size = std::max(size, std::abs(u) * std::sqrt(r_w[i]));
      x += u;
      worst = std::max(worst, std::abs(s.x[k + 1](i) - x) * std::sqrt(q_w[i]));
      size = std::max(size, std::abs(x) * std::sqrt(q_w[i]));
    }
    std::printf("channel %d (Q %g, R %g): relative error %.1e\n", i, q_w[i],
                r_w[i], worst / size);
    // Measured: 2e-7 at worst (Q 1e4, R 1e8, where ALGLIB stalls with code
    // 7 on the dynamics residual, 6e-8); without minqpsetscale the
    // Q = 1e-2 channel is off by 0.3. 1e-6 is 100 x the IPM tolerance.
    EXPECT_LT(worst / size, 1e-6) << "channel " << i;
  }
}

TEST_P(AlglibQpTest, InfeasibleBoundsAreReported) {
  // x1 = x0 + u0 with x0 = 1, |u0| <= 1 cannot reach x1 >= 10.
  OcpQp qp = ScalarTestQp();
  qp.lbu[0] << -1.0;
  qp.ubu[0] << 1.0;
  qp.lbx[1] << 10.0;
  EXPECT_EQ(Solve(qp).status, QpStatus::kInfeasible);
}

TEST_P(AlglibQpTest, ConstantStageZeroRowOutsideItsBoundsIsInfeasible) {
  // C_0 x_0 = 1 > ug_0 = 0.5 and D_0 = 0: no z can fix it.
  OcpQp qp = ScalarTestQp(1);
  qp.C[0] << 1.0;
  qp.ug[0] << 0.5;
  EXPECT_EQ(Solve(qp).status, QpStatus::kInfeasible);
  qp.ug[0] << 1.5;  // satisfied: dropped, and the QP is the scalar one
  const OcpQpSolution s = Solve(qp);
  ASSERT_EQ(s.status, QpStatus::kSolved);
  EXPECT_NEAR(s.u[0](0), -0.5, 1e-7);
}

// Largest |gradient term| of the cost at the solution: the unit the
// stationarity and complementarity residuals are measured in (the
// MPC-shaped QP has weights up to 1e8, so its gradients are O(1e7)).
double GradientScale(const OcpQp& qp, const OcpQpSolution& s) {
  double g = 1.0;
  for (int k = 0; k <= qp.N; ++k) {
    g = std::max({g, (qp.Q[k] * s.x[k]).cwiseAbs().maxCoeff(),
                  qp.q[k].cwiseAbs().maxCoeff()});
    if (k < qp.N) {
      g = std::max({g, (qp.R[k] * s.u[k]).cwiseAbs().maxCoeff(),
                    qp.r[k].cwiseAbs().maxCoeff()});
    }
  }
  return g;
}

// The MPC-shaped QP (active bounds, general rows): ALGLIB's answer,
// mapped to the stage form, must satisfy the KKT conditions in the
// convention of ocp_qp.cc. Also prints solve times. The dense IPM takes
// about 50 s at m = 7, so it only runs m = 2.
TEST_P(AlglibQpTest, MpcShapedQpSatisfiesKkt) {
  std::vector<int> sizes = {2};
  if (GetParam() == AlglibQpAlgorithm::kSparseIpm) sizes.push_back(7);
  for (int m : sizes) {
    const OcpQp qp = MakeMpcShapedQp(m, 50, 3);
    AlglibQpSolver solver(QpSolverOptions{}, GetParam());
    const auto t0 = std::chrono::steady_clock::now();
    const OcpQpSolution s = solver.Solve(qp);
    const double ms = std::chrono::duration<double, std::milli>(
                          std::chrono::steady_clock::now() - t0)
                          .count();
    ASSERT_EQ(s.status, QpStatus::kSolved) << "m = " << m;
    const KktResiduals r = ComputeKktResiduals(qp, s);
    const double g = GradientScale(qp, s);
    std::printf(
        "alglib %s m=%d N=50: %.1f ms, %d iterations; kkt rel stat %.1e, "
        "eq %.1e, ineq %.1e, rel comp %.1e\n",
        AlglibQpAlgorithmName(GetParam()), m, ms, s.iterations,
        r.stationarity / g, r.equality, r.inequality, r.complementarity / g);
    // ALGLIB stops at 1e-8 on its own scaled residuals; measured here
    // relative stationarity 2e-8, equality 3e-9 (states are O(1)), relative
    // complementarity 3e-14. 1e-7 is 10 x the tolerance: room for the
    // scaled-vs-unscaled difference, far below a wrong multiplier sign
    // (relative stationarity O(1)).
    EXPECT_LT(r.stationarity / g, 1e-7) << "m = " << m;
    EXPECT_LT(r.equality, 1e-7) << "m = " << m;
    EXPECT_LT(r.inequality, 1e-7) << "m = " << m;
    EXPECT_LT(r.complementarity / g, 1e-7) << "m = " << m;
    EXPECT_EQ(r.dual_sign, 0.0);  // the split max(+-lag, 0) is >= 0
  }
}

INSTANTIATE_TEST_SUITE_P(AlglibQp, AlglibQpTest, ::testing::ValuesIn(kBoth),
                         [](const auto& info) {
                           return std::string(
                               AlglibQpAlgorithmName(info.param));
                         });

}  // namespace
}  // namespace ortholab
