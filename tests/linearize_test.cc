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
#include "plant/plant.h"
#include "test_models.h"
#include "xmate_start.h"

namespace ortholab {
namespace {

// A 3-link arm with gravity, joint damping and an extra first-order (filter)
// actuator, so the state has an `act` entry that no selected joint owns.
// Contacts are off: the step is smooth in every coordinate.
std::string ArmXml(const std::string& integrator = "Euler",
                   const std::string& joint_extra = "") {
  using testing::JointElements;
  const std::string hinge = R"(type="hinge" axis="0 1 0")";
  return testing::ArmMjcf(
      R"(<option timestep="0.001" gravity="0 0 -9.81" integrator=")" +
          integrator + R"(">
           <flag contact="disable"/>
         </option>
         <default><joint damping="0.3" )" +
          joint_extra + "/></default>",
      {{R"(name="j1" type="hinge" axis="0 0 1")", 0.3, 2},
       {R"(name="j2" )" + hinge, 0.25, 1.5, 0.025},
       {R"(name="j3" damping="0.1" )" + hinge, 0.2, 1, 0.02,
        R"(<site name="ee" pos="0.2 0 0"/>)"}},
      testing::Section(
          "actuator",
          JointElements("motor", {{"m1", "j1"}, {"m2", "j2"}, {"m3", "j3"}}) +
              JointElements("general", {{"aux", "j3",
                                         R"(dyntype="filter" dynprm="0.05" )"
                                         R"(gainprm="0.5")"}})));
}

struct Arm {
  ModelPtr model;
  DataPtr data;
};

// The arm at a generic moving state (no symmetry hides a wrong index).
Arm MakeArm(const std::string& xml) {
  Arm a;
  a.model = LoadModelFromString(xml);
  a.data.reset(mj_makeData(a.model.get()));
  mjData* d = a.data.get();
  const double qpos[] = {0.3, -0.5, 0.8}, qvel[] = {0.2, -0.4, 0.6};
  const double ctrl[] = {0.5, -1.0, 0.3, 0.7};
  for (int i = 0; i < 3; ++i) d->qpos[i] = qpos[i], d->qvel[i] = qvel[i];
  for (int i = 0; i < 4; ++i) d->ctrl[i] = ctrl[i];
  d->act[0] = 0.2;
  d->time = 0.123;
  // A realistic warmstart: the state after a step from here, as in a run.
  mj_forward(a.model.get(), d);
  for (int i = 0; i < 3; ++i) d->qacc_warmstart[i] = d->qacc[i];
  return a;
}

Eigen::VectorXd Ctrl(const mjData* d, const std::vector<int>& actuators) {
  Eigen::VectorXd tau(actuators.size());
  for (size_t i = 0; i < actuators.size(); ++i) tau(i) = d->ctrl[actuators[i]];
  return tau;
}

// MuJoCo's own centered transition Jacobians, restricted to the selected
// joints' dofs (A: [dqpos; dqvel; dact] tangent space) and actuators.
void MujocoJacobians(const mjModel* m, mjData* d, double eps,
                     const std::vector<int>& joints,
                     const std::vector<int>& actuators, Eigen::MatrixXd* A,
                     Eigen::MatrixXd* B) {
  const int nx = 2 * m->nv + m->na, k = static_cast<int>(joints.size());
  std::vector<mjtNum> a(nx * nx), b(nx * m->nu);
  mjd_transitionFD(m, d, eps, 1, a.data(), b.data(), nullptr, nullptr);
  // Row-major: a[row * nx + col].
  std::vector<int> idx;
  for (int j : joints) idx.push_back(m->jnt_dofadr[j]);
  for (int j : joints) idx.push_back(m->nv + m->jnt_dofadr[j]);
  A->resize(2 * k, 2 * k);
  B->resize(2 * k, k);
  for (int r = 0; r < 2 * k; ++r) {
    for (int c = 0; c < 2 * k; ++c) (*A)(r, c) = a[idx[r] * nx + idx[c]];
    for (int c = 0; c < k; ++c) (*B)(r, c) = b[idx[r] * m->nu + actuators[c]];
  }
}

// xi = [q; qd] of the selected joints in `d`.
Eigen::VectorXd SelectedState(const mjModel* m, const mjData* d,
                              const std::vector<int>& joints) {
  const int k = static_cast<int>(joints.size());
  Eigen::VectorXd xi(2 * k);
  for (int i = 0; i < k; ++i) {
    xi(i) = d->qpos[m->jnt_qposadr[joints[i]]];
    xi(k + i) = d->qvel[m->jnt_dofadr[joints[i]]];
  }
  return xi;
}

// The straightforward approach the skipping linearizer must reproduce: a
// fresh copy of the data and a full mj_step per evaluation.
void PlainJacobians(const mjModel* m, const mjData* d, double h,
                    const std::vector<int>& joints,
                    const std::vector<int>& actuators, Eigen::MatrixXd* A,
                    Eigen::MatrixXd* B) {
  const int k = static_cast<int>(joints.size());
  DataPtr s(mj_makeData(m));
  auto next = [&](int coord, double delta) {
    mj_copyData(s.get(), m, d);
    if (coord < k)
      s->qpos[m->jnt_qposadr[joints[coord]]] += delta;
    else if (coord < 2 * k)
      s->qvel[m->jnt_dofadr[joints[coord - k]]] += delta;
    else
      s->ctrl[actuators[coord - 2 * k]] += delta;
    mj_step(m, s.get());
    return SelectedState(m, s.get(), joints);
  };
  A->resize(2 * k, 2 * k);
  B->resize(2 * k, k);
  for (int c = 0; c < 3 * k; ++c) {
    Eigen::VectorXd col = (next(c, h) - next(c, -h)) / (2 * h);
    if (c < 2 * k)
      A->col(c) = col;
    else
      B->col(c - 2 * k) = col;
  }
}

Eigen::VectorXd StepSelected(const mjModel* m, const mjData* d,
                             const std::vector<int>& joints,
                             const std::vector<int>& actuators,
                             const Eigen::VectorXd& xi,
                             const Eigen::VectorXd& tau) {
  const int k = static_cast<int>(joints.size());
  DataPtr s(mj_makeData(m));
  mj_copyData(s.get(), m, d);
  for (int i = 0; i < k; ++i) {
    s->qpos[m->jnt_qposadr[joints[i]]] = xi(i);
    s->qvel[m->jnt_dofadr[joints[i]]] = xi(k + i);
    s->ctrl[actuators[i]] = tau(i);
  }
  mj_step(m, s.get());
  return SelectedState(m, s.get(), joints);
}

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

// C against MuJoCo's analytic site Jacobian: central-difference truncation
// k_s^2 / 6 |g'''| with |g'''| <= the arm's reach (0.75 m): ~1e-9; 1e-8.
TEST(StirlingLinearizerTest, OutputMatchesSiteJacobian) {
  Arm arm = MakeArm(ArmXml());
  const mjModel* m = arm.model.get();
  mjData* d = arm.data.get();
  const std::vector<int> joints = {1, 2}, axes = {0, 2};
  const int site = mj_name2id(m, mjOBJ_SITE, "ee");
  StirlingLinearizer lin(m, joints, {1, 2}, site, axes);
  const LinearModel& lm = lin.Linearize(d, Ctrl(d, {1, 2}));
  ASSERT_EQ(lm.C.rows(), 2);
  ASSERT_EQ(lm.C.cols(), 4);
  mj_forward(m, d);
  std::vector<mjtNum> jacp(3 * m->nv);
  mj_jacSite(m, d, jacp.data(), nullptr, site);
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c) {
      EXPECT_NEAR(lm.C(r, c), jacp[axes[r] * m->nv + m->jnt_dofadr[joints[c]]],
                  1e-8)
          << r << "," << c;
      EXPECT_EQ(lm.C(r, 2 + c), 0.0);  // P does not depend on velocities
    }
    EXPECT_EQ(lin.nominal_output()(r), d->site_xpos[3 * site + axes[r]]);
    double w_o = d->site_xpos[3 * site + axes[r]];
    for (int c = 0; c < 2; ++c)
      w_o -= jacp[axes[r] * m->nv + m->jnt_dofadr[joints[c]]] *
             d->qpos[m->jnt_qposadr[joints[c]]];
    EXPECT_NEAR(lm.w_o(r), w_o, 1e-8);
  }
}

TEST(StirlingLinearizerTest, NoAxesMeansNoOutput) {
  Arm arm = MakeArm(ArmXml());
  StirlingLinearizer lin(arm.model.get(), {0}, {0}, -1, {});
  const LinearModel& lm =
      lin.Linearize(arm.data.get(), Ctrl(arm.data.get(), {0}));
  EXPECT_EQ(lm.C.rows(), 0);
  EXPECT_EQ(lm.C.cols(), 2);
  EXPECT_EQ(lm.w_o.size(), 0);
  EXPECT_EQ(lin.nominal_output().size(), 0);
}

template <typename T>
bool SameBits(const T* a, const T* b, int n) {
  return n == 0 || std::memcmp(a, b, sizeof(T) * n) == 0;
}

TEST(StirlingLinearizerTest, LeavesTheDataUnchanged) {
  Arm arm = MakeArm(ArmXml());
  const mjModel* m = arm.model.get();
  mjData* d = arm.data.get();
  DataPtr before(mj_makeData(m));
  mj_copyData(before.get(), m, d);
  StirlingLinearizer lin(m, {0, 1, 2}, {0, 1, 2}, 0, {0, 1, 2});
  Eigen::VectorXd tau(3);
  tau << 2.0, -3.0, 1.0;  // differs from d->ctrl: must not be written back
  lin.Linearize(d, tau);
  EXPECT_TRUE(SameBits(d->qpos, before->qpos, m->nq));
  EXPECT_TRUE(SameBits(d->qvel, before->qvel, m->nv));
  EXPECT_TRUE(SameBits(d->ctrl, before->ctrl, m->nu));
  EXPECT_TRUE(SameBits(d->act, before->act, m->na));
  EXPECT_TRUE(SameBits(d->qacc_warmstart, before->qacc_warmstart, m->nv));
  EXPECT_TRUE(SameBits(d->qacc, before->qacc, m->nv));
  EXPECT_TRUE(SameBits(d->site_xpos, before->site_xpos, 3 * m->nsite));
  EXPECT_TRUE(SameBits(&d->time, &before->time, 1));
}

// Relinearising at the same point gives the same bits (the scratch state
// carries nothing over), and a second point gives another model.
TEST(StirlingLinearizerTest, RepeatableAndStateless) {
  Arm arm = MakeArm(ArmXml());
  const mjModel* m = arm.model.get();
  mjData* d = arm.data.get();
  StirlingLinearizer lin(m, {0, 1}, {0, 1}, 0, {0});
  const Eigen::VectorXd tau = Ctrl(d, {0, 1});
  LinearModel first = lin.Linearize(d, tau);
  Arm other = MakeArm(ArmXml());
  other.data->qpos[1] = 1.2;
  LinearModel second = lin.Linearize(other.data.get(), tau);
  EXPECT_GT((first.A - second.A).cwiseAbs().maxCoeff(), 1e-6);
  const LinearModel& again = lin.Linearize(d, tau);
  EXPECT_EQ(first.A, again.A);
  EXPECT_EQ(first.B, again.B);
  EXPECT_EQ(first.w, again.w);
  EXPECT_EQ(first.C, again.C);
  EXPECT_EQ(first.w_o, again.w_o);
}

// Frictionloss makes the step non-smooth (a constraint solve): the model is
// no longer a derivative near stiction, but it stays finite, exact at the
// operating point and repeatable.
TEST(StirlingLinearizerTest, FrictionlossDoesNotBreakIt) {
  Arm arm = MakeArm(ArmXml("Euler", "frictionloss=\"0.2\""));
  const mjModel* m = arm.model.get();
  mjData* d = arm.data.get();
  ASSERT_GT(m->dof_frictionloss[0], 0.0);
  StirlingLinearizer lin(m, {0, 1, 2}, {0, 1, 2}, 0, {0, 1});
  const Eigen::VectorXd tau = Ctrl(d, {0, 1, 2});
  LinearModel lm = lin.Linearize(d, tau);
  EXPECT_TRUE(lm.A.allFinite());
  EXPECT_TRUE(lm.B.allFinite());
  EXPECT_TRUE(lm.w.allFinite());
  EXPECT_LT(
      (lm.A * lin.operating_point() + lm.B * tau + lm.w - lin.nominal_next())
          .cwiseAbs()
          .maxCoeff(),
      1e-12);
  Eigen::VectorXd real =
      StepSelected(m, d, {0, 1, 2}, {0, 1, 2}, lin.operating_point(), tau);
  EXPECT_EQ((lin.nominal_next() - real).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(lin.Linearize(d, tau).A, lm.A);
  // Moving at 0.2-0.6 rad/s, every joint slides: the friction force is
  // constant and the step is smooth, so MuJoCo's derivative agrees.
  Eigen::MatrixXd A, B;
  MujocoJacobians(m, d, lin.config().k_s, {0, 1, 2}, {0, 1, 2}, &A, &B);
  std::printf("frictionloss: max |A - A_mj| = %.3g\n",
              (lm.A - A).cwiseAbs().maxCoeff());
}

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

// The xmate arm at paper B's start pose, at rest: every joint's
// frictionloss is in its quadratic (stiction) piece, where the torque
// enters through the constraint Hessian, not M^-1 alone. The analytic B
// equals the central difference of the step to its roundoff (the step is
// linear in the torque within the piece), though M^-1 alone would be off by
// far more.
TEST(StirlingLinearizerTest, ForwardSchemeBAtStiction) {
  const testing::XmateAtStart arm = testing::LoadXmateAtStart();
  ASSERT_FALSE(::testing::Test::HasFailure());
  const mjModel* m = arm.model.get();
  mjData* d = arm.data.get();
  const std::vector<int>& joints = arm.joints;
  const std::vector<int>& actuators = arm.actuators;
  int quadratic = 0;
  for (int r = 0; r < d->nefc; ++r)
    quadratic += d->efc_state[r] == mjCNSTRSTATE_QUADRATIC;
  ASSERT_GT(quadratic, 0) << "no joint in stiction: the test proves nothing";
  // Hold roughly against gravity so the solve is a generic one.
  Eigen::VectorXd tau(7);
  for (int i = 0; i < 7; ++i) tau(i) = d->qfrc_bias[m->jnt_dofadr[joints[i]]];
  for (int i = 0; i < 7; ++i) d->ctrl[actuators[i]] = tau(i);
  StirlingConfig forward;
  forward.scheme = DifferenceScheme::kForward;
  StirlingLinearizer lin(m, joints, actuators, -1, {}, forward);
  const LinearModel lm = lin.Linearize(d, tau);
  Eigen::MatrixXd A, B;
  PlainJacobians(m, d, 1e-4, joints, actuators, &A, &B);
  // M^-1 alone (no constraint): what a smooth-dynamics B would be.
  std::vector<mjtNum> dense(49);
  DataPtr s(mj_makeData(m));
  mj_copyData(s.get(), m, d);
  mj_forward(m, s.get());
  mj_fullM(m, dense.data(), s->qM);
  Eigen::MatrixXd M =
      Eigen::Map<Eigen::Matrix<double, 7, 7, Eigen::RowMajor>>(dense.data());
  const double dt = m->opt.timestep;
  Eigen::MatrixXd smooth = dt * M.inverse();
  const double diff = (lm.B - B).cwiseAbs().maxCoeff();
  const double smooth_diff =
      (lm.B.bottomRows(7) - smooth).cwiseAbs().maxCoeff();
  std::printf(
      "xmate at stiction (%d quadratic rows): analytic B vs central "
      "difference %.3g; M^-1 alone is off by %.3g\n",
      quadratic, diff, smooth_diff);
  EXPECT_LT(diff, 1e-8 * B.cwiseAbs().maxCoeff());
  EXPECT_GT(smooth_diff, 1e3 * diff);
}

// A motor at its ctrl limit is not linear in the torque over [tau0, tau0 +
// k_s] (MuJoCo clamps inside the step): that column falls back to the
// one-sided difference, which sees the clamp (a zero column).
TEST(StirlingLinearizerTest, ForwardSchemeDifferencesAClampedMotor) {
  std::string xml = ArmXml();
  const std::string motor = R"(<motor name="m1" joint="j1" )";
  ASSERT_NE(xml.find(motor), std::string::npos);
  xml.replace(xml.find(motor), motor.size(),
              motor + R"(ctrllimited="true" ctrlrange="-1 1" )");
  Arm arm = MakeArm(xml);
  const mjModel* m = arm.model.get();
  StirlingConfig forward;
  forward.scheme = DifferenceScheme::kForward;
  StirlingLinearizer lin(m, {0, 1, 2}, {0, 1, 2}, -1, {}, forward);
  Eigen::VectorXd tau = Ctrl(arm.data.get(), {0, 1, 2});
  tau(0) = 1.0;  // at the upper limit
  const LinearModel lm = lin.Linearize(arm.data.get(), tau);
  EXPECT_EQ(lm.B.col(0).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT(lm.B.col(1).cwiseAbs().maxCoeff(), 1e-4);
  tau(0) = 0.5;  // inside: the analytic column
  const LinearModel inside = lin.Linearize(arm.data.get(), tau);
  EXPECT_GT(inside.B.col(0).cwiseAbs().maxCoeff(), 1e-4);
}

// With contacts enabled but no geom pair able to collide, the steps run on
// a contact-free copy of the model: still the plain mj_step to the bit.
TEST(StirlingLinearizerTest, CollisionFreeModelStepsAreThePlainOnes) {
  std::string xml = ArmXml();
  const std::string flag = R"(<flag contact="disable"/>)";
  xml.replace(xml.find(flag), flag.size(), "");
  const std::string dflt = "<default>";
  xml.replace(xml.find(dflt), dflt.size(),
              R"(<default><geom contype="2" conaffinity="1"/>)");
  Arm arm = MakeArm(xml);
  const mjModel* m = arm.model.get();
  ASSERT_FALSE(m->opt.disableflags & mjDSBL_CONTACT);
  StirlingLinearizer lin(m, {0, 1, 2}, {0, 1, 2}, -1, {});
  const Eigen::VectorXd tau = Ctrl(arm.data.get(), {0, 1, 2});
  const LinearModel& lm = lin.Linearize(arm.data.get(), tau);
  Eigen::MatrixXd A, B;
  PlainJacobians(m, arm.data.get(), lin.config().k_s, {0, 1, 2}, {0, 1, 2}, &A,
                 &B);
  EXPECT_EQ(lm.A, A);
  EXPECT_EQ(lm.B, B);
  Eigen::VectorXd real = StepSelected(m, arm.data.get(), {0, 1, 2}, {0, 1, 2},
                                      lin.operating_point(), tau);
  EXPECT_EQ(lin.nominal_next(), real);
}

TEST(StirlingLinearizerTest, PredictsTheStepTheRunLoopTakes) {
  // The MPC's one-step prediction psi(xi0, tau0) is the plant's next state
  // as the run loop steps it (mj_step1, the torques, FinishStep), bit for
  // bit, whatever the integrator; under RK4 an Euler step differs.
  for (const char* integrator : {"Euler", "RK4", "implicit"}) {
    SCOPED_TRACE(integrator);
    Arm arm = MakeArm(ArmXml(integrator));
    const mjModel* m = arm.model.get();
    const std::vector<int> joints = {0, 1, 2};
    StirlingLinearizer lin(m, joints, joints, -1, {});
    Eigen::VectorXd tau(3);
    tau << 1.5, -0.5, 0.25;
    lin.Linearize(arm.data.get(), tau);
    DataPtr plant(mj_makeData(m));
    DataPtr euler(mj_makeData(m));
    for (mjData* s : {plant.get(), euler.get()}) {
      mj_copyData(s, m, arm.data.get());
      mj_step1(m, s);
      for (int i = 0; i < 3; ++i) s->ctrl[i] = tau(i);
    }
    FinishStep(m, plant.get());
    mj_step2(m, euler.get());  // Euler (or implicit) whatever the model says
    Eigen::VectorXd next(6), euler_next(6);
    for (int i = 0; i < 3; ++i) {
      next(i) = plant->qpos[i];
      next(3 + i) = plant->qvel[i];
      euler_next(i) = euler->qpos[i];
      euler_next(3 + i) = euler->qvel[i];
    }
    EXPECT_EQ(lin.nominal_next(), next);
    if (std::string(integrator) == "RK4") EXPECT_NE(next, euler_next);
  }
}

TEST(DifferenceSchemeTest, NamesRoundTrip) {
  for (const std::string& name : DifferenceSchemeNames()) {
    DifferenceScheme s = DifferenceScheme::kCentral;
    ASSERT_TRUE(ParseDifferenceScheme(name, &s)) << name;
    EXPECT_EQ(name, DifferenceSchemeName(s));
  }
  DifferenceScheme s = DifferenceScheme::kForward;
  EXPECT_FALSE(ParseDifferenceScheme("backward", &s));
  EXPECT_EQ(s, DifferenceScheme::kForward);
}

// "ARGUMENT: what()" of the LinearizerArgumentError `f` throws.
std::string InvalidMessage(const std::function<void()>& f) {
  try {
    f();
  } catch (const LinearizerArgumentError& e) {
    return e.argument() + ": " + e.what();
  }
  return "(no exception)";
}

TEST(StirlingLinearizerTest, RejectsBadInput) {
  ModelPtr m = LoadModelFromString(R"(
<mujoco>
  <worldbody>
    <body>
      <joint name="hinge" type="hinge"/>
      <geom size="0.1" mass="1"/>
      <body pos="0 0 1">
        <joint name="ball" type="ball"/>
        <geom size="0.1" mass="1"/>
        <body pos="0 0 1">
          <joint name="slide" type="slide"/>
          <geom size="0.1" mass="1"/>
          <site name="s"/>
        </body>
      </body>
    </body>
    <body pos="2 0 0">
      <freejoint name="free"/>
      <geom size="0.1" mass="1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="hinge_motor" joint="hinge"/>
    <motor name="slide_motor" joint="slide"/>
    <position name="servo" joint="hinge" kp="10"/>
    <motor name="geared" joint="slide" gear="2"/>
    <motor name="ball_motor" joint="ball"/>
  </actuator>
</mujoco>)");
  const mjModel* mm = m.get();
  // `text` in the message, which starts with the argument at fault.
  auto expect = [&](const std::function<void()>& f, const std::string& text,
                    const std::string& argument) {
    const std::string msg = InvalidMessage(f);
    EXPECT_EQ(msg.rfind(argument + ": ", 0), 0u) << msg;
    EXPECT_NE(msg.find("expected"), std::string::npos) << msg;
    EXPECT_NE(msg.find(text), std::string::npos) << msg;
  };
  // Valid: hinge (0) and slide (2) with their motors, site on the slide.
  EXPECT_NO_THROW(StirlingLinearizer(mm, {0, 2}, {0, 1}, 0, {0, 1}));
  expect(
      [&] {
        StirlingLinearizer(mm, {0, 2}, {0}, -1, {});
      },
      "expected 2 actuator ids, got 1", "actuator_ids");
  expect([&] { StirlingLinearizer(mm, {}, {}, -1, {}); },
         "expected at least 1 joint, got 0", "joint_ids");
  expect([&] { StirlingLinearizer(mm, {1}, {4}, -1, {}); }, "got ball",
         "joint_ids");
  expect([&] { StirlingLinearizer(mm, {3}, {0}, -1, {}); }, "got free",
         "joint_ids");
  expect([&] { StirlingLinearizer(mm, {9}, {0}, -1, {}); }, "got 9",
         "joint_ids");
  expect([&] { StirlingLinearizer(mm, {0}, {2}, -1, {}); }, "'servo'",
         "actuator_ids");
  expect([&] { StirlingLinearizer(mm, {2}, {3}, -1, {}); }, "'geared'",
         "actuator_ids");
  expect([&] { StirlingLinearizer(mm, {0}, {1}, -1, {}); },
         "expected the motor of joint 'hinge', got the motor of 'slide'",
         "actuator_ids");
  expect([&] { StirlingLinearizer(mm, {0}, {7}, -1, {}); }, "got 7",
         "actuator_ids");
  expect(
      [&] {
        StirlingLinearizer(mm, {0, 0}, {0, 0}, -1, {});
      },
      "distinct", "joint_ids");
  expect([&] { StirlingLinearizer(mm, {0}, {0}, -1, {0}); }, "got -1",
         "site_id");
  expect([&] { StirlingLinearizer(mm, {0}, {0}, 0, {3}); }, "got 3", "axes");
  expect(
      [&] {
        StirlingLinearizer(mm, {0}, {0}, 0, {1, 1});
      },
      "distinct", "axes");
  expect([&] { StirlingLinearizer(mm, {0}, {0}, -1, {}, {0.0}); },
         "k_s: expected a number in (0, 1), got 0", "k_s");
  expect([&] { StirlingLinearizer(mm, {0}, {0}, -1, {}, {1.5}); }, "got 1.5",
         "k_s");
  expect([&] { StirlingLinearizer(nullptr, {0}, {0}, -1, {}); }, "null",
         "model");
  StirlingLinearizer lin(mm, {0, 2}, {0, 1}, -1, {});
  DataPtr d(mj_makeData(mm));
  expect([&] { lin.Linearize(d.get(), Eigen::VectorXd::Zero(3)); },
         "expected 2 torques, got 3", "tau");
}

}  // namespace
}  // namespace ortholab
