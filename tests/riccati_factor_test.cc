// The Riccati factorisation and its solves: one Newton step against a
// dense KKT solve, and the fixed-size kernels (chosen from the problem's
// dimensions) against the dynamic-size one.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "mpc_shaped_qp.h"
#include "qp/kernel_isa.h"
#include "qp/riccati_ipm.h"
#include "qp/riccati_kernels.h"
#include "riccati_test_util.h"

namespace ortholab {
namespace {

// Without inequalities one Newton step is exact: it must equal the dense
// KKT solve to rounding (1e-9 relative leaves ~1e5 for conditioning of
// these well-scaled random problems).
TEST(RiccatiIpmTest, UnconstrainedMatchesDenseKkt) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    const OcpQp qp = RandomLq(8, 4, 2, seed);
    qp.Validate();
    RiccatiIpmSolver solver;
    const OcpQpSolution sol = solver.Solve(qp);
    ASSERT_EQ(sol.status, QpStatus::kSolved) << QpStatusName(sol.status);
    ExpectSameSolution(sol, DenseSolve(qp, {}), 1e-9);
    EXPECT_NEAR(sol.objective, OcpQpObjective(qp, sol.x, sol.u), 1e-12);
  }
}

// The same with the MPC structure (eliminated v, substituted tau_prev) but
// no bounds: checks the Schur complement and substitution paths.
TEST(RiccatiIpmTest, UnconstrainedMpcStructureMatchesDenseKkt) {
  OcpQp qp = MakeMpcShapedQp(2, 10, 7);
  for (int k = 0; k <= qp.N; ++k) {
    qp.lbu[k].setConstant(-kInf);
    qp.ubu[k].setConstant(kInf);
    qp.lg[k].setConstant(-kInf);
    qp.ug[k].setConstant(kInf);
  }
  RiccatiIpmSolver solver;
  const OcpQpSolution sol = solver.Solve(qp);
  ASSERT_EQ(sol.status, QpStatus::kSolved) << QpStatusName(sol.status);
  EXPECT_EQ(solver.last_structure().eliminated_inputs, 4);
  EXPECT_EQ(solver.last_structure().substituted_states, 2);
  EXPECT_EQ(solver.last_structure().a_cols, 4);
  // Weights span 0.02 .. 1.8e8: the dense LU loses ~cond digits, so 1e-7.
  ExpectSameSolution(sol, DenseSolve(qp, {}), 1e-7);
}

// The fixed-size kernels (2- and 7-joint MPC shapes) against the
// dynamic-size ones on the same QPs, on the portable path: the same
// algorithm with products summed in another order, so the answers agree to
// rounding, and each path is deterministic (the same QP twice gives
// bit-identical output). The AVX2 path's fixed kernels (fused multiply-
// adds throughout) take the same iterations to the same objective; their
// inputs move along the cost's flat directions by more than 1e-9
// (RiccatiIpmTest.KernelPathsAgreeAndEachRepeatsItsBits compares the two
// paths).
TEST(RiccatiIpmTest, FixedKernelsMatchDynamicKernels) {
  for (int m : {2, 7}) {
    for (uint64_t seed : {51u, 52u}) {
      const OcpQp qp = MakeMpcShapedQp(m, 50, seed);
      RiccatiIpmSolver fixed, dynamic;
      fixed.set_kernel_isa(KernelIsa::kPortable);
      dynamic.set_kernel_isa(KernelIsa::kPortable);
      dynamic.set_fixed_kernels(false);
      if (CpuHasAvx2Fma()) {
        RiccatiIpmSolver avx2;
        avx2.set_kernel_isa(KernelIsa::kAvx2Fma);
        const OcpQpSolution c = avx2.Solve(qp), d = dynamic.Solve(qp);
        EXPECT_EQ(avx2.last_structure().fixed_kernel_nx, 3 * m);
        EXPECT_EQ(c.iterations, d.iterations) << "m=" << m << " seed=" << seed;
        EXPECT_LE(std::abs(c.objective - d.objective),
                  1e-12 * std::max(1.0, std::abs(d.objective)))
            << "m=" << m << " seed=" << seed;
        dynamic.Reset();
      }
      const OcpQpSolution a = fixed.Solve(qp);
      const OcpQpSolution b = dynamic.Solve(qp);
      EXPECT_EQ(fixed.last_structure().fixed_kernel_nx, 3 * m);
      EXPECT_EQ(dynamic.last_structure().fixed_kernel_nx, 0);
      // From kIdentityRowsFromSize on, the kernel skips B's identity rows
      // (tau_prev' = a).
      EXPECT_EQ(fixed.last_structure().identity_b_rows,
                m >= riccati::kIdentityRowsFromSize ? m : 0);
      EXPECT_EQ(dynamic.last_structure().identity_b_rows, 0);
      ASSERT_EQ(a.status, QpStatus::kSolved);
      ASSERT_EQ(b.status, QpStatus::kSolved);
      EXPECT_EQ(a.iterations, b.iterations) << "m=" << m << " seed=" << seed;
      const double ps = std::max(1.0, MaxAbs(b.pi));
      ExpectSameAnswer(a, b, 1e-9, 1e-9, "m=" + std::to_string(m));
      EXPECT_LE(MaxDiff(a.pi, b.pi), 1e-7 * ps) << "m=" << m;
      RiccatiIpmSolver again;
      again.set_kernel_isa(KernelIsa::kPortable);
      const OcpQpSolution c = again.Solve(qp);
      for (int k = 0; k <= qp.N; ++k) {
        EXPECT_TRUE(c.x[k] == a.x[k]) << "not deterministic, k=" << k;
      }
      EXPECT_EQ(c.objective, a.objective);
    }
  }
}

// Every size of the kernel table solves its QPs with its own fixed kernel:
// the same iterations and objective as the dynamic kernel and a small KKT
// residual. Not the inputs to 1e-9 as above: along the cost's flat input
// directions the two kernels' rounding moves them by up to 1e-8 at some
// sizes (m = 5, 6 here).
TEST(RiccatiIpmTest, EveryFixedSizeSolves) {
  for (int m = 1; m <= riccati::kMaxFixedSize; ++m) {
    const OcpQp qp = MakeMpcShapedQp(m, 50, 51u);
    RiccatiIpmSolver fixed, dynamic;
    dynamic.set_fixed_kernels(false);
    const OcpQpSolution a = fixed.Solve(qp);
    const OcpQpSolution b = dynamic.Solve(qp);
    EXPECT_EQ(fixed.last_structure().fixed_kernel_nx, 3 * m) << "m=" << m;
    EXPECT_EQ(fixed.last_structure().identity_b_rows,
              m >= riccati::kIdentityRowsFromSize ? m : 0)
        << "m=" << m;
    ASSERT_EQ(a.status, QpStatus::kSolved) << "m=" << m;
    ASSERT_EQ(b.status, QpStatus::kSolved) << "m=" << m;
    EXPECT_EQ(a.iterations, b.iterations) << "m=" << m;
    EXPECT_LE(std::abs(a.objective - b.objective),
              1e-12 * std::max(1.0, std::abs(b.objective)))
        << "m=" << m;
    ExpectKktSmall(qp, a);
  }
}

// B's torque-history rows no longer the identity (an extra coupling of
// tau_prev_1 into tau_prev_0, the same in A's substituted column so the
// substitution still holds): the 7-joint fixed kernel must fall back to the
// full B'P and still agree with the dynamic kernels.
TEST(RiccatiIpmTest, FixedKernelWithoutIdentityRowsMatchesDynamic) {
  const int m = 7;
  OcpQp qp = MakeMpcShapedQp(m, 50, 71u);
  for (int k = 0; k < qp.N; ++k) {
    qp.B[k](2 * m, 1) = 0.5;          // row tau_prev_0, column dtau_1
    qp.A[k](2 * m, 2 * m + 1) = 0.5;  // row tau_prev_0, column tau_prev_1
  }
  qp.Validate();
  RiccatiIpmSolver fixed, dynamic;
  dynamic.set_fixed_kernels(false);
  const OcpQpSolution a = fixed.Solve(qp);
  const OcpQpSolution b = dynamic.Solve(qp);
  EXPECT_EQ(fixed.last_structure().fixed_kernel_nx, 3 * m);
  EXPECT_EQ(fixed.last_structure().substituted_states, m);
  EXPECT_EQ(fixed.last_structure().identity_b_rows, 0);
  ASSERT_EQ(a.status, QpStatus::kSolved) << QpStatusName(a.status);
  ASSERT_EQ(b.status, QpStatus::kSolved) << QpStatusName(b.status);
  ExpectKktSmall(qp, a);
  ExpectSameAnswer(a, b, 1e-9, 1e-9, "m=" + std::to_string(m));
}

// Every size of the kernel table is found by its dimensions and dispatches
// to its own sizes; any other dimensions get the dynamic kernel (id 0),
// among them the constraint MPC's (its kept slacks make nu_kept 4 at nx 6).
TEST(RiccatiKernelTest, DispatchPicksBySize) {
  for (int n = 1; n <= riccati::kMaxFixedSize; ++n) {
    EXPECT_EQ(riccati::FindKernel(3 * n, n, 2 * n, 2 * n), n) << "n=" << n;
    const auto dims = riccati::WithKernel(n, [](auto s) {
      using S = decltype(s);
      return riccati::KernelDims{S::kNx, S::kNu, S::kNr, S::kNc};
    });
    EXPECT_TRUE(dims == riccati::FamilyDims(n)) << "n=" << n;
    EXPECT_EQ(riccati::KernelSkipsIdentityRows(n),
              n >= riccati::kIdentityRowsFromSize)
        << "n=" << n;
  }
  const int beyond = riccati::kMaxFixedSize + 1;
  EXPECT_EQ(riccati::FindKernel(3 * beyond, beyond, 2 * beyond, 2 * beyond), 0);
  EXPECT_EQ(riccati::FindKernel(6, 4, 4, 4), 0);
  EXPECT_EQ(riccati::FindKernel(6, 2, 4, 3), 0);
  EXPECT_EQ(riccati::FindKernel(9, 3, 6, 4), 0);
  EXPECT_EQ(riccati::FindKernel(0, 0, 0, 0), 0);
  EXPECT_EQ(riccati::WithKernel(0, [](auto s) { return decltype(s)::kNx; }),
            Eigen::Dynamic);
  EXPECT_FALSE(riccati::KernelSkipsIdentityRows(0));
}

// The solver picks its kernel from the dimensions it is given: every size
// up to kMaxFixedSize moved joints has a fixed kernel, a larger one has
// none (the dynamic one, so turning fixed kernels off changes nothing, bit
// for bit); where a fixed kernel runs, it agrees with the dynamic one to
// rounding.
TEST(RiccatiKernelTest, FixedOrDynamicFromTheDimensions) {
  for (int m : {1, 3, 5, riccati::kMaxFixedSize + 1}) {
    const OcpQp qp = MakeMpcShapedQp(m, 50, 57u);
    RiccatiIpmSolver fixed, dynamic;
    dynamic.set_fixed_kernels(false);
    const OcpQpSolution a = fixed.Solve(qp);
    const OcpQpSolution b = dynamic.Solve(qp);
    ASSERT_EQ(a.status, QpStatus::kSolved) << "m=" << m;
    ASSERT_EQ(b.status, QpStatus::kSolved) << "m=" << m;
    const bool has_fixed = m <= riccati::kMaxFixedSize;
    EXPECT_EQ(fixed.last_structure().fixed_kernel_nx, has_fixed ? 3 * m : 0);
    EXPECT_EQ(dynamic.last_structure().fixed_kernel_nx, 0);
    if (has_fixed) {
      EXPECT_LE(std::abs(a.objective - b.objective),
                1e-12 * std::max(1.0, std::abs(b.objective)))
          << "m=" << m;
      ExpectSameAnswer(a, b, 1e-9, 1e-9, "m=" + std::to_string(m));
    } else {
      ExpectBitIdentical(a, b, "m=" + std::to_string(m));
    }
  }
}

}  // namespace
}  // namespace ortholab
