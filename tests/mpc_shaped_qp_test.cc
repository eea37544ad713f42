// The MPC-shaped QP generator: valid, deterministic, the documented
// structure, and a plant step consistent with the QP's dynamics.
#include "mpc_shaped_qp.h"

#include <gtest/gtest.h>

#include <cmath>

namespace ortholab {
namespace {

TEST(MpcShapedQpTest, ShapesAndValidity) {
  for (int m : {2, 7}) {
    const OcpQp qp = MakeMpcShapedQp(m, 50, 1);
    EXPECT_NO_THROW(qp.Validate());
    EXPECT_EQ(qp.nx, 3 * m);
    EXPECT_EQ(qp.nu, 3 * m);
    EXPECT_EQ(qp.ng, m + 2);
    EXPECT_EQ(qp.N, 50);
  }
  EXPECT_THROW(MpcShapedQpGenerator(0, 50, 1), std::invalid_argument);
}

TEST(MpcShapedQpTest, DeterministicPerSeed) {
  const OcpQp a = MakeMpcShapedQp(2, 10, 5), b = MakeMpcShapedQp(2, 10, 5);
  const OcpQp c = MakeMpcShapedQp(2, 10, 6);
  EXPECT_EQ(a.A[3], b.A[3]);
  EXPECT_EQ(a.r[4], b.r[4]);
  EXPECT_NE(a.A[3], c.A[3]);
}

TEST(MpcShapedQpTest, VirtualStateOnlyInCostAndTauPrevIntegrates) {
  const int m = 3;
  const OcpQp qp = MakeMpcShapedQp(m, 5, 2);
  for (int k = 0; k < qp.N; ++k) {
    // v has zero columns in B and D, diagonal R.
    EXPECT_TRUE(qp.B[k].rightCols(2 * m).isZero(0.0));
    EXPECT_TRUE(qp.D[k].rightCols(2 * m).isZero(0.0));
    const Eigen::MatrixXd rv = qp.R[k].bottomRightCorner(2 * m, 2 * m);
    EXPECT_TRUE(Eigen::MatrixXd(rv.diagonal().asDiagonal()) == rv);
    // tau_prev' = tau_prev + dtau: its A column equals the dtau column of B.
    EXPECT_EQ(Eigen::MatrixXd(qp.A[k].rightCols(m)),
              Eigen::MatrixXd(qp.B[k].leftCols(m)));
    // dt = 1 ms: q' - q = dt qd + O(dt^2).
    EXPECT_DOUBLE_EQ(qp.A[k](0, m), 1e-3);
  }
}

TEST(MpcShapedQpTest, StepFollowsTheDynamicsAndReferenceShifts) {
  MpcShapedQpGenerator gen(2, 10, 3);
  const Eigen::VectorXd x0 = gen.initial_state();
  const OcpQp qp0 = gen.Make(0, x0), qp1 = gen.Make(1, x0);
  Eigen::VectorXd u = Eigen::VectorXd::Constant(6, 0.3);
  EXPECT_TRUE(
      gen.Step(x0, u).isApprox(qp0.A[0] * x0 + qp0.B[0] * u + qp0.b[0]));
  // Step 1's reference at stage k is step 0's at stage k + 1.
  EXPECT_TRUE(qp1.r[3].isApprox(qp0.r[4]));
}

}  // namespace
}  // namespace ortholab
