#include "model/linearize.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "experiment/runner.h"
#include "linearize_test_util.h"
#include "plant/plant.h"
#include "test_models.h"
#include "xmate_start.h"

namespace ortholab::testing {
namespace {

struct Selection {
  const char* label;
  std::vector<int> joints, actuators;
};

class StirlingSelectionTest
    : public ::testing::TestWithParam<std::tuple<Selection, const char*>> {};

// MuJoCo 2.2.2's mjd_transitionFD skips the position (velocity) stage for
// velocity (control) perturbations also under RK4, whose inner stages
// overwrite those results: its qvel and ctrl columns are then not the
// derivative of mj_step (they differ by ~1e-4 here while the qpos columns
// agree to the bit). The reference for those columns under RK4 is the
// plain finite difference of mj_step.
bool MujocoFDIsValid(const std::string& integrator) {
  return integrator != "RK4";
}

// Same stencil (+-eps, /2 eps) on the same function as MuJoCo: truncation
// errors cancel and what remains is roundoff of forming x +- eps and of the
// difference, a few ulp(|psi| ~ 1) / eps = ~1e-16 / 1e-6 = 1e-10 per entry;
// 1e-8 leaves a factor 100 for the qacc-sized entries (|qd+| ~ 1).
TEST_P(StirlingSelectionTest, MatchesMujocoTransitionFD) {
  const Selection& sel = std::get<0>(GetParam());
  const std::string integrator = std::get<1>(GetParam());
  Arm arm = MakeArm(ArmXml(integrator));
  const mjModel* m = arm.model.get();
  const double eps = 1e-6;
  const int k = static_cast<int>(sel.joints.size());
  StirlingLinearizer lin(m, sel.joints, sel.actuators, -1, {}, {eps});
  const LinearModel& lm =
      lin.Linearize(arm.data.get(), Ctrl(arm.data.get(), sel.actuators));
  Eigen::MatrixXd A, B;
  MujocoJacobians(m, arm.data.get(), eps, sel.joints, sel.actuators, &A, &B);
  // The layout is right: dq+/dqd ~ dt for Euler-type steps.
  EXPECT_NEAR(A(0, k), m->opt.timestep, 0.1 * m->opt.timestep);
  const double diff_q = (lm.A - A).leftCols(k).cwiseAbs().maxCoeff();
  const double diff_qd = (lm.A - A).rightCols(k).cwiseAbs().maxCoeff();
  const double diff_B = (lm.B - B).cwiseAbs().maxCoeff();
  std::printf(
      "[ %s %s ] vs mjd_transitionFD: max |dA| q cols %.3g, qd cols %.3g, "
      "max |dB| %.3g\n",
      sel.label, integrator.c_str(), diff_q, diff_qd, diff_B);
  EXPECT_LT(diff_q, 1e-8) << "A\n" << lm.A << "\nmujoco\n" << A;
  if (MujocoFDIsValid(integrator)) {
    EXPECT_LT(diff_qd, 1e-8) << "A\n" << lm.A << "\nmujoco\n" << A;
    EXPECT_LT(diff_B, 1e-8) << "B\n" << lm.B << "\nmujoco\n" << B;
  }
}

// The default k_s = 1e-4 against a 1e-6 reference: the central difference's
// truncation error is k_s^2 / 6 |psi'''|; psi''' of a step is dt times the
// third derivative of qacc (~1e3 rad/s^2 / rad^3 for this arm's gravity and
// inertia terms), so ~1e-8 / 6 * 1e-3 * 1e3 ~ 2e-9, plus roundoff 1e-16/1e-4.
TEST_P(StirlingSelectionTest, DefaultStepIsAccurate) {
  const Selection& sel = std::get<0>(GetParam());
  const std::string integrator = std::get<1>(GetParam());
  Arm arm = MakeArm(ArmXml(integrator));
  const mjModel* m = arm.model.get();
  StirlingLinearizer lin(m, sel.joints, sel.actuators, -1, {});
  const LinearModel& lm =
      lin.Linearize(arm.data.get(), Ctrl(arm.data.get(), sel.actuators));
  Eigen::MatrixXd A, B;
  if (MujocoFDIsValid(integrator)) {
    MujocoJacobians(m, arm.data.get(), 1e-6, sel.joints, sel.actuators, &A, &B);
  } else {
    PlainJacobians(m, arm.data.get(), 1e-6, sel.joints, sel.actuators, &A, &B);
  }
  const double diff = std::max((lm.A - A).cwiseAbs().maxCoeff(),
                               (lm.B - B).cwiseAbs().maxCoeff());
  std::printf("[ %s %s ] k_s = 1e-4 vs eps = 1e-6: max diff %.3g\n", sel.label,
              integrator.c_str(), diff);
  EXPECT_LT(diff, 1e-7);
}

// Skipping the stages a perturbation leaves alone is the same computation
// as a full mj_step on a fresh copy: equal to the last bits in practice;
// 1e-13 allows a different operation order in MuJoCo's copy paths.
TEST_P(StirlingSelectionTest, StageSkippingEqualsPlainSteps) {
  const Selection& sel = std::get<0>(GetParam());
  Arm arm = MakeArm(ArmXml(std::get<1>(GetParam())));
  const mjModel* m = arm.model.get();
  StirlingLinearizer lin(m, sel.joints, sel.actuators, -1, {});
  const LinearModel& lm =
      lin.Linearize(arm.data.get(), Ctrl(arm.data.get(), sel.actuators));
  Eigen::MatrixXd A, B;
  PlainJacobians(m, arm.data.get(), lin.config().k_s, sel.joints, sel.actuators,
                 &A, &B);
  const double diff = std::max((lm.A - A).cwiseAbs().maxCoeff(),
                               (lm.B - B).cwiseAbs().maxCoeff());
  std::printf("[ %s %s ] skipping vs plain mj_step: max diff %.3g\n", sel.label,
              std::get<1>(GetParam()), diff);
  EXPECT_LE(diff, 1e-13);
  // And the nominal step is the real one.
  Eigen::VectorXd tau = Ctrl(arm.data.get(), sel.actuators);
  Eigen::VectorXd real = StepSelected(
      m, arm.data.get(), sel.joints, sel.actuators, lin.operating_point(), tau);
  EXPECT_EQ((lin.nominal_next() - real).cwiseAbs().maxCoeff(), 0.0);
}

// Eq. 7: w makes the model exact at the operating point (up to the roundoff
// of A x0 + B tau0 with |A x0| ~ 1: 1e-12).
TEST_P(StirlingSelectionTest, AffineTermIsExactAtTheOperatingPoint) {
  const Selection& sel = std::get<0>(GetParam());
  Arm arm = MakeArm(ArmXml(std::get<1>(GetParam())));
  StirlingLinearizer lin(arm.model.get(), sel.joints, sel.actuators, 0, {0, 2});
  Eigen::VectorXd tau = Ctrl(arm.data.get(), sel.actuators);
  const LinearModel& lm = lin.Linearize(arm.data.get(), tau);
  const Eigen::VectorXd& x0 = lin.operating_point();
  EXPECT_LT((lm.A * x0 + lm.B * tau + lm.w - lin.nominal_next())
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
  EXPECT_LT((lm.C * x0 + lm.w_o - lin.nominal_output()).cwiseAbs().maxCoeff(),
            1e-12);
}

// One real step from a perturbed state and torque against the model: the
// first-order terms cancel, the error is the Taylor remainder, O(delta^2):
// halving delta divides it by ~4; at delta = 1e-3 it is ~dt |psi''| delta^2
// ~ 1e-3 * 1e2 * 1e-6 = 1e-7, against 1e-3 * |A| ~ 1e-3 for a wrong model.
TEST_P(StirlingSelectionTest, PredictsAPerturbedStepToSecondOrder) {
  const Selection& sel = std::get<0>(GetParam());
  Arm arm = MakeArm(ArmXml(std::get<1>(GetParam())));
  const mjModel* m = arm.model.get();
  StirlingLinearizer lin(m, sel.joints, sel.actuators, -1, {});
  Eigen::VectorXd tau0 = Ctrl(arm.data.get(), sel.actuators);
  const LinearModel& lm = lin.Linearize(arm.data.get(), tau0);
  const int k = lin.size();
  auto error = [&](double delta) {
    Eigen::VectorXd dxi(2 * k), dtau(k);
    for (int i = 0; i < 2 * k; ++i) dxi(i) = delta * (i % 2 ? -1.0 : 1.0);
    for (int i = 0; i < k; ++i) dtau(i) = delta * (1.0 + i);
    Eigen::VectorXd xi = lin.operating_point() + dxi, tau = tau0 + dtau;
    Eigen::VectorXd real =
        StepSelected(m, arm.data.get(), sel.joints, sel.actuators, xi, tau);
    return (real - (lm.A * xi + lm.B * tau + lm.w)).cwiseAbs().maxCoeff();
  };
  const double e1 = error(1e-3), e2 = error(2e-3);
  std::printf("[ %s %s ] prediction error %.3g (delta 1e-3), %.3g (2e-3)\n",
              sel.label, std::get<1>(GetParam()), e1, e2);
  EXPECT_LT(e1, 1e-6);
  EXPECT_GT(e2 / e1, 3.0);
  EXPECT_LT(e2 / e1, 5.0);
}

INSTANTIATE_TEST_SUITE_P(
    Stirling, StirlingSelectionTest,
    ::testing::Combine(::testing::Values(Selection{"all", {0, 1, 2}, {0, 1, 2}},
                                         Selection{"j3j1", {2, 0}, {2, 0}}),
                       ::testing::Values("Euler", "RK4", "implicit")),
    [](const auto& info) {
      return std::string(std::get<0>(info.param).label) + "_" +
             std::get<1>(info.param);
    });

// The one-sided scheme's state columns against a central eps = 1e-6
// reference: their truncation error is k_s/2 |psi''|, with psi'' ~ dt times
// qacc's second derivative (~1e2-1e3 rad/s^2 per rad^2 here), so ~5e-5 *
// 1e-3 * 1e3 = 5e-5 at k_s = 1e-4, plus roundoff ~1e-16 / 1e-4. B is the
// exact derivative (no truncation): against the central difference of the
// plain step it differs by the difference's own error, ~1e-10 (the
// default-step test's figure).
TEST_P(StirlingSelectionTest, ForwardSchemeMatchesTheDerivative) {
  const Selection& sel = std::get<0>(GetParam());
  const std::string integrator = std::get<1>(GetParam());
  Arm arm = MakeArm(ArmXml(integrator));
  const mjModel* m = arm.model.get();
  StirlingConfig forward;
  forward.scheme = DifferenceScheme::kForward;
  StirlingLinearizer lin(m, sel.joints, sel.actuators, 0, {0, 2}, forward);
  const Eigen::VectorXd tau = Ctrl(arm.data.get(), sel.actuators);
  const LinearModel lm = lin.Linearize(arm.data.get(), tau);
  Eigen::MatrixXd A, B;
  PlainJacobians(m, arm.data.get(), 1e-6, sel.joints, sel.actuators, &A, &B);
  const double diff_A = (lm.A - A).cwiseAbs().maxCoeff();
  const double diff_B = (lm.B - B).cwiseAbs().maxCoeff();
  std::printf(
      "[ %s %s ] forward vs central eps 1e-6: max |dA| %.3g |dB| %.3g\n",
      sel.label, integrator.c_str(), diff_A, diff_B);
  EXPECT_LT(diff_A, 1e-4);
  // Under RK4 and implicit, B is the one-sided difference: psi is linear in
  // tau up to ~1e-10 there (the constraint-free arm), so 1e-8.
  EXPECT_LT(diff_B, integrator == "Euler" ? 1e-9 : 1e-8);
  // Still exact at the operating point, and the same nominal step.
  EXPECT_LT(
      (lm.A * lin.operating_point() + lm.B * tau + lm.w - lin.nominal_next())
          .cwiseAbs()
          .maxCoeff(),
      1e-12);
  StirlingLinearizer central(m, sel.joints, sel.actuators, 0, {0, 2});
  central.Linearize(arm.data.get(), tau);
  EXPECT_EQ(lin.nominal_next(), central.nominal_next());
  EXPECT_EQ(lin.nominal_output(), central.nominal_output());
}

}  // namespace
}  // namespace ortholab::testing
