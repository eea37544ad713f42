// StirlingLinearizer (model/linearize.cc) beyond the selections of
// linearize_test.cc: the output map, what it leaves alone, repeatability,
// frictionloss, the forward scheme at stiction and at a clamp, the
// contact-free copy, the run loop's step, and its input checks.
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
#include "model/linearize.h"
#include "plant/plant.h"
#include "test_models.h"
#include "xmate_start.h"

namespace ortholab::testing {
namespace {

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
}  // namespace ortholab::testing
