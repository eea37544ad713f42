#include "experiment/environment.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "plant/plant.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::WhatOf;

EnvironmentSpec Parse(const std::string& json) {
  const Json doc = Json::parse(json);
  JsonReader r(doc, "spec.json", "environment");
  return ParseEnvironment(r);
}

std::string ParseError(const std::string& json) {
  return WhatOf([&] { Parse(json); });
}

TEST(ParseEnvironmentTest, EmptyIsValid) {
  const EnvironmentSpec e = Parse("{}");
  EXPECT_TRUE(e.initial.empty());
  EXPECT_TRUE(e.events.empty());
}

TEST(ParseEnvironmentTest, ReadsInitialSettingsInOrder) {
  const EnvironmentSpec e = Parse(R"({"initial": [
    {"element": "tendon", "name": "bone", "field": "stiffness", "value": 800},
    {"element": "joint", "name": "x", "field": "qpos", "value": -0.01}
  ]})");
  ASSERT_EQ(e.initial.size(), 2u);
  EXPECT_EQ(e.initial[0].element, "tendon");
  EXPECT_EQ(e.initial[0].name, "bone");
  EXPECT_EQ(e.initial[0].field, "stiffness");
  EXPECT_EQ(e.initial[0].value, 800.0);
  EXPECT_EQ(e.initial[1].element, "joint");
  EXPECT_EQ(e.initial[1].value, -0.01);
}

TEST(ParseEnvironmentTest, SortsEventsByTimeStably) {
  const EnvironmentSpec e = Parse(R"({"events": [
    {"time_s": 6, "element": "tendon", "name": "a", "field": "stiffness", "value": 1},
    {"time_s": 2, "element": "tendon", "name": "b", "field": "stiffness", "value": 2},
    {"time_s": 6, "element": "tendon", "name": "c", "field": "stiffness", "value": 3},
    {"time_s": 0, "element": "tendon", "name": "d", "field": "stiffness", "value": 4},
    {"time_s": 6, "element": "tendon", "name": "e", "field": "stiffness", "value": 5},
    {"time_s": 2, "element": "tendon", "name": "f", "field": "stiffness", "value": 6}
  ]})");
  std::vector<std::string> names;
  std::vector<double> times;
  for (const auto& s : e.events) {
    names.push_back(s.name);
    times.push_back(s.time_s);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"d", "b", "f", "a", "c", "e"}));
  EXPECT_EQ(times, (std::vector<double>{0, 2, 2, 6, 6, 6}));
  EXPECT_EQ(e.events[3].value, 1.0);  // values travel with their event
}

TEST(ParseEnvironmentTest, SortIsStableForManyEvents) {
  // Enough events that a non-stable sort (introsort beyond its insertion-sort
  // cutoff of 16) would reorder equal times.
  Json events = Json::array();
  const int kN = 64;
  auto time_of = [](int i) { return static_cast<double>((i * 7) % 5); };
  for (int i = 0; i < kN; ++i) {
    events.push_back({{"time_s", time_of(i)},
                      {"element", "body"},
                      {"name", "b" + std::to_string(i)},
                      {"field", "mass"},
                      {"value", 1.0}});
  }
  const EnvironmentSpec e = Parse(Json({{"events", events}}).dump());
  std::vector<std::string> expected;
  for (int t = 0; t < 5; ++t) {
    for (int i = 0; i < kN; ++i) {
      if (time_of(i) == t) expected.push_back("b" + std::to_string(i));
    }
  }
  std::vector<std::string> names;
  for (const auto& s : e.events) names.push_back(s.name);
  EXPECT_EQ(names, expected);
}

TEST(ParseEnvironmentTest, UnknownFieldListsValidFields) {
  EXPECT_EQ(ParseError(R"({"initial": [
              {"element": "joint", "name": "x", "field": "mass", "value": 1}
            ]})"),
            "spec.json: environment.initial.0.field: expected one of "
            "stiffness, spring_ref, damping, frictionloss, armature, qpos, "
            "qvel for a joint, got \"mass\"");
  EXPECT_EQ(ParseError(R"({"events": [
              {"time_s": 1, "element": "tendon", "name": "x", "field": "qpos",
               "value": 1}
            ]})"),
            "spec.json: environment.events.0.field: expected one of "
            "stiffness, damping, spring_length, frictionloss for a tendon, got "
            "\"qpos\"");
  EXPECT_EQ(ParseError(R"({"initial": [{}, {"element": "actuator",
              "name": "m", "field": "kp", "value": 1}]})"),
            "spec.json: environment.initial.0.element: missing required field "
            "(one of joint, tendon, body, actuator, equality)");
}

TEST(ParseEnvironmentTest, OtherSettingErrorsNameTheirPath) {
  EXPECT_EQ(ParseError(R"({"initial": [
              {"element": "muscle", "name": "x", "field": "stiffness",
               "value": 1}]})"),
            "spec.json: environment.initial.0.element: expected one of joint, "
            "tendon, body, actuator, equality, got \"muscle\"");
  EXPECT_EQ(ParseError(R"({"events": [
              {"time_s": 1, "element": "body", "name": "b", "field": "mass",
               "value": 1},
              {"element": "body", "name": "b", "field": "mass", "value": 1}]})"),
            "spec.json: environment.events.1.time_s: missing required field");
  EXPECT_EQ(ParseError(R"({"events": [
              {"time_s": -1, "element": "body", "name": "b", "field": "mass",
               "value": 1}]})"),
            "spec.json: environment.events.0.time_s: expected a number >= 0, "
            "got -1");
  // Initial settings have no time.
  EXPECT_EQ(ParseError(R"({"initial": [
              {"time_s": 1, "element": "body", "name": "b", "field": "mass",
               "value": 1}]})"),
            "spec.json: environment.initial.0.time_s: unknown key (expected "
            "one of: element, field, name, value)");
  EXPECT_EQ(ParseError(R"({"initial": {"element": "body"}})"),
            "spec.json: environment.initial: expected an array, got object "
            "{\"element\":\"body\"}");
  EXPECT_EQ(ParseError(R"({"initial": [3]})"),
            "spec.json: environment.initial.0: expected an object, got number "
            "3");
  EXPECT_EQ(ParseError(R"({"event": []})"),
            "spec.json: environment.event: unknown key (expected one of: "
            "events, hand, initial)");
}

TEST(EnvironmentToJsonTest, RoundTrips) {
  const EnvironmentSpec e = Parse(R"({
    "initial": [{"element": "equality", "name": "lock", "field": "active",
                 "value": 0}],
    "events": [
      {"time_s": 6, "element": "tendon", "name": "bone", "field": "stiffness",
       "value": 1500},
      {"time_s": 1, "element": "actuator", "name": "m", "field": "gain",
       "value": 2}]})");
  const Json j = EnvironmentToJson(e);
  EXPECT_EQ(j["events"][0]["time_s"], 1.0);  // sorted
  EXPECT_FALSE(j["initial"][0].contains("time_s"));
  const Json doc = j;
  JsonReader r(doc, "resolved.json", "environment");
  EXPECT_EQ(EnvironmentToJson(ParseEnvironment(r)), j);
}

TEST(SettableFieldsTest, ListsElementDotField) {
  const std::vector<std::string> f = SettableFields();
  for (const char* want : {"joint.stiffness", "tendon.spring_length",
                           "body.mass", "actuator.gain", "equality.active"}) {
    EXPECT_NE(std::find(f.begin(), f.end(), want), f.end()) << want;
  }
}

// A free body first, so joint qpos/dof addresses differ from joint ids, and
// two of each other element, so ids other than 0 are exercised.
constexpr char kModel[] = R"(
<mujoco>
  <worldbody>
    <body name="floating">
      <freejoint name="free"/>
      <geom type="sphere" size=".1" mass="1"/>
    </body>
    <body name="arm" pos="1 0 0">
      <joint name="hinge" type="hinge" axis="0 1 0" stiffness="3"/>
      <geom type="capsule" size=".05" fromto="0 0 0 .5 0 0" mass="2"/>
      <body name="slider" pos=".5 0 0">
        <joint name="slide" type="slide" axis="1 0 0" stiffness="5"/>
        <geom type="box" size=".05 .05 .05" mass="0.5"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="t0" stiffness="1"><joint joint="hinge" coef="1"/></fixed>
    <fixed name="bone" stiffness="800" springlength="0.1">
      <joint joint="slide" coef="1"/>
    </fixed>
  </tendon>
  <equality>
    <joint name="eq0" joint1="hinge" active="true"/>
    <joint name="lock" joint1="slide" joint2="hinge" active="true"/>
  </equality>
  <actuator>
    <motor name="motor" joint="hinge" gear="1"/>
    <position name="drive" joint="slide" kp="400" forcelimited="true"
              forcerange="-100 100"/>
  </actuator>
</mujoco>)";

// A plant on an inline model and settings applied to it: the fixtures'
// common part.
class SettingFixture : public ::testing::Test {
 protected:
  void Load(const char* xml) {
    base_ = LoadModelFromString(xml);
    plant_ = std::make_unique<Plant>(base_.get());
    m_ = plant_->model();
    d_ = plant_->data();
  }
  // Binds one setting (as the first initial setting of spec.json) and
  // applies it.
  void Set(const std::string& element, const std::string& name,
           const std::string& field, double value) {
    ModelSetting s{element, name, field, value};
    BoundSetting(s, m_, d_, "spec.json", "environment.initial.0").Apply();
  }

  ModelPtr base_;
  std::unique_ptr<Plant> plant_;
  mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
};

class BoundSettingTest : public SettingFixture {
 protected:
  void SetUp() override { Load(kModel); }
  int Id(mjtObj type, const char* name) {
    int id = mj_name2id(m_, type, name);
    EXPECT_GE(id, 0) << name;
    return id;
  }
};

TEST_F(BoundSettingTest, JointStiffnessAndSpringRef) {
  const int slide = Id(mjOBJ_JOINT, "slide");
  const int hinge = Id(mjOBJ_JOINT, "hinge");
  Set("joint", "slide", "stiffness", 1234);
  EXPECT_EQ(m_->jnt_stiffness[slide], 1234.0);
  EXPECT_EQ(m_->jnt_stiffness[hinge], 3.0);
  const int q = m_->jnt_qposadr[slide];
  ASSERT_EQ(q, 8);  // after the free joint's 7 and the hinge's 1
  Set("joint", "slide", "spring_ref", 0.25);
  for (int i = 0; i < m_->nq; ++i) {
    EXPECT_EQ(m_->qpos_spring[i], i == q ? 0.25 : base_->qpos_spring[i]) << i;
  }
}

TEST_F(BoundSettingTest, JointDofFieldsUseTheDofAddress) {
  const int v = m_->jnt_dofadr[Id(mjOBJ_JOINT, "slide")];
  ASSERT_EQ(v, 7);  // free joint has 6 dofs, hinge 1
  Set("joint", "slide", "damping", 11);
  Set("joint", "slide", "frictionloss", 12);
  Set("joint", "slide", "armature", 13);
  EXPECT_EQ(m_->dof_damping[v], 11.0);
  EXPECT_EQ(m_->dof_frictionloss[v], 12.0);
  EXPECT_EQ(m_->dof_armature[v], 13.0);
  EXPECT_EQ(m_->dof_damping[v - 1], 0.0);
}

TEST_F(BoundSettingTest, JointQposAndQvelWriteTheData) {
  const int hinge = Id(mjOBJ_JOINT, "hinge");
  Set("joint", "hinge", "qpos", 0.3);
  Set("joint", "hinge", "qvel", -2);
  const int q = m_->jnt_qposadr[hinge], v = m_->jnt_dofadr[hinge];
  ASSERT_EQ(q, 7);
  for (int i = 0; i < m_->nq; ++i) {
    EXPECT_EQ(d_->qpos[i], i == q ? 0.3 : m_->qpos0[i]) << i;
  }
  for (int i = 0; i < m_->nv; ++i) {
    EXPECT_EQ(d_->qvel[i], i == v ? -2.0 : 0.0) << i;
  }
  EXPECT_EQ(m_->qpos0[q], 0.0);  // the model is not touched
}

TEST_F(BoundSettingTest, TendonStiffnessAndSpringLength) {
  const int bone = Id(mjOBJ_TENDON, "bone");
  const int t0 = Id(mjOBJ_TENDON, "t0");
  Set("tendon", "bone", "stiffness", 1500);
  Set("tendon", "bone", "spring_length", 0.02);
  Set("tendon", "bone", "damping", 7);
  Set("tendon", "bone", "frictionloss", 0.5);
  EXPECT_EQ(m_->tendon_stiffness[bone], 1500.0);
  EXPECT_EQ(m_->tendon_lengthspring[bone], 0.02);
  EXPECT_EQ(m_->tendon_damping[bone], 7.0);
  EXPECT_EQ(m_->tendon_frictionloss[bone], 0.5);
  EXPECT_EQ(m_->tendon_stiffness[t0], 1.0);
}

TEST_F(BoundSettingTest, BodyMass) {
  const int slider = Id(mjOBJ_BODY, "slider");
  const int arm = Id(mjOBJ_BODY, "arm");
  Set("body", "slider", "mass", 4.5);
  EXPECT_EQ(m_->body_mass[slider], 4.5);
  EXPECT_EQ(m_->body_mass[arm], base_->body_mass[arm]);
  EXPECT_EQ(WhatOf([&] { Set("body", "slider", "mass", 0); }),
            "spec.json: environment.initial.0.value: expected a mass > 0, got "
            "0.000000");
}

TEST_F(BoundSettingTest, ActuatorParameters) {
  const int drive = Id(mjOBJ_ACTUATOR, "drive");
  ASSERT_EQ(drive, 1);
  Set("actuator", "drive", "gain", 900);
  Set("actuator", "drive", "bias0", 1);
  Set("actuator", "drive", "bias1", -900);
  Set("actuator", "drive", "bias2", -30);
  Set("actuator", "drive", "force_min", -50);
  Set("actuator", "drive", "force_max", 60);
  EXPECT_EQ(m_->actuator_gainprm[drive * mjNGAIN], 900.0);
  EXPECT_EQ(m_->actuator_biasprm[drive * mjNBIAS + 0], 1.0);
  EXPECT_EQ(m_->actuator_biasprm[drive * mjNBIAS + 1], -900.0);
  EXPECT_EQ(m_->actuator_biasprm[drive * mjNBIAS + 2], -30.0);
  EXPECT_EQ(m_->actuator_forcerange[2 * drive], -50.0);
  EXPECT_EQ(m_->actuator_forcerange[2 * drive + 1], 60.0);
  EXPECT_EQ(m_->actuator_gainprm[0], 1.0);  // the motor is untouched
}

TEST_F(BoundSettingTest, EqualityActive) {
  const int lock = Id(mjOBJ_EQUALITY, "lock");
  const int eq0 = Id(mjOBJ_EQUALITY, "eq0");
  ASSERT_EQ(m_->eq_active[lock], 1);
  Set("equality", "lock", "active", 0);
  EXPECT_EQ(m_->eq_active[lock], 0);
  EXPECT_EQ(m_->eq_active[eq0], 1);
  Set("equality", "lock", "active", 1);
  EXPECT_EQ(m_->eq_active[lock], 1);
  Set("equality", "eq0", "active", 0.5);  // any non-zero means active
  EXPECT_EQ(m_->eq_active[eq0], 1);
}

TEST_F(BoundSettingTest, BindingDoesNotApplyAndApplyRepeats) {
  const ModelSetting s{"tendon", "bone", "stiffness", 1500, 6};
  const int bone = Id(mjOBJ_TENDON, "bone");
  BoundSetting b(s, m_, d_, "spec.json", "environment.events.0");
  EXPECT_EQ(b.time_s(), 6.0);
  EXPECT_EQ(m_->tendon_stiffness[bone], 800.0);
  b.Apply();
  EXPECT_EQ(m_->tendon_stiffness[bone], 1500.0);
  m_->tendon_stiffness[bone] = 1.0;
  b.Apply();
  EXPECT_EQ(m_->tendon_stiffness[bone], 1500.0);
  // Only this plant's model copy changed.
  EXPECT_EQ(base_->tendon_stiffness[bone], 800.0);
}

TEST_F(BoundSettingTest, UnknownElementNameNamesThePath) {
  ModelSetting s{"tendon", "femur", "stiffness", 0.0};
  try {
    BoundSetting(s, m_, d_, "spec.json", "environment.events.2");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "spec.json");
    EXPECT_EQ(e.path(), "environment.events.2.name");
    EXPECT_EQ(e.message(), "the model has no tendon named 'femur'");
  }
  // A name that exists, but as another kind of element.
  s.element = "joint";
  s.name = "bone";
  EXPECT_EQ(WhatOf([&] { BoundSetting(s, m_, d_, "spec.json", "x"); }),
            "spec.json: x.name: the model has no joint named 'bone'");
}

TEST_F(BoundSettingTest, ScalarFieldsOnAFreeJointAreRejected) {
  EXPECT_EQ(WhatOf([&] { Set("joint", "free", "qpos", 1); }),
            "spec.json: environment.initial.0.field: 'qpos' needs a slide or "
            "hinge joint; 'free' is a free or ball joint");
  const int free = Id(mjOBJ_JOINT, "free");
  Set("joint", "free", "stiffness", 9);
  EXPECT_EQ(m_->jnt_stiffness[free], 9.0);
}

// Every settable field, tested by what it does to the motion (qacc from
// mj_forward, with the constraint solver), not by the number it stores.
// Two carts on slides along world x, no gravity:
//   cart (2 kg) with a welded load (0.5 kg), pushed by a force-limited motor,
//   spanned by the tendon `spring` and lockable by the equality `lock`;
//   puck (1.5 kg) alone on its slide, pushed by `nudge`: a "simple" body,
//   whose mass matrix MuJoCo 2.2.2 takes from dof_M0, computed at compile;
//   sled (1 kg) carrying a rider (3 kg) on its own slide along z, driven by
//   an affine servo `servo`; `plain` is a motor without a force range or a
//   bias.
constexpr char kDynamicsModel[] = R"(
<mujoco>
  <option timestep="0.001" gravity="0 0 0" integrator="Euler"/>
  <worldbody>
    <body name="base" pos="0 0 1">
      <geom type="sphere" size=".05" mass="1"/>
    </body>
    <body name="cart">
      <joint name="x" type="slide" axis="1 0 0"/>
      <geom type="box" size=".1 .1 .1" mass="2"/>
      <body name="load" pos="0 0 .2">
        <geom type="sphere" size=".05" mass="0.5"/>
      </body>
    </body>
    <body name="puck" pos="0 -1 0">
      <joint name="w" type="slide" axis="1 0 0"/>
      <geom type="sphere" size=".05" mass="1.5"/>
    </body>
    <body name="sled" pos="0 1 0">
      <joint name="y" type="slide" axis="1 0 0"/>
      <geom type="box" size=".1 .1 .1" mass="1"/>
      <body name="rider" pos="0 0 .2">
        <joint name="z" type="slide" axis="0 0 1"/>
        <geom type="sphere" size=".05" mass="3"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="spring"><joint joint="x" coef="1"/></fixed>
  </tendon>
  <equality>
    <joint name="lock" joint1="x" active="false"/>
  </equality>
  <actuator>
    <motor name="push" joint="x" forcelimited="true" forcerange="-1000 1000"/>
    <general name="servo" joint="y" gainprm="1" biastype="affine"
             biasprm="0 0 0"/>
    <motor name="plain" joint="z"/>
    <motor name="nudge" joint="w"/>
  </actuator>
</mujoco>)";

class SettingDynamicsTest : public SettingFixture {
 protected:
  void SetUp() override {
    Load(kDynamicsModel);
    mj_resetData(m_, d_);
  }
  void Ctrl(const char* actuator, double u) {
    d_->ctrl[mj_name2id(m_, mjOBJ_ACTUATOR, actuator)] = u;
  }
  // Acceleration of a joint's dof in the current state.
  double Accel(const char* joint) {
    mj_forward(m_, d_);
    return d_->qacc[m_->jnt_dofadr[mj_name2id(m_, mjOBJ_JOINT, joint)]];
  }
  std::string Refused(const std::string& element, const std::string& name,
                      const std::string& field, double value) {
    return WhatOf([&] { Set(element, name, field, value); });
  }
};

TEST_F(SettingDynamicsTest, BodyMassChangesTheAccelerationOfASimpleBody) {
  Ctrl("nudge", 6);
  EXPECT_NEAR(Accel("w"), 6 / 1.5, 1e-12);
  Set("body", "puck", "mass", 3);
  EXPECT_NEAR(Accel("w"), 6 / 3.0, 1e-12);
}

TEST_F(SettingDynamicsTest, BodyMassOfAWeldedChildMovesWithItsParent) {
  Ctrl("push", 10);
  EXPECT_NEAR(Accel("x"), 10 / 2.5, 1e-12);  // cart + welded load
  Set("body", "cart", "mass", 7.5);
  EXPECT_NEAR(Accel("x"), 10 / 8.0, 1e-12);
  Set("body", "load", "mass", 2.5);
  EXPECT_NEAR(Accel("x"), 10 / 10.0, 1e-12);
}

TEST_F(SettingDynamicsTest, BodyMassKeepsConstraintsAsSoft) {
  // MuJoCo scales a constraint's softness by the inverse weights of the
  // compiled masses: a stale weight would let a heavier cart slip through
  // the lock three times as fast.
  Ctrl("push", 10);
  Set("equality", "lock", "active", 1);
  const double slip = Accel("x") / (10 / 2.5);
  EXPECT_NEAR(slip, 0.1, 0.01);
  Set("body", "cart", "mass", 9.5);  // 4 times the total mass
  EXPECT_NEAR(Accel("x") / (10 / 10.0), slip, 1e-9);
}

TEST_F(SettingDynamicsTest, BodyMassChangesTheAccelerationOfAChain) {
  Ctrl("servo", 8);  // gain 1: 8 N on the sled, which carries the rider
  EXPECT_NEAR(Accel("y"), 8 / 4.0, 1e-12);
  Set("body", "rider", "mass", 7);
  EXPECT_NEAR(Accel("y"), 8 / 8.0, 1e-12);
  Set("body", "sled", "mass", 2);
  EXPECT_NEAR(Accel("y"), 8 / 9.0, 1e-12);
  Ctrl("plain", 9);  // the rider alone along z
  EXPECT_NEAR(Accel("z"), 9 / 7.0, 1e-12);
}

TEST_F(SettingDynamicsTest, ArmatureAddsToTheInertia) {
  Ctrl("nudge", 6);
  Set("joint", "w", "armature", 1.5);  // a simple body
  EXPECT_NEAR(Accel("w"), 6 / 3.0, 1e-12);
  Ctrl("servo", 8);
  Set("joint", "y", "armature", 4);
  EXPECT_NEAR(Accel("y"), 8 / 8.0, 1e-12);
}

TEST_F(SettingDynamicsTest, JointSpring) {
  Set("joint", "x", "stiffness", 100);
  Set("joint", "x", "qpos", 0.1);
  EXPECT_NEAR(Accel("x"), -100 * 0.1 / 2.5, 1e-12);
  Set("joint", "x", "spring_ref", 0.3);
  EXPECT_NEAR(Accel("x"), -100 * (0.1 - 0.3) / 2.5, 1e-12);
}

TEST_F(SettingDynamicsTest, JointDampingAndVelocity) {
  Set("joint", "x", "damping", 50);
  Set("joint", "x", "qvel", 2);
  EXPECT_NEAR(Accel("x"), -50 * 2 / 2.5, 1e-12);
}

TEST_F(SettingDynamicsTest, FrictionLossHoldsAPushBelowIt) {
  Ctrl("push", 10);
  Set("joint", "x", "frictionloss", 20);
  // MuJoCo's friction is soft: a few percent of the free acceleration.
  EXPECT_LT(std::fabs(Accel("x")), 0.1 * 10 / 2.5);
  Set("joint", "x", "frictionloss", 0);
  Set("tendon", "spring", "frictionloss", 20);
  EXPECT_LT(std::fabs(Accel("x")), 0.1 * 10 / 2.5);
  Set("tendon", "spring", "frictionloss", 0);
  EXPECT_NEAR(Accel("x"), 10 / 2.5, 1e-12);
}

TEST_F(SettingDynamicsTest, TendonSpringAndDamping) {
  Set("tendon", "spring", "stiffness", 100);
  Set("joint", "x", "qpos", 0.1);
  EXPECT_NEAR(Accel("x"), -100 * 0.1 / 2.5, 1e-12);
  Set("tendon", "spring", "spring_length", -0.2);  // a fixed tendon may be < 0
  EXPECT_NEAR(Accel("x"), -100 * (0.1 + 0.2) / 2.5, 1e-12);
  Set("tendon", "spring", "stiffness", 0);
  Set("tendon", "spring", "damping", 50);
  Set("joint", "x", "qvel", 2);
  EXPECT_NEAR(Accel("x"), -50 * 2 / 2.5, 1e-12);
}

TEST_F(SettingDynamicsTest, ActuatorGainAndBias) {
  Ctrl("servo", 8);
  Set("actuator", "servo", "gain", 3);
  EXPECT_NEAR(Accel("y"), 24 / 4.0, 1e-12);
  Set("actuator", "servo", "bias0", 4);
  EXPECT_NEAR(Accel("y"), 28 / 4.0, 1e-12);
  Set("joint", "y", "qpos", 0.5);
  Set("actuator", "servo", "bias1", -10);
  EXPECT_NEAR(Accel("y"), (28 - 5) / 4.0, 1e-12);
  Set("joint", "y", "qvel", 1);
  Set("actuator", "servo", "bias2", -2);
  EXPECT_NEAR(Accel("y"), (28 - 5 - 2) / 4.0, 1e-12);
}

TEST_F(SettingDynamicsTest, ActuatorForceRange) {
  Ctrl("push", 10);
  Set("actuator", "push", "force_max", 5);
  EXPECT_NEAR(Accel("x"), 5 / 2.5, 1e-12);
  Ctrl("push", -10);
  Set("actuator", "push", "force_min", -2.5);
  EXPECT_NEAR(Accel("x"), -2.5 / 2.5, 1e-12);
}

TEST_F(SettingDynamicsTest, EqualityActiveLocksAndFrees) {
  Ctrl("push", 10);
  EXPECT_NEAR(Accel("x"), 4.0, 1e-12);
  Set("equality", "lock", "active", 1);
  // Soft, like friction: at rest solimp's default 0.9 leaves 10 % of the
  // free acceleration.
  EXPECT_LT(std::fabs(Accel("x")), 0.15 * 4.0);
  Set("equality", "lock", "active", 0);
  EXPECT_NEAR(Accel("x"), 4.0, 1e-12);
}

TEST_F(SettingDynamicsTest, MidRunMassChangeKeepsTheState) {
  Ctrl("nudge", 6);
  Set("tendon", "spring", "spring_length", -0.2);
  for (int k = 0; k < 100; ++k) mj_step(m_, d_);
  const int w = m_->jnt_qposadr[mj_name2id(m_, mjOBJ_JOINT, "w")];
  const double t = d_->time, q = d_->qpos[w], v = d_->qvel[w];
  ASSERT_GT(v, 0);
  Set("body", "puck", "mass", 3);
  // Not reset to qpos0: no byte of the state moved.
  EXPECT_EQ(d_->time, t);
  EXPECT_EQ(d_->qpos[w], q);
  EXPECT_EQ(d_->qvel[w], v);
  EXPECT_EQ(m_->tendon_lengthspring[0], -0.2);  // not recomputed
  mj_step(m_, d_);
  // Euler: the velocity grows by dt F / m with the new mass.
  EXPECT_NEAR(d_->qvel[w] - v, 0.001 * 6 / 3.0, 1e-12);
}

TEST_F(SettingDynamicsTest, RefusesSettingsThatWouldChangeNothing) {
  EXPECT_EQ(Refused("body", "base", "mass", 2),
            "spec.json: environment.initial.0.name: body 'base' is fixed to "
            "the world (no joint between them), so its mass has no effect on "
            "the motion");
  EXPECT_EQ(Refused("body", "world", "mass", 2),
            "spec.json: environment.initial.0.name: body 'world' is fixed to "
            "the world (no joint between them), so its mass has no effect on "
            "the motion");
  EXPECT_EQ(Refused("actuator", "plain", "bias0", 1),
            "spec.json: environment.initial.0.field: actuator 'plain' has no "
            "bias (biastype none), so 'bias0' would change nothing; give it "
            "biastype=\"affine\" in the model");
  EXPECT_EQ(Refused("actuator", "plain", "force_max", 1),
            "spec.json: environment.initial.0.field: actuator 'plain' is not "
            "force-limited, so MuJoCo ignores its force range: give it "
            "forcelimited=\"true\" and a forcerange in the model");
  EXPECT_EQ(Refused("joint", "x", "armature", -1),
            "spec.json: environment.initial.0.value: expected armature >= 0, "
            "got -1");
  EXPECT_EQ(Refused("tendon", "spring", "frictionloss", -1),
            "spec.json: environment.initial.0.value: expected frictionloss >= "
            "0, got -1");
  EXPECT_EQ(Refused("body", "cart", "mass", -1),
            "spec.json: environment.initial.0.value: expected a mass > 0, got "
            "-1.000000");
}

TEST(RefreshDerivedConstantsTest, ChangesNoByteOfAnUnchangedModel) {
  std::vector<ModelPtr> models;
  models.push_back(LoadModelFromString(kDynamicsModel));
  models.push_back(LoadModelFromString(kModel));
  for (const char* f :
       {"spring_1dof.xml", "fixator_rcm.xml", "xmate_er3pro.xml"}) {
    models.push_back(
        LoadModel(std::string(ORTHOLAB_TEST_SOURCE_DIR) + "/mjcf/" + f));
  }
  for (const ModelPtr& base : models) {
    Plant plant(base.get());
    mjModel* m = plant.model();
    RefreshDerivedConstants(m);
    ASSERT_EQ(m->nbuffer, base->nbuffer);
    EXPECT_EQ(std::memcmp(m->buffer, base->buffer, m->nbuffer), 0)
        << "nbody " << m->nbody;
    EXPECT_EQ(std::memcmp(&m->stat, &base->stat, sizeof(mjStatistic)), 0);
    EXPECT_EQ(std::memcmp(&m->opt, &base->opt, sizeof(mjOption)), 0);
  }
}

}  // namespace
}  // namespace ortholab
