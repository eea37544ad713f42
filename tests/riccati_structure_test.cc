// Structure detection and row building: stages shared only when equal,
// and soft constraints given explicitly (OcpQp::soft) against the same
// slacks packed into the inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "mpc_shaped_qp.h"
#include "qp/riccati_ipm.h"
#include "riccati_test_util.h"

namespace ortholab {
namespace {

// Stage-invariant A, B and costs share one reduced copy; a QP where one
// stage differs must not reuse the others' copy.
TEST(RiccatiIpmTest, StageThatDiffersIsNotShared) {
  for (int m : {2, 7}) {
    OcpQp qp = MakeMpcShapedQp(m, 20, 61u);
    qp.A[7].topLeftCorner(2 * m, 2 * m) *= 1.01;
    qp.B[12].topRows(2 * m) *= 0.99;
    qp.Q[3].diagonal().head(m) *= 2.0;
    RiccatiIpmSolver solver;
    const OcpQpSolution sol = solver.Solve(qp);
    ASSERT_EQ(sol.status, QpStatus::kSolved) << "m=" << m;
    ExpectKktSmall(qp, sol);
    RiccatiIpmSolver dynamic;
    dynamic.set_fixed_kernels(false);
    const OcpQpSolution ref = dynamic.Solve(qp);
    ASSERT_EQ(ref.status, QpStatus::kSolved);
    EXPECT_LE(MaxDiff(sol.u, ref.u), 1e-9 * std::max(1.0, MaxAbs(ref.u)));
  }
}

// changed.same_dynamics: the solver shares stage 0's A and B without
// reading the other stages, and answers bit for bit what comparing every
// stage gives. Warm solves (a cold start propagates every stage's
// dynamics) with a changed A and B behind the promise still answer the
// declared QP.
TEST(RiccatiIpmTest, DeclaredSameDynamicsReadsStageZeroBitForBit) {
  for (int m : {2, 7}) {
    const MpcShapedQpGenerator gen(m, 50, 53);
    RiccatiIpmSolver compared, shared;
    Eigen::VectorXd x0 = gen.initial_state();
    for (int step = 0; step < 20; ++step) {
      const std::string where =
          "m=" + std::to_string(m) + " step " + std::to_string(step);
      const OcpQp plain = gen.Make(step, x0);
      const OcpQpSolution want = compared.Solve(plain);
      ASSERT_EQ(want.status, QpStatus::kSolved) << where;
      OcpQp promised = plain;
      promised.changed.same_dynamics = true;
      ASSERT_NO_THROW(promised.Validate()) << where;
      if (step > 0) {
        promised.changed.hessian = promised.changed.constraints = false;
        promised.A[7].topLeftCorner(2 * m, 2 * m) *= 1.01;
        promised.B[30].topRows(2 * m) *= 0.99;
      }
      ExpectBitIdentical(want, shared.Solve(promised), where);
      x0 = gen.Step(x0, want.u[0]);
    }
  }
}

// The generator's QP with one soft constraint per end-effector row (rows
// m, m + 1: upper bounds), the bounds moved by `shift_m` (negative: the
// slack must open) and the MPC's slack weights; like the MPC's, the
// terminal stage has no output row.
OcpQp SoftEndEffectorQp(int m, uint64_t seed, double shift_m) {
  OcpQp qp = MakeMpcShapedQp(m, 50, seed);
  for (int k = 0; k < qp.N; ++k) qp.ug[k].tail(2).array() += shift_m;
  qp.ug[qp.N].tail(2).setConstant(kInf);  // the terminal stage has no slack
  for (int row : {m, m + 1}) {
    OcpQpSoftConstraint c;
    c.upper_rows = {row};
    c.Z = 1e12;
    c.z = 1e9;
    qp.soft.push_back(c);
  }
  qp.Validate();
  return qp;
}

// A soft constraint's slack carries a penalty far above the tracking
// weights (the MPC's L2 weight is 1e12 against 1e8); an unused slack of
// that weight must not change how well the rest of the QP is solved.
TEST(RiccatiIpmTest, HeavySlackPenaltyKeepsTheTrackingAccuracy) {
  for (int m : {2, 7}) {
    const OcpQp qp = MakeMpcShapedQp(m, 50, 11u);
    OcpQp soft = qp;
    soft.soft = {{{}, {}, 1e12, 1e9}};  // relaxes no row
    soft.Validate();
    RiccatiIpmSolver plain_solver, soft_solver;
    const OcpQpSolution plain = plain_solver.Solve(qp);
    const OcpQpSolution with_slack = soft_solver.Solve(soft);
    ASSERT_EQ(plain.status, QpStatus::kSolved);
    ASSERT_EQ(with_slack.status, QpStatus::kSolved);
    // A slack that relaxes nothing is eliminated like the virtual state.
    EXPECT_EQ(soft_solver.last_structure().eliminated_inputs,
              plain_solver.last_structure().eliminated_inputs + 1);
    ASSERT_EQ(with_slack.s.size(), static_cast<size_t>(qp.N));
    double slack = 0.0;
    for (int k = 0; k < qp.N; ++k) {
      ASSERT_EQ(with_slack.s[k].size(), 1) << "k=" << k;
      ASSERT_EQ(with_slack.u[k].size(), qp.nu) << "k=" << k;
      slack = std::max(slack, with_slack.s[k](0));
    }
    // The slack stays at zero and the optimum is the same. (x and u are
    // compared through the objective: with torque weights 0.02 against state
    // weights 1e8 the cost is nearly flat along some directions, so two
    // correct solves differ there.)
    EXPECT_LT(slack, 1e-6) << "m=" << m;
    EXPECT_LT(std::fabs(with_slack.objective - plain.objective),
              1e-7 * std::max(1.0, std::fabs(plain.objective)))
        << "m=" << m;
  }
}

// Soft constraints given in OcpQp::soft are solved in the same arithmetic
// as the same slacks packed into the inputs (PackSoftConstraints): bit for
// bit, cold and warm, with the bounds loose (slacks zero) and tight (the
// slacks open). The slacks and their multipliers come back on their own.
TEST(RiccatiIpmTest, ExplicitSoftConstraintsMatchPackedSlacks) {
  for (int m : {2, 7}) {
    for (double shift_m : {0.0, -0.1}) {
      const OcpQp qp = SoftEndEffectorQp(m, 23u, shift_m);
      const OcpQp packed = PackSoftConstraints(qp);
      EXPECT_EQ(packed.nu, qp.nu + 2);
      EXPECT_TRUE(packed.soft.empty());
      RiccatiIpmSolver native, reference;
      for (int pass = 0; pass < 2; ++pass) {  // cold, then warm-started
        const std::string what = "m=" + std::to_string(m) +
                                 " shift=" + std::to_string(shift_m) +
                                 " pass=" + std::to_string(pass);
        const OcpQpSolution a = native.Solve(qp);
        OcpQpSolution b = reference.Solve(packed);
        ASSERT_EQ(a.status, QpStatus::kSolved) << what;
        EXPECT_EQ(native.last_structure().warm_started, pass == 1);
        EXPECT_EQ(native.last_structure().eliminated_inputs,
                  reference.last_structure().eliminated_inputs);
        ExpectKktSmall(qp, a);
        SplitPackedSolution(qp, &b);
        ExpectBitIdentical(a, b, what);
        ASSERT_EQ(a.s.size(), b.s.size()) << what;
        double slack = 0.0;
        for (size_t k = 0; k < a.s.size(); ++k) {
          EXPECT_TRUE(a.s[k] == b.s[k]) << what << " s[" << k << "]";
          EXPECT_TRUE(a.lam_s[k] == b.lam_s[k])
              << what << " lam_s[" << k << "]";
          slack = std::max(slack, a.s[k].maxCoeff());
        }
        if (shift_m < 0.0) {
          EXPECT_GT(slack, 1e-3) << what;
        } else {
          EXPECT_LT(slack, 1e-6) << what;
        }
      }
    }
  }
}

TEST(OcpQpTest, SoftConstraintsAreValidated) {
  OcpQp qp = MakeMpcShapedQp(2, 5, 1u);
  qp.soft = {{{qp.ng}, {}, 1.0, 0.0}};
  try {
    qp.Validate();
    FAIL() << "accepted a row outside 0..ng-1";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("OcpQp.soft[0]"), std::string::npos)
        << e.what();
  }
  qp.soft = {{{0}, {}, -1.0, 0.0}};
  EXPECT_THROW(qp.Validate(), std::invalid_argument);
  qp.soft = {{{0}, {}, 1.0, std::numeric_limits<double>::infinity()}};
  EXPECT_THROW(qp.Validate(), std::invalid_argument);
  qp.soft = {{{0}, {1}, 1.0, 2.0}};
  EXPECT_NO_THROW(qp.Validate());
  qp.Resize(5, qp.nx, qp.nu, qp.ng);
  EXPECT_TRUE(qp.soft.empty());
}

}  // namespace
}  // namespace ortholab
