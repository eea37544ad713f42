// OcpQp: shape validation, objective and the KKT residuals (and with them
// the multiplier sign convention documented in ocp_qp.cc).
#include "qp/ocp_qp.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "qp_test_problems.h"

namespace ortholab {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string ValidateError(const OcpQp& qp) {
  try {
    qp.Validate();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

OcpQpSolution ScalarSolution(const OcpQp& qp, double u0, double x1,
                             double pi0) {
  OcpQpSolution s = ZeroSolution(qp);
  s.u[0] << u0;
  s.x[1] << x1;
  s.pi[0] << pi0;
  return s;
}

double MaxResidual(const KktResiduals& r) {
  return std::max({r.stationarity, r.equality, r.inequality, r.complementarity,
                   r.dual_sign});
}

// The largest KKT residual of ScalarSolution(qp, u0, x1, pi0) with the
// multipliers `set_lam` writes.
double MaxResidualAt(const OcpQp& qp, double u0, double x1, double pi0,
                     const std::function<void(OcpQpSolution*)>& set_lam) {
  OcpQpSolution s = ScalarSolution(qp, u0, x1, pi0);
  set_lam(&s);
  return MaxResidual(ComputeKktResiduals(qp, s));
}

TEST(OcpQpTest, ResizeGivesAValidProblemWithInfiniteBounds) {
  OcpQp qp;
  qp.Resize(3, 4, 2, 1);
  EXPECT_NO_THROW(qp.Validate());
  EXPECT_EQ(qp.A.size(), 3u);
  EXPECT_EQ(qp.Q.size(), 4u);
  EXPECT_EQ(qp.C[2].rows(), 1);
  EXPECT_EQ(qp.C[2].cols(), 4);
  EXPECT_EQ(qp.lbu[1](1), -kInf);
  EXPECT_EQ(qp.ug[3](0), kInf);
  EXPECT_THROW(qp.Resize(0, 4, 2, 1), std::invalid_argument);
}

TEST(OcpQpTest, ValidateNamesTheMemberAndTheShapes) {
  OcpQp qp;
  qp.Resize(5, 6, 2, 0);
  qp.B[3] = Eigen::MatrixXd::Zero(6, 3);
  EXPECT_EQ(ValidateError(qp), "OcpQp.B[3]: expected 6x2, got 6x3");

  qp.Resize(5, 6, 2, 0);
  qp.q[4] = Eigen::VectorXd::Zero(5);
  EXPECT_EQ(ValidateError(qp), "OcpQp.q[4]: expected 6, got 5");

  qp.Resize(5, 6, 2, 0);
  qp.A.pop_back();
  EXPECT_EQ(ValidateError(qp), "OcpQp.A: expected 5 entries, got 4");

  qp.Resize(5, 6, 2, 0);
  qp.x0 = Eigen::VectorXd::Zero(2);
  EXPECT_EQ(ValidateError(qp), "OcpQp.x0: expected 6, got 2");
}

TEST(OcpQpTest, ValidateRejectsCrossedBoundsAndBadValues) {
  OcpQp qp;
  qp.Resize(4, 3, 2, 1);
  qp.lbu[2](1) = 3;
  qp.ubu[2](1) = 1;
  EXPECT_EQ(ValidateError(qp),
            "OcpQp.lbu[2](1): lower bound 3 > upper bound 1");

  qp.Resize(4, 3, 2, 1);
  qp.lg[4](0) = kInf;
  EXPECT_EQ(ValidateError(qp), "OcpQp.lg[4](0): lower bound is +inf");

  qp.Resize(4, 3, 2, 1);
  qp.ubx[1](2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ValidateError(qp), "OcpQp.ubx[1](2): upper bound is NaN");

  qp.Resize(4, 3, 2, 1);
  qp.A[1](0, 0) = kInf;
  EXPECT_EQ(ValidateError(qp), "OcpQp.A[1]: has a non-finite entry");

  qp.Resize(4, 3, 2, 1);
  qp.Q[2](0, 1) = 1.0;
  EXPECT_NE(ValidateError(qp).find("OcpQp.Q[2]: not symmetric"),
            std::string::npos);
}

// changed.same_dynamics is a promise Validate checks: every stage's A and
// B bitwise stage 0's (a -0.0 for a 0.0 breaks it too).
TEST(OcpQpTest, ValidateChecksTheSameDynamicsPromise) {
  OcpQp qp;
  qp.Resize(4, 3, 2, 1);
  for (int k = 0; k < qp.N; ++k) {
    qp.A[k] << 1.0, 0.1, 0.0, 0.0, 1.0, 0.1, 0.0, 0.0, 1.0;
    qp.B[k] << 0.0, 0.0, 0.1, 0.0, 0.0, 0.1;
  }
  qp.changed.same_dynamics = true;
  EXPECT_EQ(ValidateError(qp), "");
  qp.B[3](0, 1) = -0.0;
  EXPECT_EQ(ValidateError(qp),
            "OcpQp.B[3]: differs from stage 0's, but changed.same_dynamics "
            "says it does not");
  qp.B[3](0, 1) = 0.0;
  qp.A[2](1, 1) = std::nextafter(1.0, 2.0);
  EXPECT_NE(ValidateError(qp).find("OcpQp.A[2]: differs"), std::string::npos);
  // Without the promise, stages may differ.
  qp.changed.same_dynamics = false;
  EXPECT_EQ(ValidateError(qp), "");
}

TEST(OcpQpTest, ValidateIgnoresTheUnusedEntries) {
  // lbx/ubx at k = 0 and every u-related entry at k = N are documented as
  // ignored: garbage there must not be rejected.
  OcpQp qp;
  qp.Resize(2, 2, 1, 1);
  qp.lbx[0] << 5, 5;
  qp.ubx[0] << -5, -5;
  qp.lbu[2] << 1;
  qp.ubu[2] << -1;
  qp.R[2] = Eigen::MatrixXd::Zero(3, 3);
  qp.D[2] = Eigen::MatrixXd::Zero(7, 7);
  EXPECT_NO_THROW(qp.Validate());
}

TEST(OcpQpTest, QpStatusNames) {
  EXPECT_STREQ(QpStatusName(QpStatus::kSolved), "solved");
  EXPECT_STREQ(QpStatusName(QpStatus::kMaxIterations), "max_iterations");
  EXPECT_STREQ(QpStatusName(QpStatus::kInfeasible), "infeasible");
  EXPECT_STREQ(QpStatusName(QpStatus::kNumericalError), "numerical_error");
}

TEST(OcpQpTest, ObjectiveMatchesAHandComputedValue) {
  OcpQp qp;
  qp.Resize(1, 2, 1, 0);
  qp.Q[0] << 2, 0, 0, 4;
  qp.S[0] << 1, -1;
  qp.R[0] << 6;
  qp.q[0] << 1, 1;
  qp.r[0] << -2;
  qp.Q[1] << 1, 0.5, 0.5, 1;
  qp.q[1] << 0, 3;
  std::vector<Eigen::VectorXd> x = {Eigen::Vector2d(1, 2),
                                    Eigen::Vector2d(-1, 1)};
  std::vector<Eigen::VectorXd> u = {Eigen::VectorXd::Constant(1, 3)};
  // Stage 0: 1/2 (2 + 16) + 3 (1 - 2) + 1/2 * 6 * 9 + (1 + 2) - 6 = 30.
  // Stage 1: 1/2 (1 - 1 + 1) + 3 = 3.5.
  EXPECT_DOUBLE_EQ(OcpQpObjective(qp, x, u), 33.5);
  EXPECT_THROW(OcpQpObjective(qp, {x[0]}, u), std::invalid_argument);
}

TEST(OcpQpTest, KktResidualsVanishAtTheUnconstrainedOptimum) {
  const OcpQp qp = ScalarTestQp();
  const KktResiduals r =
      ComputeKktResiduals(qp, ScalarSolution(qp, -0.5, 0.5, 0.5));
  EXPECT_EQ(MaxResidual(r), 0.0);  // exact in binary floating point
}

TEST(OcpQpTest, KktResidualsAtAnActiveLowerInputBound) {
  // u0 >= -1/4 is active: u0 = -1/4, x1 = 3/4, pi0 = Q x1 = 3/4 and
  // dL/du0 = u0 + pi0 - lam_lbu = 0 gives lam_lbu = 1/2 (>= 0).
  OcpQp qp = ScalarTestQp();
  qp.lbu[0] << -0.25;
  OcpQpSolution s = ScalarSolution(qp, -0.25, 0.75, 0.75);
  s.lam_lbu[0] << 0.5;
  EXPECT_EQ(MaxResidual(ComputeKktResiduals(qp, s)), 0.0);

  // The same multiplier on the (infinite) upper side contributes nothing
  // to L: stationarity misses the 1/2 and complementarity reports it.
  s.lam_lbu[0] << 0.0;
  s.lam_ubu[0] << 0.5;
  KktResiduals wrong = ComputeKktResiduals(qp, s);
  EXPECT_DOUBLE_EQ(wrong.stationarity, 0.5);
  EXPECT_DOUBLE_EQ(wrong.complementarity, 0.5);

  // With a finite upper bound u0 <= 1 it enters L with the opposite sign:
  // dL/du0 = -1/4 + 3/4 + 1/2 = 1, and lam * slack = 1/2 * 5/4.
  qp.ubu[0] << 1.0;
  wrong = ComputeKktResiduals(qp, s);
  EXPECT_DOUBLE_EQ(wrong.stationarity, 1.0);
  EXPECT_DOUBLE_EQ(wrong.complementarity, 0.625);
}

TEST(OcpQpTest, KktResidualsAtAnActiveUpperGeneralRow) {
  // C_1 x1 <= 0.3 active: x1 = 0.3, u0 = -0.7, pi0 = -u0 = 0.7 and
  // dL/dx1 = x1 - pi0 + lam_ug = 0 gives lam_ug = 0.4.
  OcpQp qp = ScalarTestQp(1);
  qp.C[1] << 1.0;
  qp.ug[1] << 0.3;
  EXPECT_LT(MaxResidualAt(qp, -0.7, 0.3, 0.7,
                          [](OcpQpSolution* s) { s->lam_ug[1] << 0.4; }),
            1e-15);
}

TEST(OcpQpTest, KktResidualsAtAnActiveStateBound) {
  // x1 >= 0.8: u0 = -0.2, pi0 = 0.2, dL/dx1 = x1 - pi0 - lam_lbx = 0 gives
  // lam_lbx = 0.6.
  OcpQp qp = ScalarTestQp();
  qp.lbx[1] << 0.8;
  EXPECT_LT(MaxResidualAt(qp, -0.2, 0.8, 0.2,
                          [](OcpQpSolution* s) { s->lam_lbx[1] << 0.6; }),
            1e-15);
}

TEST(OcpQpTest, KktResidualsMeasureEachKindOfError) {
  OcpQp qp = ScalarTestQp();
  qp.ubu[0] << 0.0;  // inactive at the optimum
  // Perturbed input with the states kept on the dynamics: only
  // stationarity is off, by R du + B dpi = 0.1.
  OcpQpSolution s = ScalarSolution(qp, -0.4, 0.6, 0.5);
  KktResiduals r = ComputeKktResiduals(qp, s);
  EXPECT_NEAR(r.stationarity, 0.1, 1e-15);
  EXPECT_EQ(r.equality, 0.0);

  s = ScalarSolution(qp, -0.5, 0.6, 0.5);  // off the dynamics by 0.1
  EXPECT_NEAR(ComputeKktResiduals(qp, s).equality, 0.1, 1e-15);

  s = ScalarSolution(qp, 0.25, 1.25, 0.5);  // violates u0 <= 0 by 0.25
  EXPECT_DOUBLE_EQ(ComputeKktResiduals(qp, s).inequality, 0.25);

  s = ScalarSolution(qp, -0.5, 0.5, 0.5);
  s.lam_ubu[0] << -0.125;  // wrong sign, and lam * slack = 0.0625
  r = ComputeKktResiduals(qp, s);
  EXPECT_DOUBLE_EQ(r.dual_sign, 0.125);
  EXPECT_DOUBLE_EQ(r.complementarity, 0.0625);

  s = ScalarSolution(qp, -0.5, 0.5, 0.5);
  s.x[0] << 2.0;  // x[0] must equal x0
  EXPECT_GE(ComputeKktResiduals(qp, s).equality, 1.0);

  s.u.clear();
  EXPECT_THROW(ComputeKktResiduals(qp, s), std::invalid_argument);
}

// A random equality-only problem with every cost term, solved by one dense
// KKT system written independently of the stage form: the residuals must
// vanish to rounding, which ties the sign of pi to the documented L.
TEST(OcpQpTest, KktResidualsVanishAtADenseKktSolution) {
  std::mt19937 rng(7);
  const OcpQp qp = RandomCoupledLq(4, 3, 2, 1.0, &rng);
  OcpQpSolution s = DenseKktSolution(qp);
  // Entries are O(1..10) and K is well conditioned for this seed: rounding
  // leaves residuals near 1e-13; 1e-9 leaves room without hiding a sign
  // error (which would give O(1) residuals).
  const KktResiduals r = ComputeKktResiduals(qp, s);
  EXPECT_LT(r.stationarity, 1e-9);
  EXPECT_LT(r.equality, 1e-9);

  // Flipping the sign of pi, the other common convention, is caught.
  for (auto& p : s.pi) p = -p;
  EXPECT_GT(ComputeKktResiduals(qp, s).stationarity, 1e-2);
}

}  // namespace
}  // namespace ortholab
