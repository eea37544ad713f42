#include "experiment/hand.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"
#include "plant/plant.h"

namespace ortholab {
namespace {

// A 1 kg point on three slide joints, a light tool welded to it carrying the
// grip site and a force sensor, and a mocap marker. No gravity.
const char kXml[] = R"(
<mujoco>
  <option timestep="0.001" gravity="0 0 0"/>
  <worldbody>
    <body name="intention" mocap="true"/>
    <body name="carriage">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <geom type="sphere" size=".02" mass="1"/>
      <body name="tool" pos="0 0 0.1">
        <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-9 1e-9 1e-9"/>
        <site name="wrist"/>
        <site name="ee" pos="0 0 0.05"/>
      </body>
    </body>
  </worldbody>
  <sensor><force name="wrist_force" site="wrist"/></sensor>
</mujoco>)";

HandSpec Parse(const std::string& json) {
  const Json doc = Json::parse(json);
  JsonReader r(doc, "spec.json", "environment.hand");
  return ParseHand(r, "");
}

const char kHand[] = R"({"body": "tool", "site": "ee", "mocap": "intention",
  "stiffness_Npm": 200, "damping_Nspm": 5,
  "path": [{"type": "ramp", "slope_per_s": 0.1},
           {"type": "constant", "value": 0.02},
           {"type": "constant", "value": 0}]})";

TEST(HandTest, ParsesAndWritesBack) {
  HandSpec h = Parse(kHand);
  EXPECT_EQ(h.body, "tool");
  EXPECT_DOUBLE_EQ(h.stiffness_Npm, 200);
  EXPECT_TRUE(h.relative);
  HandSpec again = Parse(HandToJson(h).dump());
  EXPECT_EQ(HandToJson(again), HandToJson(h));
}

TEST(HandTest, BadSpecsNameTheField) {
  auto error = [](const std::string& json) -> std::string {
    try {
      Parse(json);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error(R"({"body": "tool", "site": "ee", "path": [{}, {}]})")
                .find("environment.hand.path"),
            std::string::npos);
  EXPECT_NE(error(R"({"body": "tool", "site": "ee", "stiffness_Npm": 0,
                      "path": [{}, {}, {}]})")
                .find("environment.hand.stiffness_Npm"),
            std::string::npos);
  ModelPtr m = LoadModelFromString(kXml);
  HandSpec h = Parse(kHand);
  h.site = "tip";
  try {
    BoundHand(h, m.get(), "spec.json", "environment.hand");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "environment.hand.site");
  }
  h = Parse(kHand);
  h.mocap = "tool";  // not a mocap body
  EXPECT_THROW(BoundHand(h, m.get(), "spec.json", "environment.hand"),
               InputError);
}

// The point mass, reset, for the tests that run a hand on it.
class HandPlantTest : public ::testing::Test {
 protected:
  HandPlantTest()
      : model_(LoadModelFromString(kXml)),
        plant_(model_.get()),
        mm_(plant_.model()),
        d_(plant_.data()) {
    plant_.Reset();
  }
  ModelPtr model_;
  Plant plant_;
  mjModel* mm_;
  mjData* d_;
};

TEST_F(HandPlantTest, SpringDamperForceAtTheSiteIsWhatTheWristReads) {
  BoundHand hand(Parse(kHand), mm_, "spec.json", "environment.hand");
  hand.Start(d_);
  // t = 0: the intention is 2 cm off in y and moves at 0.1 m/s in x; the
  // robot is at rest, so F = K (0, 0.02, 0) + D (0.1, 0, 0).
  hand.MoveIntention(d_, 0.0);
  mj_step1(mm_, d_);
  hand.ApplyForce(mm_, d_, 0.0);
  EXPECT_NEAR(hand.force_N()[0], 5 * 0.1, 1e-9);
  EXPECT_NEAR(hand.force_N()[1], 200 * 0.02, 1e-12);
  EXPECT_NEAR(hand.force_N()[2], 0.0, 1e-12);
  // The marker is at the intention point.
  const int mocap = 0;
  EXPECT_NEAR(d_->mocap_pos[3 * mocap + 1], 0.02, 1e-12);
  EXPECT_NEAR(d_->mocap_pos[3 * mocap + 2], 0.15, 1e-12);
  mj_step2(mm_, d_);
  // The force sensor reports the force the tool exerts on its parent
  // expressed in the site frame (aligned with the world here): the hand's
  // force up to the tool's 1e-6 kg inertia (a = F/1kg ~ 4 m/s^2 -> 4e-6 N).
  const int adr = mm_->sensor_adr[0];
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(std::fabs(d_->sensordata[adr + i]),
                std::fabs(hand.force_N()[i]), 1e-5)
        << i;
  }
  EXPECT_NEAR(d_->sensordata[adr + 1], -hand.force_N()[1], 1e-5)
      << "MuJoCo's force sensor sign: the child's reaction on the parent";
}

TEST_F(HandPlantTest, PullsOnlyAlongItsAxes) {
  Json spec = Json::parse(kHand);
  spec["axes"] = {"y", "z"};
  spec["path"][2] = {{"type", "constant"}, {"value", 0.01}};
  HandSpec h = Parse(spec.dump());
  EXPECT_EQ(HandToJson(h)["axes"], Json({"y", "z"}));
  BoundHand hand(h, mm_, "spec.json", "environment.hand");
  hand.Start(d_);
  mj_step1(mm_, d_);
  hand.ApplyForce(mm_, d_, 0.0);
  // The x ramp's damping pull (0.5 N) is gone; y and z springs remain.
  EXPECT_EQ(hand.force_N()[0], 0.0);
  EXPECT_NEAR(hand.force_N()[1], 200 * 0.02, 1e-12);
  EXPECT_NEAR(hand.force_N()[2], 200 * 0.01, 1e-12);
  spec["axes"] = {"x", "x"};
  EXPECT_THROW(Parse(spec.dump()), InputError);
}

TEST_F(HandPlantTest, DragsTheRobotAlongThePath) {
  // A free point mass pulled by the spring-damper along a 0.1 m/s ramp
  // (zeta = D / (2 sqrt(K m)) = 0.18, decay 2.5 1/s) ends up moving with
  // the hand, on the intention point: nothing resists the motion.
  HandSpec spec = Parse(kHand);
  BoundHand hand(spec, mm_, "spec.json", "environment.hand");
  hand.Start(d_);
  const int ee = mj_name2id(mm_, mjOBJ_SITE, "ee");
  for (int k = 0; k < 20000; ++k) {
    double t = k * mm_->opt.timestep;
    hand.MoveIntention(d_, t);
    mj_step1(mm_, d_);
    hand.ApplyForce(mm_, d_, t);
    mj_step2(mm_, d_);
  }
  // After 20 s the oscillation (decay rate D / 2m = 2.5 1/s) is gone: the
  // site is on the intention point, x = 0.1 m/s * t, y = 0.02.
  const double t_end = 20000 * mm_->opt.timestep;
  EXPECT_NEAR(d_->site_xpos[3 * ee + 0], 0.1 * (t_end - mm_->opt.timestep),
              1e-4);
  EXPECT_NEAR(d_->site_xpos[3 * ee + 1], 0.02, 1e-6);
}

// With a reaction time the hand pulls towards its intention from where it
// saw the grip tau ago: K (p_i(t) - p(t - tau)) + D (v_i(t) - v(t - tau)).
TEST_F(HandPlantTest, ReactionTimeUsesTheGripAsSeenTauAgo) {
  Json json = Json::parse(kHand);
  EXPECT_EQ(HandToJson(Parse(json.dump()))["reaction_s"], 0.0);  // explicit
  json["reaction_s"] = 0.05;                                     // 50 steps
  HandSpec spec = Parse(json.dump());
  EXPECT_EQ(HandToJson(spec)["reaction_s"], 0.05);
  BoundHand hand(spec, mm_, "spec.json", "environment.hand");
  hand.Start(d_);
  const int ee = mj_name2id(mm_, mjOBJ_SITE, "ee");
  std::vector<std::array<double, 6>> grip;  // p, v after each mj_step1
  for (int k = 0; k < 300; ++k) {
    const double t = k * mm_->opt.timestep;
    hand.MoveIntention(d_, t);
    mj_step1(mm_, d_);
    mjtNum vel6[6];
    mj_objectVelocity(mm_, d_, mjOBJ_SITE, ee, vel6, 0);
    const mjtNum* p = d_->site_xpos + 3 * ee;
    grip.push_back({p[0], p[1], p[2], vel6[3], vel6[4], vel6[5]});
    hand.ApplyForce(mm_, d_, t);
    const std::array<double, 6>& seen = grip[k < 50 ? 0 : k - 50];
    // The intention, offset by the site's start (0, 0, 0.15): x ramps at
    // 0.1 m/s, y is held 2 cm off, z stays.
    const double p_i[3] = {0.1 * t, 0.02, 0.15};
    const double v_i[3] = {0.1, 0.0, 0.0};
    for (int i = 0; i < 3; ++i) {
      const double expected =
          200 * (p_i[i] - seen[i]) + 5 * (v_i[i] - seen[3 + i]);
      ASSERT_NEAR(hand.force_N()[i], expected, 1e-9) << "step " << k;
    }
    mj_step2(mm_, d_);
  }
  json["reaction_s"] = 2.0;
  EXPECT_THROW(Parse(json.dump()), InputError);
}

}  // namespace
}  // namespace ortholab
