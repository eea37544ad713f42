// `ortholab inspect MODEL.xml [--controller TYPE] [--config JSON] [--json]`
// through the binary: the model report, the problems with their fixes, and
// the exit codes (0 fits, 1 a problem, 2 bad input).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "test_models.h"
#include "test_util.h"

namespace ortholab {
namespace {

using nlohmann::json;
using testing::TempDir;

using testing::Cli;
using testing::RunCli;

// Two hinges, the first limited; a torque motor and a position servo.
std::string Arm() {
  return testing::ArmMjcf(
      R"(<compiler angle="radian"/><option timestep="0.001"/>)",
      {{R"(name="joint1" type="hinge" axis="0 1 0" limited="true" )"
        R"(range="-1 1")",
        0.3, 1},
       {R"(name="joint2" type="hinge" axis="0 1 0")", 0.2, 0.5, 0.02}},
      testing::Section(
          "actuator",
          testing::JointElements(
              "motor", {{"actuator1", "joint1",
                         R"(ctrllimited="true" ctrlrange="-10 10")"}}) +
              testing::JointElements("position",
                                     {{"actuator2", "joint2", R"(kp="50")"}})) +
          testing::Section(
              "sensor",
              testing::JointElements("jointpos",
                                     {{"q1", "joint1"}, {"q2", "joint2"}}) +
                  testing::JointElements("jointvel", {{"qd1", "joint1"}})));
}

constexpr char kPid3[] =
    R"({"joints": ["joint1", "joint2"], "actuators": ["actuator1", "actuator2"],
        "position_signals": ["q1", "q2"], "velocity_signals": ["qd1", "qd2"]})";

TEST(InspectCommandTest, DescribesTheModel) {
  TempDir dir;
  const std::string model = dir.Write("arm.xml", Arm());
  Cli r = RunCli(dir, "inspect " + model);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("timestep: 0.001 s, integrator: Euler"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("joint1  hinge  [-1, 1] rad"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("joint2  hinge  unlimited"), std::string::npos);
  EXPECT_NE(r.out.find("actuator2  position  joint joint2  1     unlimited"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("qd1   jointvel  joint joint1  1"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("qpos.J and qvel.J for the joints joint1, joint2"),
            std::string::npos);

  r = RunCli(dir, "inspect " + model + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  json doc = json::parse(r.out);
  EXPECT_EQ(doc["model"], model);
  EXPECT_EQ(doc["joints"][0]["range"], json({-1.0, 1.0}));
  EXPECT_EQ(doc["actuators"][0]["kind"], "motor");
  EXPECT_EQ(doc["actuators"][0]["ctrlrange"], json({-10.0, 10.0}));
  EXPECT_EQ(doc["sensors"][2]["type"], "jointvel");
  EXPECT_FALSE(doc.contains("controller"));
}

TEST(InspectCommandTest, SaysWhatTheControllerLacksWithTheFix) {
  TempDir dir;
  const std::string model = dir.Write("arm.xml", Arm());
  Cli r = RunCli(
      dir, "inspect " + model + " --controller pid3 --config '" + kPid3 + "'");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.out.find("controller pid3: 2 problems\n"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  controller.actuators.1: actuator2 is a position "
                       "servo; pid3 needs torque motors on the moved joints\n"
                       "    fix: replace `<position>` by `<motor>`\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("no jointvel sensor 'qd2' for joint joint2"),
            std::string::npos);

  // The same as JSON, the config from a file.
  const std::string config = dir.Write("pid3.json", kPid3);
  r = RunCli(dir, "inspect " + model + " --controller pid3 --config " + config +
                      " --json");
  EXPECT_EQ(r.code, 1) << r.err;
  json doc = json::parse(r.out);
  EXPECT_EQ(doc["controller"]["type"], "pid3");
  EXPECT_EQ(doc["controller"]["fits"], false);
  ASSERT_EQ(doc["controller"]["problems"].size(), 2u);
  EXPECT_EQ(doc["controller"]["problems"][1]["field"],
            "controller.velocity_signals.1");

  // Fixed with the joint channels and a single joint: it fits.
  r = RunCli(dir, "inspect " + model +
                      " --config '{\"type\": \"pid3\", \"joints\": "
                      "[\"joint1\"], \"actuators\": [\"actuator1\"], "
                      "\"position_signals\": [\"qpos.joint1\"], "
                      "\"velocity_signals\": [\"qvel.joint1\"]}'");
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("controller pid3: fits"), std::string::npos) << r.out;
}

TEST(InspectCommandTest, WithoutAConfigATrackerMovesEveryDrivenJoint) {
  TempDir dir;
  const std::string model = dir.Write("arm.xml", Arm());
  Cli r = RunCli(dir, "inspect " + model + " --controller pid3");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.out.find("controller pid3 (config guessed from the model"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("note: joint2 has no jointvel sensor: using the "
                       "derived channel qvel.joint2 (or add `<jointvel "
                       "joint=\"joint2\"/>`)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("controller.actuators.1: actuator2 is a position servo"),
            std::string::npos)
      << r.out;
  r = RunCli(dir, "inspect " + model + " --controller pid3 --json");
  json doc = json::parse(r.out);
  EXPECT_EQ(doc["controller"]["config"]["velocity_signals"],
            json({"qd1", "qvel.joint2"}));
  EXPECT_EQ(doc["controller"]["notes"].size(), 2u);
}

// Three hinges, each with a torque motor and no sensor (the joint channels
// qpos.J/qvel.J stand in): more joints than the mpc's default weights.
std::string ThreeMotorArm() {
  std::vector<testing::ArmLink> links;
  std::vector<testing::JointElement> motors;
  for (int i = 1; i <= 3; ++i) {
    const std::string j = "joint" + std::to_string(i);
    links.push_back({"name=\"" + j +
                         "\" type=\"hinge\" axis=\"0 1 0\" "
                         "damping=\"0.5\"",
                     0.2, 0.5});
    motors.push_back({"motor" + std::to_string(i), j,
                      R"(ctrllimited="true" ctrlrange="-50 50")"});
  }
  return testing::ArmMjcf(
      R"(<option timestep="0.001"/>)", links,
      testing::Section("actuator", testing::JointElements("motor", motors)));
}

// `--write-spec` writes a spec that runs (exit 0); for the mpc on three
// joints, whose default weights are paper B's two, the guessed config gives
// one weight for every joint, so inspect's "fits" and run agree.
TEST(InspectCommandTest, WriteSpecWritesAStartingSpecThatRuns) {
  TempDir dir;
  const std::string model = dir.Write("robot/arm.xml", ThreeMotorArm());
  Cli r = RunCli(dir, "inspect " + model + " --controller pid3 --write-spec " +
                          dir.File("specs/pid3.json"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("starting spec written to"), std::string::npos) << r.out;
  const json spec = json::parse(testing::ReadAll(dir.File("specs/pid3.json")));
  EXPECT_EQ(spec["model"], "../robot/arm.xml");
  EXPECT_EQ(spec["controller"]["joints"], json({"joint1", "joint2", "joint3"}));
  EXPECT_EQ(spec["reference"].size(), 6u);
  EXPECT_EQ(spec["metrics"]["signal"], "qpos.joint1");
  r = RunCli(
      dir, "run " + dir.File("specs/pid3.json") + " --out " + dir.File("out"));
  EXPECT_EQ(r.code, 0) << r.out << r.err;

  r = RunCli(dir, "inspect " + model + " --controller mpc --write-spec " +
                      dir.File("specs/mpc.json"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const json mpc = json::parse(testing::ReadAll(dir.File("specs/mpc.json")));
  EXPECT_EQ(mpc["controller"]["w_q"], json({1e8, 1e8, 1e8}));
  r = RunCli(dir, "run " + dir.File("specs/mpc.json") +
                      " --set duration=0.3 --set controller.horizon=5 --out " +
                      dir.File("out"));
  EXPECT_EQ(r.code, 0) << r.out << r.err;

  // No controller, no spec.
  r = RunCli(dir, "inspect " + model + " --write-spec " + dir.File("x.json"));
  EXPECT_EQ(r.code, 2) << r.out;
}

TEST(InspectCommandTest, BadInputExitsTwo) {
  TempDir dir;
  const std::string model = dir.Write("arm.xml", Arm());
  // pid3's defaults name no joint and this model drives none: the error
  // says to give --config.
  const std::string bare =
      dir.Write("bare.xml",
                "<mujoco><worldbody><body><joint name='j' type='hinge'/>"
                "<geom size='.1'/></body></worldbody></mujoco>");
  Cli r = RunCli(dir, "inspect " + bare + " --controller pid3");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("controller.joints"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--config"), std::string::npos) << r.err;
  r = RunCli(dir, "inspect " + model +
                      " --controller pid3 --config '{\"type\": \"mpc\"}'");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("controller.type"), std::string::npos) << r.err;
  r = RunCli(dir, "inspect " + model + " --config '{\"kd\": 1}'");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--controller TYPE"), std::string::npos) << r.err;
  r = RunCli(dir, "inspect " + dir.File("none.xml"));
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << r.err;
  r = RunCli(dir, "inspect " + model + " --controller nope");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("impedance"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace ortholab
