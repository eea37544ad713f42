// The plumbing both paper-B trackers share: config lists, name binding,
// torque writing through gear and limits, and the holds.
#include "controllers/joint_tracker.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "plant/plant.h"
#include "test_models.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::PathAndMessage;

// Three joints: j1 and j2 have torque motors (m2 with gear 2 and a limit),
// j3 a position servo (not a torque motor: never held, never written).
std::string Arm() {
  using testing::JointElements;
  return testing::ArmMjcf(
      R"(<option timestep="0.001"/>
         <default><joint type="hinge" axis="0 1 0" armature="0.2"/></default>)",
      {{R"(name="j1")", 0.3, 1},
       {R"(name="j2")", 0.3, 1},
       {R"(name="j3")", 0.2, 0.5}},
      testing::Section(
          "actuator",
          JointElements("motor", {{"m1", "j1"},
                                  {"m2", "j2",
                                   R"(gear="2" ctrllimited="true" )"
                                   R"(ctrlrange="-5 10")"}}) +
              JointElements("position", {{"servo3", "j3", R"(kp="100")"}})) +
          testing::Section("sensor",
                           JointElements("jointpos", {{"q1", "j1"}}) +
                               JointElements("jointvel", {{"qd1", "j1"}})));
}

JointTrackerConfig Config(const Json& j) {
  JsonReader r(j, "t.json", "controller");
  JointTrackerConfig c = ReadConfig<JointTrackerConfig>(r);
  r.Finish();
  return c;
}

Json MoveJ1() {
  return {{"joints", {"j1"}},
          {"actuators", {"m1"}},
          {"position_signals", {"q1"}},
          {"velocity_signals", {"qd1"}}};
}

TEST(JointTrackerTest, ReadsListsAndRoundTrips) {
  JointTrackerConfig c = Config(MoveJ1());
  EXPECT_EQ(c.joints, std::vector<std::string>{"j1"});
  EXPECT_EQ(c.hold_kp_Nmprad, 2000.0);
  EXPECT_EQ(WriteConfig(Config(WriteConfig(c))), WriteConfig(c));
}

// pid3 and mpc name their reference entries for joint_reference.
TEST(JointTrackerTest, NamesItsReferencesPositionsThenVelocities) {
  const Json two = {{"joints", {"j1", "j2"}},
                    {"actuators", {"m1", "m2"}},
                    {"position_signals", {"q1", "q1"}},
                    {"velocity_signals", {"qd1", "qd1"}}};
  EXPECT_EQ(JointTracker(Config(two)).ReferenceNames(),
            (std::vector<std::string>{"q.j1", "q.j2", "qd.j1", "qd.j2"}));
}

TEST(JointTrackerTest, ListLengthsMustMatch) {
  EXPECT_EQ(PathAndMessage([&] {
              Config({{"joints", Json::array()}});
            }),
            "controller.joints: expected at least one joint");
  Json j = MoveJ1();
  j["velocity_signals"] = {"qd1", "qd2"};
  EXPECT_EQ(PathAndMessage([&] { Config(j); }),
            "controller.velocity_signals: expected 1 entries (one per joint), "
            "got 2");
  j = MoveJ1();
  j.erase("actuators");
  EXPECT_EQ(PathAndMessage([&] { Config(j); }),
            "controller.actuators: expected 1 entries (one per joint), got 0");
}

TEST(JointTrackerTest, ResetNamesTheMissingOrWrongEntry) {
  ModelPtr model = LoadModelFromString(Arm());
  Plant plant(model.get());
  auto reset = [&](const Json& j) {
    return PathAndMessage([&] { JointTracker(Config(j)).Reset(plant); });
  };
  Json j = MoveJ1();
  j["joints"] = {"nope"};
  // Paths relative to the controller's spec (the run adds "controller.").
  EXPECT_EQ(reset(j).substr(0, 10), "joints.0: ");
  j = MoveJ1();
  j["position_signals"] = {"nope"};
  EXPECT_EQ(reset(j).substr(0, 20), "position_signals.0: ");
  j = MoveJ1();
  j["actuators"] = {"m2"};  // drives j2
  EXPECT_NE(reset(j).find("does not drive joint 'j1'"), std::string::npos);
  j = {{"joints", {"j3"}},
       {"actuators", {"servo3"}},
       {"position_signals", {"q1"}},
       {"velocity_signals", {"qd1"}}};
  EXPECT_NE(reset(j).find("is not a torque motor"), std::string::npos);
  EXPECT_EQ(reset(MoveJ1()), "no error");
}

TEST(JointTrackerTest, MeasuresAndWritesTorquesThroughGearAndLimits) {
  ModelPtr model = LoadModelFromString(Arm());
  Plant plant(model.get());
  Json j = {{"joints", {"j1", "j2"}},
            {"actuators", {"m1", "m2"}},
            {"position_signals", {"q1", "q1"}},
            {"velocity_signals", {"qd1", "qd1"}}};
  JointTracker t(Config(j));
  t.Reset(plant);
  ASSERT_EQ(t.size(), 2);
  EXPECT_EQ(t.dof_ids(), (std::vector<int>{0, 1}));
  mjData* d = plant.data();
  d->qpos[0] = 0.3;
  d->qvel[0] = -0.2;
  mj_forward(model.get(), d);
  Observation obs{0.0, d->sensordata, model->nsensordata, model.get(), d};
  Eigen::VectorXd q, qd;
  t.Measure(obs, &q, &qd);
  EXPECT_DOUBLE_EQ(q(0), 0.3);
  EXPECT_DOUBLE_EQ(qd(0), -0.2);

  std::vector<double> ctrl(model->nu, -7.0);
  // m2: gear 2, ctrl in [-5, 10] -> torque in [-10, 20] N m.
  t.WriteTorques(Eigen::Vector2d(3.0, 8.0), model.get(), ctrl.data());
  EXPECT_EQ(ctrl[0], 3.0);
  EXPECT_EQ(ctrl[1], 4.0);
  t.WriteTorques(Eigen::Vector2d(-1e3, 1e3), model.get(), ctrl.data());
  EXPECT_EQ(ctrl[0], -1e3);  // not ctrllimited
  EXPECT_EQ(ctrl[1], 10.0);
  EXPECT_EQ(ctrl[2], -7.0);  // the servo is not the tracker's
  double lo, hi;
  t.TorqueRange(1, model.get(), &lo, &hi);
  EXPECT_EQ(lo, -10.0);
  EXPECT_EQ(hi, 20.0);
  t.TorqueRange(0, model.get(), &lo, &hi);
  EXPECT_TRUE(std::isinf(lo) && std::isinf(hi));
}

TEST(JointTrackerTest, HoldsLatchTheStartAndCancelTheBias) {
  ModelPtr model = LoadModelFromString(Arm());
  Plant plant(model.get());
  JointTracker t(Config(MoveJ1()));
  t.Reset(plant);
  mjData* d = plant.data();
  d->qpos[1] = 0.4;
  mj_forward(model.get(), d);
  Observation obs{0.0, d->sensordata, model->nsensordata, model.get(), d};
  std::vector<double> ctrl(model->nu, -7.0);
  t.WriteHolds(obs, ctrl.data());
  // At the latched position and at rest the hold is the bias force alone,
  // through m2's gear of 2.
  EXPECT_NEAR(ctrl[1] * 2.0, d->qfrc_bias[1], 1e-12);
  EXPECT_EQ(ctrl[0], -7.0);  // moved joint: not a hold
  EXPECT_EQ(ctrl[2], -7.0);  // position servo: not a hold
  // Away from it: the PD acts about the latched 0.4 rad.
  d->qpos[1] = 0.401;
  d->qvel[1] = 0.02;
  mj_forward(model.get(), d);
  t.WriteHolds(obs, ctrl.data());
  EXPECT_NEAR(ctrl[1] * 2.0, 2000.0 * (-0.001) - 50.0 * 0.02 + d->qfrc_bias[1],
              1e-9);
  // Reset re-latches.
  t.Reset(plant);
  t.WriteHolds(obs, ctrl.data());
  EXPECT_NEAR(ctrl[1] * 2.0, -50.0 * 0.02 + d->qfrc_bias[1], 1e-9);
}

}  // namespace
}  // namespace ortholab
