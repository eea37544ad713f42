#include "plant/plant.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>
#include <stdlib.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

constexpr char kSensorModel[] = R"(
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="arm">
      <joint name="hinge" type="hinge" axis="0 1 0" ref="0.3"/>
      <geom type="capsule" size=".05" fromto="0 0 0 .5 0 0" mass="1"/>
      <site name="tip" pos=".5 0 0"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor" joint="hinge"/>
    <motor joint="hinge"/>
    <position name="drive" joint="hinge" kp="10"/>
  </actuator>
  <sensor>
    <jointpos name="angle" joint="hinge"/>
    <force name="f" site="tip"/>
    <framequat name="q" objtype="site" objname="tip"/>
    <jointvel joint="hinge"/>
    <torque site="tip"/>
  </sensor>
</mujoco>)";

// Folder for model files, removed afterwards.
class PlantFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "plant_test.XXXXXX");
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string Write(const std::string& name, const std::string& xml) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << xml;
    return path;
  }
  // The InputError LoadModel throws for `path`.
  InputError LoadError(const std::string& path) {
    try {
      LoadModel(path);
    } catch (const InputError& e) {
      return e;
    }
    ADD_FAILURE() << "expected an InputError for " << path;
    return InputError("", "", "");
  }

  fs::path dir_;
};

TEST_F(PlantFileTest, LoadModelFromFile) {
  const std::string path = Write("ok.xml", kSensorModel);
  ModelPtr m = LoadModel(path);
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->njnt, 1);
  EXPECT_EQ(m->nu, 3);
  EXPECT_EQ(m->nsensor, 5);
}

TEST_F(PlantFileTest, MissingFile) {
  const std::string path = (dir_ / "absent.xml").string();
  const InputError e = LoadError(path);
  EXPECT_EQ(e.file(), path);
  EXPECT_EQ(e.path(), "");
  const std::string what = e.what();
  EXPECT_EQ(what.rfind(path + ": MuJoCo could not load the model: ", 0), 0u)
      << what;
  EXPECT_NE(what.find("XML_ERROR_FILE_NOT_FOUND"), std::string::npos) << what;
}

TEST_F(PlantFileTest, MalformedXml) {
  const std::string path = Write(
      "bad.xml", "<mujoco>\n<worldbody>\n<body>\n</worldbody>\n</mujoco>");
  const InputError e = LoadError(path);
  EXPECT_EQ(e.file(), path);
  const std::string what = e.what();
  EXPECT_EQ(what.rfind(path + ": MuJoCo could not load the model: ", 0), 0u)
      << what;
  EXPECT_NE(what.find("XML_ERROR_MISMATCHED_ELEMENT"), std::string::npos)
      << what;
  EXPECT_EQ(what.find('\n'), std::string::npos) << "not one line: " << what;
}

TEST_F(PlantFileTest, SchemaViolationKeepsMuJoCosMessageOnOneLine) {
  const std::string path = Write(
      "schema.xml",
      "<mujoco><worldbody><geom size='1' bogus='2'/></worldbody></mujoco>");
  const std::string what = LoadError(path).what();
  EXPECT_EQ(what.rfind(path + ": MuJoCo could not load the model: ", 0), 0u)
      << what;
  EXPECT_NE(what.find("unrecognized attribute: 'bogus'"), std::string::npos)
      << what;
  EXPECT_EQ(what.find('\n'), std::string::npos) << "not one line: " << what;
  EXPECT_NE(what.back(), ' ');
}

TEST(LoadModelFromStringTest, Loads) {
  ModelPtr m = LoadModelFromString(kSensorModel);
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->nbody, 2);
  EXPECT_EQ(m->nsensordata, 1 + 3 + 4 + 1 + 3);
  EXPECT_EQ(mj_name2id(m.get(), mjOBJ_SITE, "tip"), 0);
}

TEST(LoadModelFromStringTest, LoadsTwiceAndKeepsModelsApart) {
  ModelPtr a =
      LoadModelFromString("<mujoco><option timestep='0.004'/></mujoco>");
  ModelPtr b =
      LoadModelFromString("<mujoco><option timestep='0.001'/></mujoco>");
  EXPECT_EQ(a->opt.timestep, 0.004);
  EXPECT_EQ(b->opt.timestep, 0.001);
}

TEST(LoadModelFromStringTest, MalformedThrowsInputError) {
  try {
    LoadModelFromString("<mujoco><worldbody><body></worldbody></mujoco>");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "(inline model)");
    EXPECT_NE(e.message().find("XML_ERROR_MISMATCHED_ELEMENT"),
              std::string::npos)
        << e.what();
  }
}

TEST(PlantTest, SensorChannelNames) {
  ModelPtr base = LoadModelFromString(kSensorModel);
  Plant plant(base.get());
  std::vector<std::string> names;
  for (int i = 0; i < plant.channel_count(); ++i)
    names.push_back(plant.channel_name(i));
  EXPECT_EQ(names, (std::vector<std::string>{
                       "angle", "f_x", "f_y", "f_z", "q_0", "q_1", "q_2", "q_3",
                       "sensor3", "sensor4_x", "sensor4_y", "sensor4_z"}));
}

TEST(PlantTest, SensorChannelsAreTheSensordataInOrder) {
  ModelPtr base = LoadModelFromString(kSensorModel);
  Plant plant(base.get());
  const mjModel* m = plant.model();
  ASSERT_EQ(plant.channel_count(), m->nsensordata);
  // Channel i is sensordata[i]: each sensor's scalars from its address.
  const std::vector<int> sensor_of = {0, 1, 1, 1, 2, 2, 2, 2, 3, 4, 4, 4};
  for (int i = 0; i < plant.channel_count(); ++i) {
    SCOPED_TRACE(plant.channel_name(i));
    const int s = sensor_of[i];
    EXPECT_GE(i, m->sensor_adr[s]);
    EXPECT_LT(i, m->sensor_adr[s] + m->sensor_dim[s]);
    EXPECT_EQ(plant.channel_name(i).rfind(ObjectName(m, mjOBJ_SENSOR, s), 0),
              0u);
  }
}

TEST(PlantTest, FindChannelAndActuator) {
  ModelPtr base = LoadModelFromString(kSensorModel);
  Plant plant(base.get());
  EXPECT_EQ(plant.FindChannel("angle"), 0);
  EXPECT_EQ(plant.FindChannel("f_y"), 2);
  EXPECT_EQ(plant.FindChannel("q_3"), 7);
  EXPECT_EQ(plant.FindChannel("sensor3"), 8);
  EXPECT_EQ(plant.FindChannel("sensor4_z"), 11);
  EXPECT_EQ(plant.FindChannel("f"), -1);  // 3-D: only its components
  EXPECT_EQ(plant.FindChannel("q"), -1);
  EXPECT_EQ(plant.FindChannel("nope"), -1);
  EXPECT_EQ(plant.FindChannel(""), -1);
  EXPECT_EQ(plant.FindActuator("motor"), 0);
  EXPECT_EQ(plant.FindActuator("drive"), 2);
  EXPECT_EQ(plant.FindActuator("nope"), -1);
  EXPECT_EQ(plant.FindActuator("angle"), -1);  // a sensor, not an actuator
  EXPECT_EQ(plant.ActuatorNames(),
            (std::vector<std::string>{"motor", "actuator1", "drive"}));
}

TEST(PlantTest, DerivedChannelsFollowTheSensorScalars) {
  ModelPtr base = LoadModelFromString(kSensorModel);
  Plant plant(base.get());
  const int n = plant.model()->nsensordata;
  EXPECT_EQ(plant.channel_count(), n);
  EXPECT_EQ(plant.AddDerivedChannel("spring_N"), n);
  EXPECT_EQ(plant.AddDerivedChannel("sum_N"), n + 1);
  EXPECT_EQ(plant.channel_count(), n + 2);
  EXPECT_EQ(plant.FindChannel("sum_N"), n + 1);
  EXPECT_EQ(plant.channel_name(n + 1), "sum_N");
  EXPECT_THROW(plant.AddDerivedChannel("f_x"), InputError);
  EXPECT_THROW(plant.AddDerivedChannel("sum_N"), InputError);
  EXPECT_EQ(plant.channel_count(), n + 2);
}

constexpr char kJointModel[] = R"(
<mujoco>
  <worldbody>
    <body name="arm">
      <joint name="hinge" type="hinge" axis="0 1 0" limited="true" range="-1 1"/>
      <joint name="slide" type="slide" axis="1 0 0"/>
      <geom type="sphere" size=".05" mass="1"/>
    </body>
    <body name="wrist" pos="1 0 0">
      <joint name="ball" type="ball"/>
      <geom type="sphere" size=".05" mass="1"/>
    </body>
  </worldbody>
  <sensor>
    <jointpos name="angle" joint="hinge"/>
  </sensor>
</mujoco>)";

TEST(PlantTest, JointChannelsAreBoundAtTheEndInBindingOrder) {
  ModelPtr base = LoadModelFromString(kJointModel);
  Plant plant(base.get());
  EXPECT_EQ(plant.channel_count(), 1);
  EXPECT_TRUE(plant.joint_channels().empty());
  const int sum = plant.AddDerivedChannel("sum");
  EXPECT_EQ(sum, 1);
  // Until bound, a joint channel is not there: the view's lookup is pure.
  const PlantView& view = plant;
  EXPECT_EQ(view.FindChannel("qvel.slide"), -1);
  const std::string unbound = view.MissingChannelMessage("qvel.slide");
  EXPECT_NE(unbound.find("'qvel.slide' is not bound"), std::string::npos)
      << unbound;
  EXPECT_EQ(plant.channel_count(), 2);
  // Binding appends; binding again finds the same one.
  EXPECT_EQ(plant.FindOrBindChannel("qvel.slide"), 2);
  EXPECT_EQ(plant.FindOrBindChannel("qpos.hinge"), 3);
  EXPECT_EQ(plant.FindOrBindChannel("qvel.slide"), 2);
  EXPECT_EQ(plant.FindOrBindChannel("sum"), 1);
  EXPECT_EQ(view.FindChannel("qvel.slide"), 2);
  EXPECT_EQ(plant.channel_count(), 4);
  EXPECT_EQ(plant.channel_name(2), "qvel.slide");
  ASSERT_EQ(plant.joint_channels().size(), 2u);
  const JointChannel& v = plant.joint_channels()[0];
  EXPECT_EQ(v.adr, 2);
  EXPECT_TRUE(v.velocity);
  EXPECT_EQ(v.joint_id, 1);
  EXPECT_EQ(v.state_adr, base->jnt_dofadr[1]);
  const JointChannel& q = plant.joint_channels()[1];
  EXPECT_FALSE(q.velocity);
  EXPECT_EQ(q.state_adr, base->jnt_qposadr[0]);
  // A derived channel can no longer take a joint channel's name.
  EXPECT_THROW(plant.AddDerivedChannel("qpos.hinge"), InputError);
}

TEST(PlantTest, TheViewCarriesThePathAndTime) {
  ModelPtr base = LoadModelFromString(kJointModel);
  Plant inline_model(base.get());
  EXPECT_EQ(inline_model.mjcf_path(), "");
  Plant plant(base.get(), "robot.xml");
  const PlantView& view = plant;
  EXPECT_EQ(view.mjcf_path(), "robot.xml");
  EXPECT_EQ(view.time_s(), 0.0);
  mj_step(plant.model(), plant.data());
  EXPECT_EQ(view.time_s(), base->opt.timestep);
  EXPECT_EQ(view.GroundTruth(), plant.data());
  EXPECT_EQ(view.model(), plant.model());
}

TEST(PlantTest, JointChannelsRefuseBallJointsAndUnknownNames) {
  ModelPtr base = LoadModelFromString(kJointModel);
  Plant plant(base.get());
  for (const char* name : {"qpos.ball", "qvel.ball", "qpos.nope", "qpos.",
                           "qacc.hinge", "hinge"}) {
    EXPECT_EQ(plant.FindOrBindChannel(name), -1) << name;
  }
  EXPECT_EQ(plant.channel_count(), 1);  // nothing was added
  const std::string ball = plant.MissingChannelMessage("qpos.ball");
  EXPECT_NE(ball.find("ball joint"), std::string::npos) << ball;
  EXPECT_NE(ball.find("hinge and slide"), std::string::npos) << ball;
  const std::string nope = plant.MissingChannelMessage("qvel.nope");
  EXPECT_NE(nope.find("no joint 'nope'"), std::string::npos) << nope;
  EXPECT_NE(nope.find("hinge, slide, ball"), std::string::npos) << nope;
  const std::string other = plant.MissingChannelMessage("force");
  EXPECT_NE(other.find("no sensor channel 'force' (channels: angle;"),
            std::string::npos)
      << other;
  EXPECT_NE(other.find("qpos.J and qvel.J"), std::string::npos) << other;
}

TEST(PlantTest, ResetLeavesValidSensorsAtTimeZero) {
  ModelPtr base = LoadModelFromString(kSensorModel);
  Plant plant(base.get());
  mjData* d = plant.data();
  const int angle = plant.FindChannel("angle");
  // Built reset: the hinge starts at its ref, and the sensor already says so.
  EXPECT_DOUBLE_EQ(d->sensordata[angle], 0.3);
  EXPECT_EQ(d->time, 0.0);
  // A unit quaternion, not the zeros of a fresh mjData.
  double norm2 = 0;
  for (int k = 0; k < 4; ++k) {
    double v = d->sensordata[plant.FindChannel("q_" + std::to_string(k))];
    norm2 += v * v;
  }
  EXPECT_NEAR(norm2, 1.0, 1e-12);
  d->qpos[0] = 1.0;
  d->qvel[0] = 2.0;
  for (int i = 0; i < 5; ++i) mj_step(plant.model(), d);
  EXPECT_GT(d->time, 0.0);
  plant.Reset();
  EXPECT_EQ(d->time, 0.0);
  EXPECT_EQ(d->qpos[0], 0.3);
  EXPECT_EQ(d->qvel[0], 0.0);
  EXPECT_DOUBLE_EQ(d->sensordata[angle], 0.3);
}

TEST(PlantTest, PlantsFromOneBaseAreIndependent) {
  ModelPtr base = LoadModelFromString(kSensorModel);
  Plant a(base.get());
  Plant b(base.get());
  EXPECT_NE(a.model(), base.get());
  EXPECT_NE(a.model(), b.model());
  EXPECT_NE(a.data(), b.data());

  a.model()->jnt_stiffness[0] = 50.0;
  a.model()->opt.timestep = 0.01;
  a.model()->actuator_gainprm[2 * mjNGAIN] = 99.0;
  EXPECT_EQ(b.model()->jnt_stiffness[0], 0.0);
  EXPECT_EQ(b.model()->opt.timestep, 0.002);
  EXPECT_EQ(b.model()->actuator_gainprm[2 * mjNGAIN], 10.0);
  EXPECT_EQ(base->jnt_stiffness[0], 0.0);

  a.data()->qpos[0] = 1.0;
  mj_forward(a.model(), a.data());
  EXPECT_EQ(b.data()->qpos[0], 0.3);
  EXPECT_DOUBLE_EQ(b.data()->sensordata[0], 0.3);
  EXPECT_DOUBLE_EQ(a.data()->sensordata[0], 1.0);

  // The spring on a's hinge acts on a only.
  a.model()->qpos_spring[0] = 0.0;
  mj_step(a.model(), a.data());
  mj_step(b.model(), b.data());
  EXPECT_LT(a.data()->qacc[0], b.data()->qacc[0]);
}

TEST(PlantTest, PlantOutlivesItsBaseModel) {
  ModelPtr base = LoadModelFromString(kSensorModel);
  Plant plant(base.get());
  base.reset();
  plant.data()->ctrl[0] = 1.0;  // motor
  plant.data()->ctrl[2] = 1.0;  // position target above the start at 0.3
  for (int i = 0; i < 10; ++i) mj_step(plant.model(), plant.data());
  EXPECT_GT(plant.data()->qvel[0], 0.0);
  EXPECT_EQ(plant.FindActuator("drive"), 2);
}

// kSensorModel with other names and values but the same sizes.
std::string PlantCacheTwinModel() {
  std::string xml = kSensorModel;
  for (auto [from, to] :
       {std::pair<std::string, std::string>{"\"angle\"", "\"theta\""},
        {"kp=\"10\"", "kp=\"25\""},
        {"ref=\"0.3\"", "ref=\"0.1\""}}) {
    xml.replace(xml.find(from), from.size(), to);
  }
  return xml;
}

TEST(PlantCacheTest, AReusedPlantIsTheBaseAgainWithTheSensorChannels) {
  ModelPtr base = LoadModelFromString(kSensorModel);
  PlantCache cache;
  Plant& first = cache.Acquire(base.get(), "a.xml");
  EXPECT_NE(first.model(), base.get());
  const int sensors = first.channel_count();
  first.model()->jnt_stiffness[0] = 50.0;
  first.model()->opt.timestep = 0.01;
  first.AddDerivedChannel("sum");
  first.FindOrBindChannel("qvel.hinge");
  ASSERT_EQ(first.joint_channels().size(), 1u);

  Plant& again = cache.Acquire(base.get(), "b.xml");
  EXPECT_EQ(&again, &first);  // the same pair, not a new one
  EXPECT_EQ(cache.size(), 1u);
  EXPECT_EQ(again.model()->jnt_stiffness[0], 0.0);
  EXPECT_EQ(again.model()->opt.timestep, 0.002);
  EXPECT_EQ(again.channel_count(), sensors);
  EXPECT_EQ(again.FindChannel("sum"), -1);
  EXPECT_TRUE(again.joint_channels().empty());
  EXPECT_EQ(again.mjcf_path(), "b.xml");

  // Another model of the same sizes reuses the pair with its own values
  // and names: nothing of the first model is left.
  ModelPtr twin = LoadModelFromString(PlantCacheTwinModel());
  Plant& other = cache.Acquire(twin.get(), "");
  EXPECT_EQ(&other, &first);
  EXPECT_EQ(other.model()->actuator_gainprm[2 * mjNGAIN], 25.0);
  EXPECT_EQ(other.model()->qpos0[0], 0.1);
  EXPECT_EQ(other.FindChannel("angle"), -1);
  EXPECT_EQ(other.FindChannel("theta"), 0);
}

TEST(PlantCacheTest, ReusedDataResetIsAFreshDataByteForByte) {
  ModelPtr base = LoadModelFromString(kSensorModel);
  PlantCache cache;
  Plant& used = cache.Acquire(base.get(), "");
  mjData* d = used.data();
  d->qpos[0] = 1.0;
  d->qvel[0] = 2.0;
  d->ctrl[0] = 3.0;
  d->qfrc_applied[0] = 4.0;
  d->qvel[0] = std::nan("");  // MuJoCo warns and resets: counts a warning
  for (int i = 0; i < 20; ++i) mj_step(used.model(), d);
  ASSERT_GT(d->warning[mjWARN_BADQVEL].number, 0);
  ASSERT_GT(d->time, 0.0);

  Plant& reused = cache.Acquire(base.get(), "");
  ASSERT_EQ(reused.data(), d);
  ResetData(reused.model(), d);
  Plant fresh(base.get());
  mjData* f = fresh.data();
  mj_resetData(fresh.model(), f);
  ASSERT_EQ(d->nbuffer, f->nbuffer);
  EXPECT_EQ(std::memcmp(d->buffer, f->buffer, f->nbuffer), 0);
  // The header: every field before the pointers.
  EXPECT_EQ(std::memcmp(&d->pstack, &f->pstack,
                        offsetof(mjData, buffer) - offsetof(mjData, pstack)),
            0);
}

// Contacts, a joint limit and the dual (PGS) solver, so that steps write
// efc_AR; OPTIONS picks the Jacobian and the cone.
std::string ResetDataModel(const std::string& options) {
  return R"(<mujoco><option solver="PGS" )" + options + R"(/><worldbody>
<geom type="plane" size="1 1 .1"/>
<body pos="0 0 .06"><freejoint/><geom type="box" size=".05 .05 .05"/></body>
<body pos=".3 0 .1"><joint name="h" type="hinge" limited="true"
  range="-.1 .1"/><geom type="capsule" size=".02" fromto="0 0 0 .1 0 -.1"/>
</body>
<body mocap="true" pos=".5 .5 .5" quat="0 1 0 0"><geom type="sphere"
  size=".01" contype="0" conaffinity="0"/></body>
</worldbody></mujoco>)";
}

TEST(ResetDataTest, IsMjResetDataByteForByteAfterConstrainedSteps) {
  for (const std::string options : {R"(jacobian="dense" cone="pyramidal")",
                                    R"(jacobian="sparse" cone="elliptic")",
                                    R"(jacobian="sparse" cone="pyramidal")"}) {
    SCOPED_TRACE(options);
    ModelPtr m = LoadModelFromString(ResetDataModel(options));
    DataPtr d(mj_makeData(m.get()));
    d->qvel[0] = 0.5;   // the box slides and tumbles
    d->qvel[6] = 20.0;  // the hinge hits its limit
    for (int i = 0; i < 200; ++i) mj_step(m.get(), d.get());
    ASSERT_GT(d->maxuse_efc, 0);
    ASSERT_LT(d->maxuse_efc, m->njmax);
    bool written = false;  // efc_AR holds what the steps wrote
    for (long k = 0; k < long{d->maxuse_efc} * d->maxuse_efc; ++k)
      written = written || d->efc_AR[k] != 0;
    ASSERT_TRUE(written);
    for (int pass = 0; pass < 2; ++pass) {  // also after a ResetData
      DataPtr ours(mj_copyData(nullptr, m.get(), d.get()));
      DataPtr theirs(mj_copyData(nullptr, m.get(), d.get()));
      ResetData(m.get(), ours.get());
      mj_resetData(m.get(), theirs.get());
      EXPECT_EQ(std::memcmp(ours->buffer, theirs->buffer, d->nbuffer), 0);
      EXPECT_EQ(
          std::memcmp(&ours->pstack, &theirs->pstack,
                      offsetof(mjData, buffer) - offsetof(mjData, pstack)),
          0);
      EXPECT_EQ(ours->mocap_quat[1], 1.0);
      ResetData(m.get(), d.get());
      for (int i = 0; i < 100; ++i) mj_step(m.get(), d.get());
    }
  }
}

TEST(PlantCacheTest, ModelsOfOtherSizesGetTheirOwnPlantsUpToTheSlots) {
  ModelPtr a = LoadModelFromString(kSensorModel);
  ModelPtr b = LoadModelFromString(R"(
<mujoco><worldbody><body><joint name="j" type="slide"/>
<geom type="sphere" size=".1"/></body></worldbody></mujoco>)");
  ModelPtr c = LoadModelFromString(R"(
<mujoco><worldbody><body><freejoint/>
<geom type="sphere" size=".1"/></body></worldbody></mujoco>)");
  PlantCache cache;
  Plant* pa = &cache.Acquire(a.get(), "");
  Plant* pb = &cache.Acquire(b.get(), "");
  EXPECT_NE(pa, pb);
  EXPECT_EQ(pb->model()->nq, 1);
  EXPECT_EQ(&cache.Acquire(a.get(), ""), pa);
  EXPECT_EQ(cache.size(), 2u);
  // A third size evicts the least recently used (b).
  EXPECT_EQ(cache.Acquire(c.get(), "").model()->nq, 7);
  EXPECT_EQ(cache.size(), PlantCache::kSlots);
  EXPECT_EQ(&cache.Acquire(a.get(), ""), pa);
  EXPECT_EQ(cache.Acquire(b.get(), "").model()->nq, 1);
}

TEST(ObjectNameTest, NamesOrFallbacks) {
  ModelPtr m = LoadModelFromString(kSensorModel);
  EXPECT_EQ(ObjectName(m.get(), mjOBJ_SENSOR, 0), "angle");
  EXPECT_EQ(ObjectName(m.get(), mjOBJ_SENSOR, 3), "sensor3");
  EXPECT_EQ(ObjectName(m.get(), mjOBJ_ACTUATOR, 1), "actuator1");
  EXPECT_EQ(ObjectName(m.get(), mjOBJ_BODY, 1), "arm");
  EXPECT_EQ(ObjectName(m.get(), mjOBJ_BODY, 0), "world");
  // Other kinds fall back to MuJoCo's type name.
  EXPECT_EQ(ObjectName(m.get(), mjOBJ_GEOM, 0), "geom0");
}

}  // namespace
}  // namespace ortholab
