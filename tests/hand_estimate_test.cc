#include "experiment/hand_estimate.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <vector>

#include "plant/plant.h"

namespace ortholab {
namespace {

// Six joints (three slides, three hinges) carrying a heavy tool whose grip
// site is off its centre of mass: a full-rank 6 x 6 Jacobian, with gravity,
// joint damping, frictionloss and armature.
const char kHandEstimateXml[] = R"(
<mujoco>
  <option timestep="0.001" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="base">
      <joint name="x" type="slide" axis="1 0 0" damping="2" armature="0.1"/>
      <joint name="y" type="slide" axis="0 1 0" frictionloss="0.7"/>
      <joint name="z" type="slide" axis="0 0 1" damping="1"/>
      <geom type="sphere" size=".05" mass="2"/>
      <body name="arm" pos="0 0 0.2">
        <joint name="rx" type="hinge" axis="1 0 0" damping="0.3"/>
        <joint name="ry" type="hinge" axis="0 1 0" frictionloss="0.2"/>
        <joint name="rz" type="hinge" axis="0 0 1" armature="0.02"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size=".03" mass="1.5"/>
        <site name="grip" pos="0.35 0.05 -0.02"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="x"/><motor joint="y"/><motor joint="z"/>
    <motor joint="rx"/><motor joint="ry"/><motor joint="rz"/>
  </actuator>
</mujoco>)";

class HandEstimateTest : public ::testing::Test {
 protected:
  HandEstimateTest()
      : model_(LoadModelFromString(kHandEstimateXml)),
        data_(mj_makeData(model_.get())) {
    m_ = model_.get();
    d_ = data_;
    site_ = mj_name2id(m_, mjOBJ_SITE, "grip");
    const double q[] = {0.1, -0.05, 0.2, 0.4, -0.6, 0.3};
    for (int i = 0; i < 6; ++i) d_->qpos[i] = q[i];
  }
  ~HandEstimateTest() override { mj_deleteData(data_); }

  // The hand's force, applied at the grip site.
  void PushAtGrip(const Eigen::Vector3d& force_N) {
    mju_zero(d_->xfrc_applied, 6 * m_->nbody);
    mj_forward(m_, d_);  // the Jacobian needs com and cdof
    const mjtNum f[3] = {force_N[0], force_N[1], force_N[2]};
    const mjtNum torque[3] = {0, 0, 0};
    mj_applyFT(m_, d_, f, torque, d_->site_xpos + 3 * site_, 2,
               d_->qfrc_applied);
  }

  // The arm moving under its motors (the hand pushing, if PushAtGrip).
  void MoveArm() {
    const double qd[] = {0.3, -0.4, 0.2, 1.1, -0.7, 0.9};
    const double u[] = {1.0, -3.0, 20.0, 0.5, 2.0, -0.4};
    for (int i = 0; i < 6; ++i) {
      d_->qvel[i] = qd[i];
      d_->ctrl[i] = u[i];
    }
    mj_forward(m_, d_);
  }

  ModelPtr model_;
  mjData* data_;
  const mjModel* m_;
  mjData* d_;
  int site_ = -1;
};

TEST_F(HandEstimateTest, ArmAtRestReadsTheHandsForce) {
  const Eigen::Vector3d hand(3.0, -2.0, 5.0);
  PushAtGrip(hand);
  // The motors hold the arm still against gravity and the hand: the torque
  // that inverse dynamics asks for at qacc = 0, minus the hand's part.
  mju_zero(d_->qvel, m_->nv);
  mju_zero(d_->qacc, m_->nv);
  mj_inverse(m_, d_);
  for (int i = 0; i < m_->nu; ++i)
    d_->ctrl[i] = d_->qfrc_inverse[i] - d_->qfrc_applied[i];
  mj_forward(m_, d_);
  for (int i = 0; i < m_->nv; ++i) ASSERT_NEAR(d_->qacc[i], 0.0, 1e-8);
  HandForceEstimator estimator(m_, site_);
  const Eigen::Vector3d f = estimator.Estimate(d_);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(f[k], hand[k], 1e-6) << k;
}

TEST_F(HandEstimateTest, MovingArmAddsItsInertialAndCoriolisTorques) {
  const Eigen::Vector3d hand(-1.0, 4.0, 2.0);
  PushAtGrip(hand);
  MoveArm();
  HandForceEstimator estimator(m_, site_);
  const Eigen::Vector3d f = estimator.Estimate(d_);

  // Independently: the hand's joint torque minus D qdd + V qd, with D qdd
  // from the mass matrix (armature included) and V qd as MuJoCo's bias
  // force less the gravity its recursive Newton-Euler gives at rest.
  const int nv = m_->nv;
  std::vector<mjtNum> inertial(nv), gravity(nv);
  mj_mulM(m_, d_, inertial.data(), d_->qacc);
  mjData* still = mj_copyData(nullptr, m_, d_);
  mju_zero(still->qvel, nv);
  mj_forward(m_, still);
  mj_rne(m_, still, 0, gravity.data());
  mj_deleteData(still);
  std::vector<mjtNum> full(nv), rest(nv);
  for (int i = 0; i < nv; ++i) {
    full[i] = inertial[i] + d_->qfrc_bias[i];
    rest[i] = gravity[i];
  }
  Eigen::VectorXd tau(nv);
  for (int i = 0; i < nv; ++i)
    tau[i] = d_->qfrc_applied[i] - (full[i] - rest[i]);
  EXPECT_GT((tau - Eigen::Map<Eigen::VectorXd>(d_->qfrc_applied, nv)).norm(),
            1.0);  // the motion matters here
  for (int i = 0; i < nv; ++i)
    EXPECT_NEAR(estimator.joint_torques()[i], tau[i], 1e-8) << i;
  // Six joints, six wrench components: J' w = tau has one solution.
  std::vector<mjtNum> jacp(3 * nv), jacr(3 * nv);
  mj_jacSite(m_, d_, jacp.data(), jacr.data(), site_);
  Eigen::MatrixXd jt(nv, 6);
  for (int i = 0; i < nv; ++i) {
    for (int k = 0; k < 3; ++k) {
      jt(i, k) = jacp[k * nv + i];
      jt(i, 3 + k) = jacr[k * nv + i];
    }
  }
  const Eigen::VectorXd w = jt.fullPivLu().solve(tau);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(f[k], w[k], 1e-6) << k;
  EXPECT_GT((f - hand).norm(), 0.5);
}

TEST_F(HandEstimateTest, FullInertiaCompensationReadsTheHandOnAMovingArm) {
  const Eigen::Vector3d hand(-1.0, 4.0, 2.0);
  PushAtGrip(hand);
  MoveArm();
  HandForceEstimator paper(m_, site_);
  HandForceEstimator full(m_, site_, {1.0, 1.0});
  HandForceEstimator half(m_, site_, {1.0, 0.5});
  const Eigen::Vector3d f0 = paper.Estimate(d_);
  const Eigen::Vector3d f1 = full.Estimate(d_);
  const Eigen::Vector3d fh = half.Estimate(d_);
  EXPECT_GT((f0 - hand).norm(), 0.5);  // the paper's: the inertia reads in
  // Every term compensated: the joints carry only the hand.
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(f1[k], hand[k], 1e-6) << k;
  // The inertial torques enter linearly: half of them, half-way.
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(fh[k], 0.5 * (f0[k] + f1[k]), 1e-9);
}

TEST_F(HandEstimateTest, FrictionCompensationLeavesItsShareOfTheFrictionIn) {
  PushAtGrip(Eigen::Vector3d(0.5, -1.0, 3.0));
  MoveArm();
  HandForceEstimator paper(m_, site_);
  HandForceEstimator quarter(m_, site_, {0.25, 0.0});
  paper.Estimate(d_);
  quarter.Estimate(d_);
  // With only frictionloss rows, qfrc_constraint is the dof friction.
  const int nv = m_->nv;
  Eigen::VectorXd friction(nv);
  for (int i = 0; i < nv; ++i)
    friction[i] = d_->qfrc_passive[i] + d_->qfrc_constraint[i];
  EXPECT_GT(friction.norm(), 1.0);  // damping and frictionloss both act
  const Eigen::VectorXd left_in =
      quarter.joint_torques() - paper.joint_torques();
  for (int i = 0; i < nv; ++i)
    EXPECT_NEAR(left_in[i], 0.75 * friction[i], 1e-9) << i;
}

}  // namespace
}  // namespace ortholab
