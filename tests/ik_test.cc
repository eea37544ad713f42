// Damped least squares IK on inline arms: reach, singular behaviour, the
// null-space posture term, joint limits, config errors.
#include "model/ik.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "plant/plant.h"
#include "test_models.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::PathAndMessage;

// Planar 3-link arm in the xy plane (joint axes z): redundant for x, y.
std::string Planar() {
  return testing::ArmMjcf(
      R"(<default><joint type="hinge" axis="0 0 1"/></default>)",
      {{R"(name="j1")", 0.3, 1, 0.02},
       {R"(name="j2")", 0.3, 1, 0.02},
       {R"(name="j3" limited="true" range="-0.5 0.5")", 0.2, 1, 0.02,
        R"(<site name="ee" pos="0.2 0 0"/>)"}},
      "");
}

// Yaw-pitch-pitch arm: 3 joints for the 3-D position of its tip.
const char kSpatial[] = R"(
<mujoco>
  <worldbody>
    <body name="base">
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <geom type="cylinder" size="0.03 0.05" mass="1"/>
      <body name="upper" pos="0 0 0.1">
        <joint name="shoulder" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.35 0 0" size="0.02" mass="1"/>
        <body name="fore" pos="0.35 0 0">
          <joint name="elbow" type="hinge" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
          <site name="ee" pos="0.3 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>)";

IkConfig Config(const Json& j) {
  JsonReader r(j, "t.json", "controller.ik");
  IkConfig c = ReadConfig<IkConfig>(r);
  r.Finish();
  return c;
}

TEST(IkTest, ReachesAReachableTargetIn3D) {
  ModelPtr model = LoadModelFromString(kSpatial);
  Plant plant(model.get());
  DampedLeastSquaresIk ik(Config(
      {{"joints", {"yaw", "shoulder", "elbow"}}, {"ik_max_iterations", 200}}));
  ik.Reset(model.get(), "controller.ik");
  const Eigen::Vector3d goal_q(0.7, -0.4, 0.9);
  const Eigen::Vector3d target = ik.SitePosition(plant.data(), goal_q);
  IkSolution s = ik.Solve(plant.data(), Eigen::Vector3d(0.1, -0.2, 0.5), target,
                          Eigen::Vector3d::Zero(), 0.001);
  EXPECT_LT((ik.SitePosition(plant.data(), s.q_rad) - target).norm(), 1e-6);
  EXPECT_LT(s.error_m, 1e-6);
  EXPECT_GT(s.iterations, 1);
}

TEST(IkTest, NeverWritesTheObservedState) {
  ModelPtr model = LoadModelFromString(kSpatial);
  Plant plant(model.get());
  DampedLeastSquaresIk ik(Config({{"joints", {"yaw", "shoulder", "elbow"}}}));
  ik.Reset(model.get(), "controller.ik");
  std::vector<double> before(plant.data()->qpos,
                             plant.data()->qpos + model->nq);
  ik.Solve(plant.data(), Eigen::Vector3d(0.1, -0.2, 0.5),
           Eigen::Vector3d(0.3, 0.2, 0.3), Eigen::Vector3d::Zero(), 0.001);
  EXPECT_EQ(
      std::vector<double>(plant.data()->qpos, plant.data()->qpos + model->nq),
      before);
}

TEST(IkTest, VelocityIsThePseudoInverseOfTheSiteVelocity) {
  ModelPtr model = LoadModelFromString(kSpatial);
  Plant plant(model.get());
  DampedLeastSquaresIk ik(
      Config({{"joints", {"yaw", "shoulder", "elbow"}}, {"damping_m", 1e-6}}));
  ik.Reset(model.get(), "controller.ik");
  const Eigen::Vector3d q(0.3, -0.5, 1.0), pd(0.05, -0.02, 0.03);
  IkSolution s =
      ik.Solve(plant.data(), q, ik.SitePosition(plant.data(), q), pd, 0.001);
  // Finite differences of the forward kinematics along qd give back pd
  // (J is full rank here; the damping is negligible: O(lambda^2 / s^2)).
  const double h = 1e-6;
  const Eigen::Vector3d pd_fd =
      (ik.SitePosition(plant.data(), s.q_rad + h * s.qd_radps) -
       ik.SitePosition(plant.data(), s.q_rad - h * s.qd_radps)) /
      (2 * h);
  EXPECT_LT((pd_fd - pd).norm(), 1e-7);
}

TEST(IkTest, StaysBoundedAtTheStraightArmSingularity) {
  ModelPtr model = LoadModelFromString(Planar());
  Plant plant(model.get());
  const double lambda = 0.02;
  // One undamped-size step: no step clamp, one iteration.
  DampedLeastSquaresIk ik(Config({{"joints", {"j1", "j2", "j3"}},
                                  {"ik_axes", {"x", "y"}},
                                  {"damping_m", lambda},
                                  {"ik_max_iterations", 1},
                                  {"ik_max_step_rad", 1e3}}));
  ik.Reset(model.get(), "controller.ik");
  // Straight arm (reach 0.8 m): the Jacobian has no x row. Ask for a point
  // beyond reach and an outward velocity.
  const Eigen::Vector3d q0 = Eigen::Vector3d::Zero();
  const Eigen::Vector3d target(1.0, 0.01, 0.0), pd(0.1, 0.05, 0.0);
  IkSolution s = ik.Solve(plant.data(), q0, target, pd, 0.001);
  ASSERT_TRUE(s.q_rad.allFinite());
  ASSERT_TRUE(s.qd_radps.allFinite());
  // |J' (J J' + l^2)^-1| <= 1 / (2 l) for any J: step and velocity are
  // bounded by the damping however singular J is.
  const double e0 = std::hypot(0.2, 0.01);
  EXPECT_LE(s.q_rad.norm(), e0 / (2 * lambda) + 1e-12);
  EXPECT_LE(s.qd_radps.norm(), pd.head<2>().norm() / (2 * lambda) + 1e-12);
}

TEST(IkTest, AnUnreachableTargetEndsPointingAtIt) {
  ModelPtr model = LoadModelFromString(Planar());
  Plant plant(model.get());
  DampedLeastSquaresIk ik(
      Config({{"joints", {"j1", "j2", "j3"}}, {"ik_axes", {"x", "y"}}}));
  ik.Reset(model.get(), "controller.ik");
  // Start bent, solve every period toward a point 0.2 m beyond reach: the
  // clamped damped steps descend |e| to the straight arm pointing at it.
  Eigen::VectorXd q = Eigen::Vector3d(0.2, 0.3, -0.3);
  const Eigen::Vector3d target(0.0, 1.0, 0.0);
  IkSolution s;
  for (int k = 0; k < 200; ++k) {
    s = ik.Solve(plant.data(), q, target, Eigen::Vector3d::Zero(), 0.001);
    q = s.q_rad;
    ASSERT_TRUE(q.allFinite());
  }
  // |e| cannot go below the 0.2 m beyond reach; it approaches it slowly,
  // since the vanishing singular value s of a straightening arm gets the
  // step factor s^2 / (s^2 + lambda^2): within 1% after 4000 iterations.
  EXPECT_GE(s.error_m, 0.2 - 1e-12);
  EXPECT_LT(s.error_m, 0.202);
  EXPECT_NEAR(q(0), M_PI / 2, 0.15);
  EXPECT_LT(q.cwiseAbs().maxCoeff(), M_PI);
}

TEST(IkTest, PostureMovesTheNullSpaceWithoutMovingTheSite) {
  ModelPtr model = LoadModelFromString(Planar());
  Plant plant(model.get());
  DampedLeastSquaresIk ik(Config({{"joints", {"j1", "j2", "j3"}},
                                  {"ik_axes", {"x", "y"}},
                                  {"posture_gain_1ps", 5.0},
                                  {"posture_rad", {0.0, 0.0, -0.4}}}));
  ik.Reset(model.get(), "controller.ik");
  Eigen::VectorXd q = Eigen::Vector3d(0.3, 0.6, 0.3);
  const Eigen::Vector3d target = ik.SitePosition(plant.data(), q);
  const Eigen::VectorXd q_start = q;
  double worst_m = 0.0;
  for (int k = 0; k < 500; ++k) {
    IkSolution s =
        ik.Solve(plant.data(), q, target, Eigen::Vector3d::Zero(), 0.01);
    q = s.q_rad;
    worst_m =
        std::max(worst_m, (ik.SitePosition(plant.data(), q) - target).norm());
    // At rest in task space the velocity is pure null-space motion: it
    // moves the site at second order only.
    const double h = 1e-6;
    const Eigen::Vector3d p_next =
        ik.SitePosition(plant.data(), q + h * s.qd_radps);
    const Eigen::Vector3d p_now = ik.SitePosition(plant.data(), q);
    EXPECT_LT((p_next - p_now).norm(), 1e-3 * h * s.qd_radps.norm() + 1e-14);
  }
  // j3 went toward the posture's -0.4 while the site stayed.
  EXPECT_LT(q(2), q_start(2) - 0.3);
  EXPECT_LT(worst_m, 1e-8);
}

TEST(IkTest, ClampsAtJointLimits) {
  ModelPtr model = LoadModelFromString(Planar());
  Plant plant(model.get());
  DampedLeastSquaresIk ik(
      Config({{"joints", {"j1", "j2", "j3"}}, {"ik_axes", {"x", "y"}}}));
  ik.Reset(model.get(), "controller.ik");
  // A point close to the base needs a folded arm: j3 hits its 0.5 limit.
  IkSolution s =
      ik.Solve(plant.data(), Eigen::Vector3d(0.0, 0.5, 0.4),
               Eigen::Vector3d(0.2, 0.1, 0.0), Eigen::Vector3d::Zero(), 0.001);
  EXPECT_LE(std::abs(s.q_rad(2)), 0.5);
  ASSERT_TRUE(s.q_rad.allFinite());
}

TEST(IkTest, ErrorsNameTheField) {
  EXPECT_EQ(
      PathAndMessage([] {
        Config({{"joints", {"j1"}}, {"ik_axes", {"x", "w"}}});
      }),
      "controller.ik.ik_axes.1: expected distinct axes among x, y, z, got "
      "\"w\"");
  EXPECT_EQ(PathAndMessage([] {
              Config({{"joints", {"j1", "j2"}}, {"posture_rad", {0.0}}});
            }),
            "controller.ik.posture_rad: expected 2 numbers (one per joint), "
            "got 1");
  ModelPtr model = LoadModelFromString(Planar());
  DampedLeastSquaresIk bad_site(Config({{"joints", {"j1"}}, {"site", "tip"}}));
  EXPECT_EQ(
      PathAndMessage([&] { bad_site.Reset(model.get(), "controller.ik"); }),
      "controller.ik.site: the model has no site 'tip'");
  DampedLeastSquaresIk bad_joint(Config({{"joints", {"j1", "j9"}}}));
  EXPECT_EQ(
      PathAndMessage([&] { bad_joint.Reset(model.get(), "controller.ik"); }),
      "controller.ik.joints.1: the model has no joint 'j9' (joints: j1, j2, "
      "j3)");
}

}  // namespace
}  // namespace ortholab
