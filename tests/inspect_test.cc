// What a model offers (joints, actuator kinds, sensors) and what a
// controller lacks in it, each with a fix.
#include "experiment/inspect.h"

#include <gtest/gtest.h>

#include "controllers/impedance.h"
#include "controllers/plugins.h"
#include "core/error.h"
#include "experiment/spec.h"
#include "plant/plant.h"

namespace ortholab {
namespace {

// Two hinges, one limited; a motor, a position and a velocity servo, two
// generals; a ball joint and a site actuator.
constexpr char kArm[] = R"(
<mujoco>
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="RK4"/>
  <worldbody>
    <body name="l1">
      <joint name="joint1" type="hinge" axis="0 1 0" limited="true" range="-1 1"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
      <body name="l2" pos="0.3 0 0">
        <joint name="joint2" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.5"/>
        <site name="tip" pos="0.2 0 0"/>
      </body>
    </body>
    <body name="wrist" pos="1 0 0">
      <joint name="ball" type="ball"/>
      <geom type="sphere" size="0.05" mass="1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="actuator1" joint="joint1" gear="2" ctrllimited="true" ctrlrange="-10 10"/>
    <position name="actuator2" joint="joint2" kp="50"/>
    <velocity name="actuator3" joint="joint2" kv="5"/>
    <general name="pd" joint="joint2" gainprm="40" biastype="affine" biasprm="0 -40 -4"/>
    <general name="odd" joint="joint2" gainprm="40" biastype="affine" biasprm="0 -30 0"/>
    <motor name="push" site="tip" gear="0 0 1 0 0 0" forcelimited="true" forcerange="-5 5"/>
    <motor name="unit" joint="joint2"/>
  </actuator>
  <sensor>
    <jointpos name="q1" joint="joint1"/>
    <jointpos name="q2" joint="joint2"/>
    <jointvel name="qd1" joint="joint1"/>
    <force name="tipf" site="tip"/>
    <framepos name="tip_pos" objtype="site" objname="tip"/>
  </sensor>
</mujoco>)";

ControllerSpec Spec(const Json& config) {
  return ParseControllerSpec(config, "test", "controller");
}

Json Pid3(const std::vector<std::string>& actuators,
          const std::vector<std::string>& velocities) {
  return {{"type", "pid3"},
          {"joints", {"joint1", "joint2"}},
          {"actuators", actuators},
          {"position_signals", {"q1", "q2"}},
          {"velocity_signals", velocities}};
}

TEST(InspectTest, ActuatorKindsFromGainAndBias) {
  ModelPtr m = LoadModelFromString(kArm);
  std::vector<std::string> kinds;
  for (int a = 0; a < m->nu; ++a) kinds.push_back(ActuatorKind(m.get(), a));
  EXPECT_EQ(kinds, (std::vector<std::string>{"motor", "position", "velocity",
                                             "position", "general", "motor",
                                             "motor"}));
}

TEST(InspectTest, DescribesJointsActuatorsAndSensors) {
  ModelPtr m = LoadModelFromString(kArm);
  ModelInfo info = DescribeModel(m.get());
  EXPECT_EQ(info.timestep_s, 0.001);
  EXPECT_EQ(info.integrator, "RK4");
  ASSERT_EQ(info.joints.size(), 3u);
  EXPECT_EQ(info.joints[0].type, "hinge");
  EXPECT_EQ(info.joints[0].range, (std::vector<double>{-1, 1}));
  EXPECT_FALSE(info.joints[1].range);
  EXPECT_EQ(info.joints[2].type, "ball");
  ASSERT_EQ(info.actuators.size(), 7u);
  const ActuatorInfo& motor = info.actuators[0];
  EXPECT_EQ(motor.target_type, "joint");
  EXPECT_EQ(motor.target, "joint1");
  EXPECT_EQ(motor.gear, std::vector<double>{2});
  EXPECT_EQ(motor.ctrlrange, (std::vector<double>{-10, 10}));
  EXPECT_FALSE(motor.forcerange);
  const ActuatorInfo& push = info.actuators[5];
  EXPECT_EQ(push.target_type, "site");
  EXPECT_EQ(push.target, "tip");
  EXPECT_EQ(push.gear, (std::vector<double>{0, 0, 1, 0, 0, 0}));
  EXPECT_EQ(push.forcerange, (std::vector<double>{-5, 5}));
  ASSERT_EQ(info.sensors.size(), 5u);
  EXPECT_EQ(info.sensors[2].type, "jointvel");
  EXPECT_EQ(info.sensors[2].object_type, "joint");
  EXPECT_EQ(info.sensors[2].object, "joint1");
  EXPECT_EQ(info.sensors[3].type, "force");
  EXPECT_EQ(info.sensors[3].object, "tip");
  EXPECT_EQ(info.sensors[3].dim, 3);
  EXPECT_EQ(info.sensors[4].type, "framepos");
  EXPECT_EQ(info.sensors[4].object_type, "site");

  nlohmann::ordered_json j = ModelInfoToJson(info);
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::string>{"timestep_s", "integrator",
                                            "joints", "actuators", "sensors"}));
  EXPECT_EQ(j["joints"][1]["range"], "unlimited");
  EXPECT_EQ(j["actuators"][0]["gear"], 2.0);
  EXPECT_EQ(j["actuators"][1]["kind"], "position");
}

TEST(InspectTest, TrackerNeedsTorqueMotorsAndJointChannels) {
  ModelPtr m = LoadModelFromString(kArm);
  std::vector<ModelProblem> p = CheckControllerFit(
      Spec(Pid3({"actuator1", "actuator2"}, {"qd1", "qd2"})), m.get(), "");
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].field, "controller.actuators.1");
  EXPECT_EQ(p[0].problem,
            "actuator2 is a position servo; pid3 needs torque motors on the "
            "moved joints");
  EXPECT_EQ(p[0].fix, "replace `<position>` by `<motor>`");
  EXPECT_EQ(p[1].field, "controller.velocity_signals.1");
  EXPECT_EQ(p[1].problem, "no jointvel sensor 'qd2' for joint joint2");
  EXPECT_NE(p[1].fix.find("add `<jointvel name=\"qd2\" joint=\"joint2\"/>` or "
                          "use the derived channel qvel.joint2"),
            std::string::npos)
      << p[1].fix;

  // The velocity servo, and a motor on the wrong joint.
  p = CheckControllerFit(
      Spec(Pid3({"actuator3", "actuator1"}, {"qd1", "qvel.joint2"})), m.get(),
      "");
  ASSERT_EQ(p.size(), 2u) << p[0].problem;
  EXPECT_EQ(p[0].field, "controller.actuators.0");
  EXPECT_EQ(p[0].fix, "replace `<velocity>` by `<motor>`");
  EXPECT_EQ(p[1].field, "controller.actuators.1");
  EXPECT_EQ(p[1].problem, "actuator1 drives joint joint1, not joint joint2");
}

TEST(InspectTest, AFittingControllerHasNoProblems) {
  ModelPtr m = LoadModelFromString(kArm);
  // The joint channels stand in for sensors the model lacks.
  const Json pid3 = {{"type", "pid3"},
                     {"joints", {"joint1"}},
                     {"actuators", {"actuator1"}},
                     {"position_signals", {"qpos.joint1"}},
                     {"velocity_signals", {"qvel.joint1"}}};
  EXPECT_TRUE(CheckControllerFit(Spec(pid3), m.get(), "").empty());
  ModelPtr spring = LoadModelFromString(kSpringExampleMjcf);
  EXPECT_TRUE(
      CheckControllerFit(Spec({{"type", "impedance"}}), spring.get(), "")
          .empty());
}

TEST(InspectTest, ImpedanceNeedsAPositionServoAndAForceChannel) {
  ModelPtr m = LoadModelFromString(kArm);
  std::vector<ModelProblem> p =
      CheckControllerFit(Spec({{"type", "impedance"},
                               {"actuators", {"actuator1"}},
                               {"force_signal", "tipf_z"},
                               {"position_signal", "angle"}}),
                         m.get(), "");
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].field, "controller.actuators.0");
  EXPECT_EQ(p[0].problem,
            "actuator1 is a torque motor; impedance needs position actuators "
            "(servos) to command x_c to");
  EXPECT_NE(p[0].fix.find("replace `<motor>` by `<position kp=\"...\">`"),
            std::string::npos);
  EXPECT_EQ(p[1].field, "controller.position_signal");
  EXPECT_NE(p[1].fix.find("qpos.joint1"), std::string::npos) << p[1].fix;
  // A missing 3-D force sensor: the fix names the sensor and its channels.
  p = CheckControllerFit(Spec({{"type", "impedance"},
                               {"actuators", {"pd"}},
                               {"force_signal", "wrist_force_x"},
                               {"position_signal", "q2"}}),
                         m.get(), "");
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].field, "controller.force_signal");
  EXPECT_NE(p[0].fix.find("<force name=\"wrist_force\""), std::string::npos)
      << p[0].fix;
}

TEST(InspectTest, MpcOutputSiteOnlyWhenOutputAxesAreSet) {
  ModelPtr m = LoadModelFromString(kArm);
  Json mpc = {{"type", "mpc"},
              {"joints", {"joint1"}},
              {"actuators", {"actuator1"}},
              {"position_signals", {"q1"}},
              {"velocity_signals", {"qd1"}},
              {"w_q", {1.0}},
              {"w_qd", {1.0}},
              {"w_vq", {1.0}},
              {"w_vqd", {1.0}},
              {"w_tau", {1.0}},
              {"output_site", "ee"}};
  // actuator1 has gear 2: the MPC's model takes tau = ctrl.
  std::vector<ModelProblem> p = CheckControllerFit(Spec(mpc), m.get(), "");
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].field, "controller.actuators.0");
  EXPECT_EQ(p[0].problem,
            "actuator1 has gear 2 and gain 1; mpc needs torque motors with "
            "gear 1 on the moved joints (tau = ctrl)");
  mpc["joints"] = {"joint2"};
  mpc["actuators"] = {"unit"};
  mpc["position_signals"] = {"q2"};
  mpc["velocity_signals"] = {"qvel.joint2"};
  EXPECT_TRUE(CheckControllerFit(Spec(mpc), m.get(), "").empty());
  mpc["output_axes"] = {"x"};
  p = CheckControllerFit(Spec(mpc), m.get(), "");
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].field, "controller.output_site");
  EXPECT_NE(p[0].problem.find("no site 'ee' (sites: tip)"), std::string::npos);
}

TEST(InspectTest, NestedInnerControllerIsCheckedUnderItsPath) {
  ModelPtr m = LoadModelFromString(kArm);
  Json admittance = {
      {"type", "admittance"},
      {"axes", {"x"}},
      {"site", "tip"},
      {"force_signals", {"tipf_x", "tipf_y", "tipf_z"}},
      {"force_site", "tip"},
      {"inner", Pid3({"actuator1", "actuator2"}, {"qd1", "qd2"})}};
  std::vector<ModelProblem> p =
      CheckControllerFit(Spec(admittance), m.get(), "");
  ASSERT_GE(p.size(), 2u);
  EXPECT_EQ(p[0].field, "controller.inner.actuators.1");
  EXPECT_EQ(p[1].field, "controller.inner.velocity_signals.1");
}

TEST(InspectTest, GuessedTrackerConfigMovesEveryDrivenJoint) {
  ModelPtr m = LoadModelFromString(kArm);
  std::vector<std::string> notes;
  std::optional<Json> pid3 = GuessControllerConfig("pid3", m.get(), &notes);
  ASSERT_TRUE(pid3);
  EXPECT_EQ((*pid3)["joints"], Json({"joint1", "joint2"}));
  // A motor is preferred over the servos on joint2.
  EXPECT_EQ((*pid3)["actuators"], Json({"actuator1", "unit"}));
  EXPECT_EQ((*pid3)["position_signals"], Json({"q1", "q2"}));
  EXPECT_EQ((*pid3)["velocity_signals"], Json({"qd1", "qvel.joint2"}));
  ASSERT_EQ(notes.size(), 2u);
  EXPECT_NE(notes[1].find("joint2 has no jointvel sensor"), std::string::npos);
  // The MPC's per-joint weights (two by default) follow the joints.
  notes.clear();
  std::optional<Json> mpc = GuessControllerConfig("mpc", m.get(), &notes);
  ASSERT_TRUE(mpc);
  EXPECT_NO_THROW(Spec(*mpc));
  ModelPtr arm = LoadModel("mjcf/xmate_er3pro.xml");
  mpc = GuessControllerConfig("mpc", arm.get(), &notes);
  ASSERT_TRUE(mpc);
  // One weight for every joint: what run reads the same way.
  EXPECT_EQ(mpc->at("w_q"), Json(1e8));
  EXPECT_TRUE(CheckControllerFit(Spec(*mpc), arm.get(), "").empty());
  std::optional<Json> adm =
      GuessControllerConfig("admittance", m.get(), &notes);
  ASSERT_TRUE(adm);
  EXPECT_EQ((*adm)["inner"]["type"], "pid3");
  EXPECT_FALSE(GuessControllerConfig("impedance", m.get(), &notes));
  ModelPtr bare = LoadModelFromString(
      "<mujoco><worldbody><body><joint type='hinge'/><geom size='.1'/>"
      "</body></worldbody></mujoco>");
  EXPECT_FALSE(GuessControllerConfig("pid3", bare.get(), &notes));
}

// The starting spec of a tracker: its first joint steps, the others hold,
// and the spec parses as it is.
TEST(InspectTest, StartingSpecStepsTheFirstJointAndParses) {
  ModelPtr arm = LoadModel("mjcf/xmate_er3pro.xml");
  std::vector<std::string> notes;
  std::optional<Json> mpc = GuessControllerConfig("mpc", arm.get(), &notes);
  ASSERT_TRUE(mpc);
  const Json spec =
      StartingSpec(Spec(*mpc), arm.get(), "mjcf/xmate_er3pro.xml", "start");
  ASSERT_EQ(spec["reference"].size(), 14u);
  EXPECT_EQ(spec["reference"][0]["type"], "step");
  EXPECT_EQ(spec["reference"][1]["type"], "constant");
  EXPECT_EQ(spec["reference"][7], Json({{"type", "constant"}, {"value", 0.0}}));
  EXPECT_EQ(spec["metrics"]["reference"], "ref_0");
  EXPECT_EQ(spec["controller"]["w_q"], Json(std::vector<double>(7, 1e8)));
  const ExperimentSpec parsed = ParseExperiment(spec, "experiments/start.json");
  EXPECT_EQ(parsed.metrics.primary.signal,
            spec["controller"]["position_signals"][0]);
}

TEST(InspectTest, ANeedsLineForEveryRuleOfAType) {
  EXPECT_EQ(ControllerNeeds("pid3").size(), 4u);
  EXPECT_EQ(ControllerNeeds("mpc").size(), 5u);
  EXPECT_TRUE(ControllerNeeds("no_such_type").empty());
}

#ifdef ORTHOLAB_TEST_PLUGIN_DIR
TEST(InspectTest, AnyTypeIsCheckedByBindingIt) {
  // test_gain (a plugin) has no rules: its own bind error is the problem.
  LoadPlugin(std::string(ORTHOLAB_TEST_PLUGIN_DIR) +
             "/libortholab_test_good_plugin.so");
  ModelPtr m = LoadModelFromString(kArm);
  std::vector<ModelProblem> p =
      CheckControllerFit(Spec({{"type", "test_gain"}}), m.get(), "");
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].field, "controller.force_signal");
  EXPECT_NE(p[0].problem.find("no sensor channel 'force'"), std::string::npos)
      << p[0].problem;
  EXPECT_NE(p[0].fix.find("run inspect again"), std::string::npos);
}
#endif

}  // namespace
}  // namespace ortholab
