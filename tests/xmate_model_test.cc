// Tests of mjcf/xmate_er3pro.xml, paper B's 7-axis ROKAE xMate ER3 Pro: the
// names other code relies on, forward kinematics against an independent
// standard-DH implementation of the paper's table, the joint torque sensors
// and the wrist force/torque sensor against independently computed loads,
// gravity-compensated holding, the mass budget and the joint limits against
// the paper's trajectories.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "plant/plant.h"

namespace ortholab {
namespace {

constexpr char kModelPath[] = ORTHOLAB_TEST_SOURCE_DIR "/mjcf/xmate_er3pro.xml";
constexpr int kJoints = 7;
using Vec7 = Eigen::Matrix<double, kJoints, 1>;

// Paper B, table 1 (a = 0 for every link), in m and rad.
constexpr double kAlpha[kJoints] = {-M_PI / 2, M_PI / 2, -M_PI / 2, M_PI / 2,
                                    -M_PI / 2, M_PI / 2, 0.0};
constexpr double kD[kJoints] = {0.3415, 0.0, 0.394, 0.0, 0.366, 0.0, 0.2503};

// The paper's start pose.
Vec7 Q0() {
  Vec7 q;
  q << 0, 0, -1, M_PI / 2, M_PI / 2, 1, 0;
  return q;
}

// Standard DH: T = prod_i Rz(q_i) Tz(d_i) Tx(a_i = 0) Rx(alpha_i); base frame
// = world frame. Returns DH frame 7 (the flange) in the world.
Eigen::Isometry3d DhForwardKinematics(const Vec7& q) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int i = 0; i < kJoints; ++i) {
    t.rotate(Eigen::AngleAxisd(q[i], Eigen::Vector3d::UnitZ()));
    t.translate(Eigen::Vector3d(0, 0, kD[i]));
    t.rotate(Eigen::AngleAxisd(kAlpha[i], Eigen::Vector3d::UnitX()));
  }
  return t;
}

// The model, loaded once and shared read-only (each test copies it in a Plant).
const mjModel* Base() {
  static ModelPtr model = LoadModel(kModelPath);
  return model.get();
}

std::string Numbered(const char* prefix, int i) {
  return prefix + std::to_string(i + 1);
}

class XmateModel : public ::testing::Test {
 protected:
  XmateModel() : plant_(Base()) {}

  mjModel* m() { return plant_.model(); }
  mjData* d() { return plant_.data(); }

  int Id(mjtObj type, const std::string& name) {
    return mj_name2id(m(), type, name.c_str());
  }
  double Sensor(const std::string& channel) {
    int adr = plant_.FindChannel(channel);
    EXPECT_GE(adr, 0) << "no sensor channel " << channel;
    return adr < 0 ? NAN : d()->sensordata[adr];
  }
  Eigen::Vector3d Sensor3(const std::string& name) {
    return {Sensor(name + "_x"), Sensor(name + "_y"), Sensor(name + "_z")};
  }
  // A site's position and orientation (world).
  Eigen::Vector3d SitePos(const char* name) {
    int id = Id(mjOBJ_SITE, name);
    EXPECT_GE(id, 0) << "no site " << name;
    return Eigen::Map<const Eigen::Vector3d>(d()->site_xpos +
                                             3 * std::max(id, 0));
  }
  Eigen::Matrix3d SiteRot(const char* name) {
    int id = Id(mjOBJ_SITE, name);
    EXPECT_GE(id, 0) << "no site " << name;
    // site_xmat is row-major.
    return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
        d()->site_xmat + 9 * std::max(id, 0));
  }
  // Puts the arm at rest at q and runs mj_forward.
  void SetPose(const Vec7& q) {
    mj_resetData(m(), d());
    for (int i = 0; i < kJoints; ++i) d()->qpos[i] = q[i];
    mj_forward(m(), d());
  }
  // Each motor exactly holds the bias force (gravity at rest), then forward.
  void HoldWithGravityCompensation() {
    for (int i = 0; i < kJoints; ++i) d()->ctrl[i] = d()->qfrc_bias[i];
    mj_forward(m(), d());
  }
  Vec7 RandomPose(std::mt19937& rng) {
    Vec7 q;
    for (int i = 0; i < kJoints; ++i) {
      const double* r = m()->jnt_range + 2 * i;
      q[i] = std::uniform_real_distribution<double>(r[0], r[1])(rng);
    }
    return q;
  }
  int TotalWarnings() {
    int n = 0;
    for (int w = 0; w < mjNWARNING; ++w) n += d()->warning[w].number;
    return n;
  }

  Plant plant_;
};

TEST_F(XmateModel, LoadsWithEveryRequiredName) {
  EXPECT_DOUBLE_EQ(m()->opt.timestep, 0.001);
  EXPECT_EQ(m()->opt.integrator, mjINT_EULER);
  EXPECT_DOUBLE_EQ(m()->opt.gravity[0], 0.0);
  EXPECT_DOUBLE_EQ(m()->opt.gravity[1], 0.0);
  EXPECT_DOUBLE_EQ(m()->opt.gravity[2], -9.81);

  ASSERT_EQ(m()->nq, kJoints);
  ASSERT_EQ(m()->nv, kJoints);
  ASSERT_EQ(m()->nu, kJoints);
  ASSERT_EQ(m()->njnt, kJoints);
  // 7 jointpos + 7 jointvel + 7 three-axis joint torques + wrist force/torque
  // + end-effector and intention-point positions.
  EXPECT_EQ(m()->nsensor, 7 + 7 + 7 + 2 + 2);
  // + the end-effector and intention-point positions (framepos).
  EXPECT_EQ(m()->nsensordata, 7 + 7 + 7 * 3 + 2 * 3 + 2 * 3);

  for (int i = 0; i < kJoints; ++i) {
    const int j = Id(mjOBJ_JOINT, Numbered("j", i));
    ASSERT_EQ(j, i) << "joint j" << i + 1 << " (dof order = joint order)";
    EXPECT_EQ(m()->jnt_type[j], mjJNT_HINGE);
    EXPECT_TRUE(m()->jnt_limited[j]);
    EXPECT_LT(m()->jnt_range[2 * j], 0.0);
    EXPECT_GT(m()->jnt_range[2 * j + 1], 0.0);
    EXPECT_EQ(m()->jnt_bodyid[j], Id(mjOBJ_BODY, Numbered("link", i)));
    // Friction, damping and reflected rotor inertia in the documented ranges.
    const int dof = m()->jnt_dofadr[j];
    EXPECT_GE(m()->dof_damping[dof], 0.5);
    EXPECT_LE(m()->dof_damping[dof], 2.0);
    EXPECT_GE(m()->dof_frictionloss[dof], 0.2);
    EXPECT_LE(m()->dof_frictionloss[dof], 1.0);
    EXPECT_GE(m()->dof_armature[dof], 0.05);
    EXPECT_LE(m()->dof_armature[dof], 0.5);

    const int a = plant_.FindActuator(Numbered("motor", i));
    ASSERT_GE(a, 0) << "motor" << i + 1;
    EXPECT_EQ(m()->actuator_trntype[a], mjTRN_JOINT);
    EXPECT_EQ(m()->actuator_trnid[2 * a], j);
    EXPECT_EQ(m()->actuator_dyntype[a], mjDYN_NONE);
    EXPECT_EQ(m()->actuator_gaintype[a], mjGAIN_FIXED);
    EXPECT_EQ(m()->actuator_biastype[a], mjBIAS_NONE);
    EXPECT_DOUBLE_EQ(m()->actuator_gear[6 * a], 1.0);
    EXPECT_DOUBLE_EQ(m()->actuator_gainprm[mjNGAIN * a], 1.0);
    EXPECT_TRUE(m()->actuator_ctrllimited[a]);
    EXPECT_FALSE(m()->actuator_forcelimited[a]);
    EXPECT_DOUBLE_EQ(m()->actuator_ctrlrange[2 * a],
                     -m()->actuator_ctrlrange[2 * a + 1]);

    const int q = Id(mjOBJ_SENSOR, Numbered("q", i));
    const int qd = Id(mjOBJ_SENSOR, Numbered("qd", i));
    const int jt = Id(mjOBJ_SENSOR, Numbered("jt", i));
    ASSERT_GE(q, 0);
    ASSERT_GE(qd, 0);
    ASSERT_GE(jt, 0);
    EXPECT_EQ(m()->sensor_type[q], mjSENS_JOINTPOS);
    EXPECT_EQ(m()->sensor_type[qd], mjSENS_JOINTVEL);
    EXPECT_EQ(m()->sensor_objid[q], j);
    EXPECT_EQ(m()->sensor_objid[qd], j);
    EXPECT_EQ(m()->sensor_type[jt], mjSENS_TORQUE);
    EXPECT_EQ(m()->sensor_dim[jt], 3);
    const int site = Id(mjOBJ_SITE, Numbered("jt", i) + "_site");
    ASSERT_GE(site, 0);
    EXPECT_EQ(m()->sensor_objid[jt], site);
    EXPECT_EQ(m()->site_bodyid[site], m()->jnt_bodyid[j]);
    for (const char* axis : {"_x", "_y", "_z"}) {
      EXPECT_GE(plant_.FindChannel(Numbered("jt", i) + axis), 0);
    }
    EXPECT_GE(plant_.FindChannel(Numbered("q", i)), 0);
    EXPECT_GE(plant_.FindChannel(Numbered("qd", i)), 0);
  }

  // The tool: welded to link 7, carrying the wrist sensor site and `ee`.
  const int tool = Id(mjOBJ_BODY, "tool");
  ASSERT_GE(tool, 0);
  EXPECT_EQ(m()->body_parentid[tool], Id(mjOBJ_BODY, "link7"));
  EXPECT_EQ(m()->body_jntnum[tool], 0);
  for (const char* s : {"wrist", "ee"}) {
    const int id = Id(mjOBJ_SITE, s);
    ASSERT_GE(id, 0) << s;
    EXPECT_EQ(m()->site_bodyid[id], tool) << s;
  }
  const int wrist = Id(mjOBJ_SITE, "wrist");
  const int wf = Id(mjOBJ_SENSOR, "wrist_force");
  const int wt = Id(mjOBJ_SENSOR, "wrist_torque");
  ASSERT_GE(wf, 0);
  ASSERT_GE(wt, 0);
  EXPECT_EQ(m()->sensor_type[wf], mjSENS_FORCE);
  EXPECT_EQ(m()->sensor_type[wt], mjSENS_TORQUE);
  EXPECT_EQ(m()->sensor_objid[wf], wrist);
  EXPECT_EQ(m()->sensor_objid[wt], wrist);
  for (const char* c : {"wrist_force_x", "wrist_force_y", "wrist_force_z",
                        "wrist_torque_x", "wrist_torque_y", "wrist_torque_z"}) {
    EXPECT_GE(plant_.FindChannel(c), 0) << c;
  }

  // The intention marker: a mocap body, drawn only (no contact, see-through).
  const int intention = Id(mjOBJ_BODY, "intention");
  ASSERT_GE(intention, 0);
  EXPECT_GE(m()->body_mocapid[intention], 0);
  const int isite = Id(mjOBJ_SITE, "intention_site");
  ASSERT_GE(isite, 0);
  EXPECT_EQ(m()->site_bodyid[isite], intention);
  ASSERT_EQ(m()->body_geomnum[intention], 1);
  const int ig = m()->body_geomadr[intention];
  EXPECT_EQ(m()->geom_type[ig], mjGEOM_SPHERE);
  EXPECT_LT(m()->geom_rgba[4 * ig + 3], 1.0f);

  // Base welded to the world, a floor, a light, the `side` camera.
  const int base = Id(mjOBJ_BODY, "base");
  ASSERT_GE(base, 0);
  EXPECT_EQ(m()->body_parentid[base], 0);
  EXPECT_EQ(m()->body_jntnum[base], 0);
  EXPECT_EQ(m()->body_parentid[Id(mjOBJ_BODY, "link1")], base);
  const int floor = Id(mjOBJ_GEOM, "floor");
  ASSERT_GE(floor, 0);
  EXPECT_EQ(m()->geom_type[floor], mjGEOM_PLANE);
  EXPECT_GE(m()->nlight, 1);
  EXPECT_GE(Id(mjOBJ_CAMERA, "side"), 0);

  // No geom takes part in collisions: only the joint limits constrain motion.
  for (int g = 0; g < m()->ngeom; ++g) {
    EXPECT_EQ(m()->geom_contype[g], 0) << ObjectName(m(), mjOBJ_GEOM, g);
    EXPECT_EQ(m()->geom_conaffinity[g], 0) << ObjectName(m(), mjOBJ_GEOM, g);
  }
}

// The joint-torque sites sit on their joint's axis with z along it, so
// channel jtN_z is the torque about joint N.
TEST_F(XmateModel, JointTorqueSitesLieOnTheJointAxes) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    SetPose(trial == 0 ? Q0() : RandomPose(rng));
    for (int i = 0; i < kJoints; ++i) {
      const int site = Id(mjOBJ_SITE, Numbered("jt", i) + "_site");
      Eigen::Map<const Eigen::Vector3d> anchor(d()->xanchor + 3 * i);
      Eigen::Map<const Eigen::Vector3d> axis(d()->xaxis + 3 * i);
      Eigen::Map<const Eigen::Vector3d> pos(d()->site_xpos + 3 * site);
      Eigen::Vector3d z(d()->site_xmat[9 * site + 2],
                        d()->site_xmat[9 * site + 5],
                        d()->site_xmat[9 * site + 8]);
      EXPECT_LT((pos - anchor).norm(), 1e-12) << "jt" << i + 1;
      EXPECT_LT((z - axis).norm(), 1e-12) << "jt" << i + 1;
    }
  }
}

// `ee` is DH frame 7 of the paper's table read as standard DH. Both sides are
// double-precision products of seven transforms (round-off ~1e-15); 1e-9 m /
// 1e-9 in the rotation entries is far below any geometric mistake (the
// smallest length in the model is 1e-3 m, the smallest angle 90 deg).
TEST_F(XmateModel, EndEffectorMatchesIndependentStandardDh) {
  SetPose(Q0());
  // The paper's start pose, worked out by hand: the flange points along +x
  // at (0.44805, -0.30798, 0.7355) m, near the paper's x >= 0.45 m bound.
  EXPECT_NEAR(SitePos("ee")[0], 0.448051, 1e-6);
  EXPECT_NEAR(SitePos("ee")[1], -0.307978, 1e-6);
  EXPECT_NEAR(SitePos("ee")[2], 0.7355, 1e-9);
  EXPECT_LT((SiteRot("ee").col(2) - Eigen::Vector3d::UnitX()).norm(), 1e-9);

  std::mt19937 rng(2024);
  for (int trial = 0; trial < 21; ++trial) {
    const Vec7 q = trial == 0 ? Q0() : RandomPose(rng);
    SetPose(q);
    const Eigen::Isometry3d t = DhForwardKinematics(q);
    EXPECT_LT((SitePos("ee") - t.translation()).norm(), 1e-9)
        << "trial " << trial << " q = " << q.transpose();
    EXPECT_LT((SiteRot("ee") - t.rotation()).cwiseAbs().maxCoeff(), 1e-9)
        << "trial " << trial;
    // The wrist sensor frame is the flange frame too.
    EXPECT_LT((SitePos("wrist") - t.translation()).norm(), 1e-9);
    EXPECT_LT((SiteRot("wrist") - t.rotation()).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_EQ(d()->ncon, 0) << "no contacts anywhere in the workspace";
  }
  // q = 0: the arm points straight up, 1.3518 m tall.
  SetPose(Vec7::Zero());
  EXPECT_LT((SitePos("ee") - Eigen::Vector3d(0, 0, 1.3518)).norm(), 1e-12);
}

// Gravity torques computed without MuJoCo's dynamics: the weight of every
// body outboard of joint N (its subtree) about the joint axis, negated (the
// torque the joint must supply). Positions come from MuJoCo's kinematics,
// already checked against DH above.
Vec7 IndependentGravityTorques(const mjModel* m, const mjData* d) {
  Vec7 tau = Vec7::Zero();
  Eigen::Map<const Eigen::Vector3d> g(m->opt.gravity);
  for (int i = 0; i < kJoints; ++i) {
    const int root = m->jnt_bodyid[i];
    Eigen::Map<const Eigen::Vector3d> anchor(d->xanchor + 3 * i);
    Eigen::Map<const Eigen::Vector3d> axis(d->xaxis + 3 * i);
    for (int b = 1; b < m->nbody; ++b) {
      int a = b;
      while (a > 0 && a != root) a = m->body_parentid[a];
      if (a != root) continue;
      Eigen::Map<const Eigen::Vector3d> com(d->xipos + 3 * b);
      tau[i] -= axis.dot((com - anchor).cross(m->body_mass[b] * g));
    }
  }
  return tau;
}

// At rest with every motor exactly holding qfrc_bias, each joint transmits
// its static gravity load, and jtN_z reads it. Tolerance 1e-9 N m on loads of
// up to ~50 N m: both sides are the same physics summed in a different order.
TEST_F(XmateModel, JointTorqueSensorsReadTheStaticGravityLoad) {
  std::mt19937 rng(99);
  for (int trial = 0; trial < 11; ++trial) {
    SetPose(trial == 0 ? Q0() : RandomPose(rng));
    const Vec7 expected = IndependentGravityTorques(m(), d());
    HoldWithGravityCompensation();
    for (int i = 0; i < kJoints; ++i) {
      EXPECT_NEAR(d()->qfrc_bias[i], expected[i], 1e-9)
          << "trial " << trial << " joint " << i + 1;
      EXPECT_NEAR(Sensor(Numbered("jt", i) + "_z"), expected[i], 1e-9)
          << "trial " << trial << " joint " << i + 1;
      EXPECT_NEAR(d()->qacc[i], 0.0, 1e-9) << "held at rest";
    }
  }
  // Not a vacuous check: at q0 joints 2 and 4 carry real loads.
  SetPose(Q0());
  EXPECT_GT(std::fabs(d()->qfrc_bias[1]), 5.0);
  EXPECT_GT(std::fabs(d()->qfrc_bias[3]), 5.0);
}

// In motion jtN_z is the torque that reaches link N: the motor's torque minus
// what the rotor inertia (armature), damping and friction take, i.e.
// qfrc_actuator + qfrc_passive + qfrc_constraint - armature qacc (an
// output-side joint torque sensor). 1e-9 N m: the same dynamics in body and
// joint space, round-off only.
TEST_F(XmateModel, JointTorqueSensorsInMotionReadTheTorqueAfterTheDrive) {
  SetPose(Q0());
  for (int i = 0; i < kJoints; ++i) d()->qvel[i] = 0.3;
  for (int k = 0; k < 50; ++k) {
    mj_step1(m(), d());
    for (int i = 0; i < kJoints; ++i) {
      d()->ctrl[i] = d()->qfrc_bias[i] + 2.0 * std::sin(0.01 * k + i);
    }
    mj_step2(m(), d());
  }
  mj_forward(m(), d());
  double max_drive_loss = 0.0;
  for (int i = 0; i < kJoints; ++i) {
    const double expected = d()->qfrc_actuator[i] + d()->qfrc_passive[i] +
                            d()->qfrc_constraint[i] -
                            m()->dof_armature[i] * d()->qacc[i];
    EXPECT_NEAR(Sensor(Numbered("jt", i) + "_z"), expected, 1e-9)
        << "joint " << i + 1;
    max_drive_loss =
        std::max(max_drive_loss, std::fabs(expected - d()->qfrc_actuator[i]));
  }
  EXPECT_GT(max_drive_loss, 0.1) << "the drive losses are really exercised";
}

// A force applied at `ee` through xfrc_applied on `tool` (force plus the
// moment (ee - xipos) x F that moves it to the body's centre of mass) is what
// the wrist sensor reads, as the force the arm exerts on the tool: -F, in the
// `wrist` frame. The tool's residual mass m_t would add m_t (a - g); the
// tolerance is that plus 1e-9 N of round-off.
TEST_F(XmateModel, WristSensorReadsTheForceAppliedAtTheEndEffector) {
  const int tool = Id(mjOBJ_BODY, "tool");
  const double tool_mass = m()->body_mass[tool];
  EXPECT_LE(tool_mass, 1e-6);
  std::mt19937 rng(5);
  for (int trial = 0; trial < 4; ++trial) {
    SetPose(trial == 0 ? Q0() : RandomPose(rng));
    HoldWithGravityCompensation();
    // A 10 N force in a generic direction, applied at `ee` or 0.1 m beyond it
    // along the flange axis (a lever arm the torque channel must see).
    const Eigen::Vector3d f =
        10.0 * Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
    const double lever = trial % 2 == 0 ? 0.0 : 0.1;
    const Eigen::Vector3d wrist = SitePos("wrist");
    const Eigen::Matrix3d r = SiteRot("wrist");
    const Eigen::Vector3d point = SitePos("ee") + lever * r.col(2);
    Eigen::Map<const Eigen::Vector3d> xipos(d()->xipos + 3 * tool);
    const Eigen::Vector3d torque = (point - xipos).cross(f);
    for (int k = 0; k < 3; ++k) {
      d()->xfrc_applied[6 * tool + k] = f[k];
      d()->xfrc_applied[6 * tool + 3 + k] = torque[k];
    }
    mj_forward(m(), d());
    mjtNum acc[6];  // angular then linear acceleration of the tool, world
    mj_objectAcceleration(m(), d(), mjOBJ_BODY, tool, acc, 0);
    const double tol = tool_mass * (mju_norm3(acc + 3) + 9.81) + 1e-9;
    const Eigen::Vector3d expected_force = r.transpose() * -f;
    const Eigen::Vector3d expected_torque =
        r.transpose() * -(point - wrist).cross(f);
    EXPECT_LT((Sensor3("wrist_force") - expected_force).norm(), tol)
        << "trial " << trial << " read " << Sensor3("wrist_force").transpose()
        << " expected " << expected_force.transpose();
    EXPECT_LT((Sensor3("wrist_torque") - expected_torque).norm(), tol)
        << "trial " << trial;
    // The arm is pushed (the motors only hold gravity): a real dynamic case.
    EXPECT_GT(Eigen::Map<const Vec7>(d()->qacc).norm(), 1e-3);
  }
  // With no external force the (massless) tool reads nothing.
  SetPose(Q0());
  HoldWithGravityCompensation();
  EXPECT_LT(Sensor3("wrist_force").norm(), 1e-9);
  EXPECT_LT(Sensor3("wrist_torque").norm(), 1e-9);
}

// Gravity compensation (ctrl = qfrc_bias every step) holds the start pose for
// 1 s within 1e-3 rad with friction and damping on, and without warnings.
TEST_F(XmateModel, GravityCompensationHoldsTheStartPose) {
  const Vec7 q0 = Q0();
  SetPose(q0);
  double max_dev = 0.0;
  for (int k = 0; k < 1000; ++k) {
    mj_step1(m(), d());
    for (int i = 0; i < kJoints; ++i) d()->ctrl[i] = d()->qfrc_bias[i];
    mj_step2(m(), d());
    for (int i = 0; i < kJoints; ++i) {
      max_dev = std::max(max_dev, std::fabs(d()->qpos[i] - q0[i]));
    }
  }
  EXPECT_LT(max_dev, 1e-3);
  EXPECT_EQ(TotalWarnings(), 0);
  for (int i = 0; i < kJoints; ++i) {
    EXPECT_LE(std::fabs(d()->ctrl[i]), m()->actuator_ctrlrange[2 * i + 1])
        << "the compensation torque was not clipped";
  }
}

// Kicked at 0.2 rad/s on every joint under gravity compensation, the arm is
// brought to rest by joint damping and friction (dissipative, stable at 1 ms).
TEST_F(XmateModel, DampingAndFrictionBringAKickedArmToRest) {
  SetPose(Q0());
  for (int i = 0; i < kJoints; ++i) d()->qvel[i] = 0.2;
  double max_speed = 0.0;
  for (int k = 0; k < 2000; ++k) {
    mj_step1(m(), d());
    for (int i = 0; i < kJoints; ++i) d()->ctrl[i] = d()->qfrc_bias[i];
    mj_step2(m(), d());
    for (int i = 0; i < kJoints; ++i) {
      max_speed = std::max(max_speed, std::fabs(d()->qvel[i]));
    }
  }
  EXPECT_LE(max_speed, 0.2 + 0.05) << "no energy is created";
  EXPECT_LT(Eigen::Map<const Vec7>(d()->qvel).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((Eigen::Map<const Vec7>(d()->qpos) - Q0()).cwiseAbs().maxCoeff(),
            0.1)
      << "stops near where it was kicked";
  EXPECT_EQ(TotalWarnings(), 0);
}

// Estimated masses: ER3-class arm of 15-20 kg, massless tool; inertias valid.
TEST_F(XmateModel, MassBudget) {
  double arm = 0.0;
  for (int i = 0; i < kJoints; ++i) {
    const int b = Id(mjOBJ_BODY, Numbered("link", i));
    ASSERT_GE(b, 0);
    EXPECT_GT(m()->body_mass[b], 0.5) << "link" << i + 1;
    const mjtNum* in = m()->body_inertia + 3 * b;
    for (int k = 0; k < 3; ++k) {
      EXPECT_GT(in[k], 0.0);
      EXPECT_LE(in[k], in[(k + 1) % 3] + in[(k + 2) % 3]);
    }
    arm += m()->body_mass[b];
  }
  arm += m()->body_mass[Id(mjOBJ_BODY, "tool")];
  EXPECT_GE(arm, 15.0);
  EXPECT_LE(arm, 20.0);
}

// The paper's start pose and trajectories lie inside the joint limits: joint
// 2 follows sin(2 pi/5 (t - 5/4)), joint 5 -sin(...), read either as absolute
// angles or as offsets from q0 (joint 5 then spans pi/2 +- 1). Along them the
// gravity torques stay inside the motors' torque limits.
TEST_F(XmateModel, JointLimitsContainThePaperTrajectories) {
  auto inside = [&](const Vec7& q) {
    for (int i = 0; i < kJoints; ++i) {
      if (q[i] <= m()->jnt_range[2 * i] || q[i] >= m()->jnt_range[2 * i + 1]) {
        return false;
      }
    }
    return true;
  };
  EXPECT_TRUE(inside(Q0()));
  for (int k = 0; k <= 1000; ++k) {
    const double t = 5.0 * k / 1000.0;
    const double s = std::sin(2 * M_PI / 5 * (t - 5.0 / 4));
    for (bool offset : {false, true}) {
      Vec7 q = Q0();
      q[1] = offset ? Q0()[1] + s : s;
      q[4] = offset ? Q0()[4] - s : -s;
      ASSERT_TRUE(inside(q)) << "t = " << t << " offset " << offset;
      SetPose(q);
      for (int i = 0; i < kJoints; ++i) {
        EXPECT_LT(std::fabs(d()->qfrc_bias[i]),
                  m()->actuator_ctrlrange[2 * i + 1])
            << "joint " << i + 1 << " at t = " << t;
      }
    }
  }
  // The bounds of the sinusoid themselves, with margin.
  EXPECT_LT(m()->jnt_range[2 * 1], -1.0 - 0.1);
  EXPECT_GT(m()->jnt_range[2 * 1 + 1], 1.0 + 0.1);
  EXPECT_LT(m()->jnt_range[2 * 4], -1.0 - 0.1);
  EXPECT_GT(m()->jnt_range[2 * 4 + 1], M_PI / 2 + 1.0 + 0.1);
}

}  // namespace
}  // namespace ortholab
