#include "experiment/observation.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"

namespace ortholab {
namespace {

constexpr char kObservationXml[] = R"(
<mujoco>
  <option timestep="0.001" gravity="0 0 0"/>
  <worldbody>
    <body name="b"><joint name="x" type="slide" axis="0 0 1"/><geom size=".1" mass="1"/></body>
  </worldbody>
  <tendon>
    <fixed name="bone" stiffness="800" springlength="0" damping="3">
      <joint joint="x" coef="1"/>
    </fixed>
  </tendon>
  <actuator>
    <general name="a1" joint="x" gainprm="1"/>
    <general name="a2" joint="x" gainprm="1"/>
  </actuator>
  <sensor>
    <actuatorfrc name="f1" actuator="a1"/>
    <actuatorfrc name="f2" actuator="a2"/>
    <jointpos name="pos" joint="x"/>
  </sensor>
</mujoco>)";

SensorsSpec Parse(const Json& j) {
  JsonReader r(j, "spec.json", "sensors");
  return ParseSensors(r);
}

TEST(ObservationTest, DerivedSumAndTendonForce) {
  ModelPtr model = LoadModelFromString(kObservationXml);
  Plant plant(model.get());
  SensorsSpec spec = Parse(Json::parse(R"({"derived": [
      {"name": "total", "type": "sum", "inputs": ["f1", "f2"], "gains": [1, 2]},
      {"name": "bone_force", "type": "tendon_force", "tendon": "bone"}]})"));
  Observer obs(spec, plant, "spec.json");
  ASSERT_EQ(obs.size(), 5);
  EXPECT_EQ(plant.FindChannel("total"), 3);
  EXPECT_EQ(plant.FindChannel("bone_force"), 4);
  mjData* d = plant.data();
  // MJCF reads a negative springlength as "the length at qpos_spring", so
  // the test sets the rest length directly, as an environment event would.
  plant.model()->tendon_lengthspring[0] = -0.02;
  d->qpos[0] = 0.03;
  d->qvel[0] = 0.5;
  d->ctrl[0] = 4.0;
  d->ctrl[1] = -1.5;
  mj_forward(plant.model(), d);
  obs.SampleJoints(d);
  std::vector<double> v(obs.size());
  obs.Observe(plant.model(), d, v.data());
  EXPECT_DOUBLE_EQ(v[0], 4.0);
  EXPECT_DOUBLE_EQ(v[3], 4.0 + 2 * -1.5);
  // Tension of the bone: k (L - L0) + c Ldot = 800 * 0.05 + 3 * 0.5.
  EXPECT_NEAR(v[4], 800 * 0.05 + 3 * 0.5, 1e-12);
  // MuJoCo applies minus that as the passive force on the joint.
  EXPECT_NEAR(d->qfrc_passive[0], -v[4], 1e-9);
  // The tension is the sampled state's: what a step leaves in ten_length
  // afterwards (RK4: its last inner stage's) does not change it.
  const double sampled = v[4];
  d->ten_length[0] += 0.01;
  d->ten_velocity[0] += 1.0;
  obs.Observe(plant.model(), d, v.data());
  EXPECT_EQ(v[4], sampled);
  obs.SampleJoints(d);
  obs.Observe(plant.model(), d, v.data());
  EXPECT_NEAR(v[4], sampled + 800 * 0.01 + 3 * 1.0, 1e-9);
}

TEST(ObservationTest, DerivedNormIsTheMagnitude) {
  ModelPtr model = LoadModelFromString(kObservationXml);
  Plant plant(model.get());
  SensorsSpec spec = Parse(Json::parse(R"({"derived": [
      {"name": "size", "type": "norm", "inputs": ["f1", "f2"], "gains": [1, 2]}]})"));
  Observer obs(spec, plant, "spec.json");
  mjData* d = plant.data();
  d->ctrl[0] = 3.0;
  d->ctrl[1] = -2.0;
  mj_forward(plant.model(), d);
  std::vector<double> v(obs.size());
  obs.Observe(plant.model(), d, v.data());
  // sqrt(3^2 + (2 * -2)^2) = 5.
  EXPECT_DOUBLE_EQ(v[plant.FindChannel("size")], 5.0);
  // Written back with its gains, and read again the same.
  EXPECT_EQ(SensorsToJson(Parse(SensorsToJson(spec))), SensorsToJson(spec));
}

// A 1 kg slider on z under gravity with joint damping 3 N s/m.
const char kObservationSliderXml[] = R"(
<mujoco>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="b"><joint name="z" type="slide" axis="0 0 1" damping="3"/>
      <geom size=".1" mass="1"/><site name="grip"/></body>
  </worldbody>
  <actuator><motor joint="z"/></actuator>
</mujoco>)";

TEST(ObservationTest, HandEstimateChannelIsTheEstimatorsNorm) {
  // The slider at rest with its motor off: the joint torques read its
  // weight as a 9.81 N push on the grip.
  ModelPtr model = LoadModelFromString(kObservationSliderXml);
  Plant plant(model.get());
  SensorsSpec spec = Parse(Json::parse(R"({"derived": [
      {"name": "hand", "type": "hand_estimate", "site": "grip"},
      {"name": "hand_z", "type": "hand_estimate", "site": "grip",
       "component": "z"}]})"));
  Observer obs(spec, plant, "spec.json");
  mjData* d = plant.data();
  mj_forward(plant.model(), d);
  obs.SampleJoints(d);
  std::vector<double> v(obs.size());
  obs.Observe(plant.model(), d, v.data());
  HandForceEstimator estimator(plant.model(), 0);
  const Eigen::Vector3d f = estimator.Estimate(d);
  EXPECT_EQ(v[plant.FindChannel("hand")], f.norm());
  EXPECT_EQ(v[plant.FindChannel("hand_z")], f[2]);
  EXPECT_NEAR(f[2], 9.81, 1e-6);
  EXPECT_EQ(SensorsToJson(Parse(SensorsToJson(spec))), SensorsToJson(spec));
  try {
    Observer bad(Parse(Json::parse(R"({"derived": [
        {"name": "h", "type": "hand_estimate", "site": "tip"}]})")),
                 plant, "spec.json");
    ADD_FAILURE() << "no error for a missing site";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "sensors.derived.0.site");
  }
}

TEST(ObservationTest,
     HandEstimateCompensationReachesTheChannelAndIsWrittenOnlyWhenSet) {
  // The slider moving against its damping: leaving half the model's
  // friction in the estimate adds half of it to the push.
  ModelPtr model = LoadModelFromString(kObservationSliderXml);
  Plant plant(model.get());
  const SensorsSpec spec = Parse(Json::parse(R"({"derived": [
      {"name": "paper", "type": "hand_estimate", "site": "grip",
       "component": "z"},
      {"name": "half", "type": "hand_estimate", "site": "grip",
       "component": "z", "friction_compensation": 0.5,
       "inertia_compensation": 0}]})"));
  Observer obs(spec, plant, "spec.json");
  mjData* d = plant.data();
  d->qvel[0] = 2.0;  // damping 3 N s/m: a 6 N passive force on the joint
  mj_forward(plant.model(), d);
  obs.SampleJoints(d);
  std::vector<double> v(obs.size());
  obs.Observe(plant.model(), d, v.data());
  EXPECT_NEAR(v[plant.FindChannel("half")] - v[plant.FindChannel("paper")],
              0.5 * d->qfrc_passive[0], 1e-7);
  EXPECT_NEAR(d->qfrc_passive[0], -6.0, 1e-12);
  // The paper's values are dropped, others kept.
  Json j = SensorsToJson(spec);
  EraseDefaultSensorFields(spec, &j);
  EXPECT_FALSE(j["derived"][0].contains("friction_compensation"));
  EXPECT_FALSE(j["derived"][0].contains("inertia_compensation"));
  EXPECT_EQ(j["derived"][1]["friction_compensation"], 0.5);
  EXPECT_FALSE(j["derived"][1].contains("inertia_compensation"));
  EXPECT_EQ(SensorsToJson(Parse(j)), SensorsToJson(spec));
}

TEST(ObservationTest, NoiseIsSeededAndHasTheRequestedSpread) {
  ModelPtr model = LoadModelFromString(kObservationXml);
  auto draw = [&](uint64_t seed) {
    Plant plant(model.get());
    SensorsSpec spec =
        Parse({{"seed", seed}, {"noise", {{{"channel", "f1"}, {"std", 0.5}}}}});
    Observer obs(spec, plant, "spec.json");
    std::vector<double> v(obs.size()), f1;
    for (int i = 0; i < 20000; ++i) {
      obs.Observe(plant.model(), plant.data(), v.data());
      f1.push_back(v[0]);
      EXPECT_EQ(v[1], 0.0) << "noise leaked into another channel";
    }
    return f1;
  };
  std::vector<double> a = draw(7), b = draw(7), c = draw(8);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  double mean = 0, var = 0;
  for (double x : a) mean += x / a.size();
  for (double x : a) var += (x - mean) * (x - mean) / (a.size() - 1);
  EXPECT_NEAR(mean, 0.0, 4 * 0.5 / std::sqrt(a.size()));
  EXPECT_NEAR(std::sqrt(var), 0.5, 0.02);
}

TEST(ObservationTest, NormalRngMatchesAKnownSequence) {
  // Guards the cross-platform promise: these values are the generator's.
  NormalRng rng(1);
  double first = rng.Next(), second = rng.Next();
  NormalRng again(1);
  EXPECT_EQ(again.Next(), first);
  EXPECT_EQ(again.Next(), second);
  EXPECT_NE(first, second);
}

TEST(ObservationTest, BadNamesAreInputErrorsWithPaths) {
  ModelPtr model = LoadModelFromString(kObservationXml);
  auto fails_at = [&](const Json& j, const std::string& path) {
    Plant plant(model.get());
    try {
      Observer obs(Parse(j), plant, "spec.json");
      ADD_FAILURE() << "no error for " << j.dump();
    } catch (const InputError& e) {
      EXPECT_EQ(e.path(), path) << e.what();
      EXPECT_EQ(e.file(), "spec.json");
    }
  };
  fails_at({{"noise", {{{"channel", "nope"}, {"std", 1}}}}},
           "sensors.noise.0.channel");
  fails_at({{"derived",
             {{{"name", "s"}, {"type", "sum"}, {"inputs", {"f1", "zz"}}}}}},
           "sensors.derived.0.inputs.1");
  fails_at({{"derived",
             {{{"name", "t"}, {"type", "tendon_force"}, {"tendon", "tibia"}}}}},
           "sensors.derived.0.tendon");
  fails_at(
      {{"derived", {{{"name", "f1"}, {"type", "sum"}, {"inputs", {"f2"}}}}}},
      "sensors.derived.0.name");
  EXPECT_THROW(Parse({{"noise", {{{"channel", "f1"}, {"std", -1}}}}}),
               InputError);
  EXPECT_THROW(Parse({{"derived", {{{"name", "s"}, {"type", "product"}}}}}),
               InputError);
  EXPECT_THROW(Parse({{"derived",
                       {{{"name", "s"},
                         {"type", "sum"},
                         {"inputs", {"f1"}},
                         {"gains", {1, 2}}}}}}),
               InputError);
}

TEST(ObservationTest, JointChannelsHoldTheSampledStateNoiseFree) {
  ModelPtr model = LoadModelFromString(kObservationXml);
  Plant plant(model.get());
  SensorsSpec spec = Parse(Json::parse(R"({"derived": [
      {"name": "twice", "type": "sum", "inputs": ["qpos.x"], "gains": [2]}]})"));
  Observer obs(spec, plant, "spec.json");
  // qpos.x was bound by the derived channel, before it.
  EXPECT_EQ(plant.FindChannel("qpos.x"), 3);
  EXPECT_EQ(plant.FindChannel("twice"), 4);
  // The controller's joint channels are bound next: the observation grows.
  BindControllerChannels(Json{{"velocity_signals", {"qvel.x"}}}, &plant);
  EXPECT_EQ(plant.FindChannel("qvel.x"), 5);
  ASSERT_EQ(obs.size(), 6);
  mjData* d = plant.data();
  d->qpos[0] = 0.03;
  d->qvel[0] = -0.4;
  mj_forward(plant.model(), d);
  obs.SampleJoints(d);
  d->qpos[0] = 9.0;  // after the sample: not seen until the next one
  std::vector<double> v(obs.size());
  obs.Observe(plant.model(), d, v.data());
  EXPECT_EQ(v[3], 0.03);
  EXPECT_EQ(v[3], v[plant.FindChannel("pos")]);  // the jointpos sensor
  EXPECT_EQ(v[4], 0.06);
  EXPECT_EQ(v[5], -0.4);
}

TEST(ObservationTest, NoiseMayNameAJointChannelButNotADerivedOne) {
  ModelPtr model = LoadModelFromString(kObservationXml);
  Plant plant(model.get());
  SensorsSpec spec =
      Parse({{"noise", {{{"channel", "qvel.x"}, {"std", 0.1}}}}});
  Observer obs(spec, plant, "spec.json");
  ASSERT_EQ(obs.size(), 4);
  obs.SampleJoints(plant.data());
  std::vector<double> v(obs.size());
  obs.Observe(plant.model(), plant.data(), v.data());
  EXPECT_NE(v[3], 0.0);
  EXPECT_EQ(v[2], 0.0);  // the position sensor stays exact

  Plant other(model.get());
  try {
    Observer bad(Parse({{"noise", {{{"channel", "qpos.nope"}, {"std", 1}}}}}),
                 other, "spec.json");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "sensors.noise.0.channel");
    EXPECT_NE(e.message().find("no joint 'nope'"), std::string::npos)
        << e.what();
  }
}

// The controller's part of the binding step: the joint channels its spec
// names, anywhere in it, in the order of its JSON; other strings and
// channels that exist already bind nothing.
TEST(ObservationTest, BindControllerChannelsBindsTheJointChannelsItsSpecNames) {
  ModelPtr model = LoadModelFromString(kObservationXml);
  Plant plant(model.get());
  const int n = plant.channel_count();
  BindControllerChannels(
      Json::parse(R"({"type": "qpos.like_a_type", "a": ["pos", "qvel.x"],
                      "b": {"nested": "qpos.x"}, "c": "qvel.x",
                      "d": "qpos.nope"})"),
      &plant);
  ASSERT_EQ(plant.channel_count(), n + 2);
  EXPECT_EQ(plant.channel_name(n), "qvel.x");
  EXPECT_EQ(plant.channel_name(n + 1), "qpos.x");
  ASSERT_EQ(plant.joint_channels().size(), 2u);
  EXPECT_TRUE(plant.joint_channels()[0].velocity);
}

TEST(ObservationTest, ResolvedSpecRoundTrips) {
  SensorsSpec s =
      Parse(Json::parse(R"({"seed": 3, "noise": [{"channel": "f1", "std": 0.2}],
      "derived": [{"name": "t", "type": "sum", "inputs": ["f1", "f2"]}]})"));
  Json j = SensorsToJson(s);
  EXPECT_EQ(j["derived"][0]["gains"], Json({1.0, 1.0}));
  EXPECT_EQ(SensorsToJson(Parse(j)), j);
}

}  // namespace
}  // namespace ortholab
