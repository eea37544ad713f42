// Prints what one linearisation costs at 2 and 7 joints with either
// scheme, next to one mj_step and MuJoCo's mjd_transitionFD, and where a
// step's time goes by stage. Figures only: speed targets are checked by
// `ortholab bench lin` (docs/PERFORMANCE.md), not here.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <tuple>
#include <vector>

#include "model/linearize.h"
#include "plant/plant.h"

namespace ortholab {
namespace {

// A 7-dof chain with the MDH geometry of paper B's arm when the shipped
// model is not there yet.
constexpr char kChain7[] = R"(
<mujoco>
  <option timestep="0.001" gravity="0 0 -9.81"/>
  <default><joint type="hinge" damping="1"/><geom type="capsule" size="0.04"/></default>
  <worldbody>
    <body name="b1" pos="0 0 0"><joint name="j1" axis="0 0 1"/>
      <geom fromto="0 0 0 0 0 0.34" mass="4"/>
      <body name="b2" pos="0 0 0.34"><joint name="j2" axis="0 1 0"/>
        <geom fromto="0 0 0 0 0 0.2" mass="3"/>
        <body name="b3" pos="0 0 0.2"><joint name="j3" axis="0 0 1"/>
          <geom fromto="0 0 0 0 0 0.19" mass="2.5"/>
          <body name="b4" pos="0 0 0.19"><joint name="j4" axis="0 1 0"/>
            <geom fromto="0 0 0 0 0 0.18" mass="2"/>
            <body name="b5" pos="0 0 0.18"><joint name="j5" axis="0 0 1"/>
              <geom fromto="0 0 0 0 0 0.18" mass="1.5"/>
              <body name="b6" pos="0 0 0.18"><joint name="j6" axis="0 1 0"/>
                <geom fromto="0 0 0 0 0 0.1" mass="1"/>
                <body name="b7" pos="0 0 0.1"><joint name="j7" axis="0 0 1"/>
                  <geom fromto="0 0 0 0 0 0.15" mass="0.5"/>
                  <site name="ee" pos="0 0 0.15"/>
                </body></body></body></body></body></body></body>
  </worldbody>
  <actuator>
    <motor name="motor1" joint="j1"/><motor name="motor2" joint="j2"/>
    <motor name="motor3" joint="j3"/><motor name="motor4" joint="j4"/>
    <motor name="motor5" joint="j5"/><motor name="motor6" joint="j6"/>
    <motor name="motor7" joint="j7"/>
  </actuator>
</mujoco>)";

TEST(StirlingLinearizerTiming, SevenDofArm) {
  const std::string shipped =
      std::string(ORTHOLAB_TEST_SOURCE_DIR) + "/mjcf/xmate_er3pro.xml";
  ModelPtr model;
  std::string which = "inline 7-link chain";
  if (std::filesystem::exists(shipped)) {
    try {
      model = LoadModel(shipped);
      which = "mjcf/xmate_er3pro.xml";
    } catch (const std::exception& e) {
      std::printf("could not load %s (%s): using the inline chain\n",
                  shipped.c_str(), e.what());
    }
  }
  if (!model) model = LoadModelFromString(kChain7);
  const mjModel* m = model.get();
  DataPtr data(mj_makeData(m));
  mjData* d = data.get();
  const double q0[] = {0, 0, -1, M_PI / 2, M_PI / 2, 1, 0};  // paper B start
  auto id = [&](mjtObj type, const std::string& name) {
    const int i = mj_name2id(m, type, name.c_str());
    EXPECT_GE(i, 0) << which << " lacks " << name;
    return i;
  };
  std::vector<int> all_j, all_a;
  for (int i = 1; i <= 7; ++i) {
    all_j.push_back(id(mjOBJ_JOINT, "j" + std::to_string(i)));
    all_a.push_back(id(mjOBJ_ACTUATOR, "motor" + std::to_string(i)));
  }
  const int site = id(mjOBJ_SITE, "ee");
  if (::testing::Test::HasFailure()) return;
  for (int i = 0; i < 7; ++i) d->qpos[m->jnt_qposadr[all_j[i]]] = q0[i];
  mj_forward(m, d);

  auto time_us = [&](const std::function<void()>& f, int reps) {
    f();  // warm up (first-touch of the scratch data)
    auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r) f();
    return std::chrono::duration<double, std::micro>(
               std::chrono::steady_clock::now() - t0)
               .count() /
           reps;
  };
  DataPtr s(mj_makeData(m));
  mj_copyData(s.get(), m, d);
  const double step_us = time_us([&] { mj_step(m, s.get()); }, 2000);
  for (const auto& [label, joints, actuators] :
       std::vector<std::tuple<std::string, std::vector<int>, std::vector<int>>>{
           {"m=2 (j2,j5)", {all_j[1], all_j[4]}, {all_a[1], all_a[4]}},
           {"m=7", all_j, all_a}}) {
    StirlingLinearizer lin(m, joints, actuators, site, {0, 1});
    StirlingConfig forward;
    forward.scheme = DifferenceScheme::kForward;
    StirlingLinearizer fwd(m, joints, actuators, site, {0, 1}, forward);
    Eigen::VectorXd tau = Eigen::VectorXd::Zero(joints.size());
    const double us = time_us([&] { lin.Linearize(d, tau); }, 500);
    const double fwd_us = time_us([&] { fwd.Linearize(d, tau); }, 500);
    std::printf(
        "[ %s, %s ] Linearize %.1f us, forward scheme %.1f us (one mj_step "
        "%.2f us)\n",
        which.c_str(), label.c_str(), us, fwd_us, step_us);
  }
  const int nx = 2 * m->nv + m->na;
  std::vector<mjtNum> a(nx * nx), b(nx * m->nu);
  const double fd_us = time_us(
      [&] {
        mjd_transitionFD(m, d, 1e-6, 1, a.data(), b.data(), nullptr, nullptr);
      },
      200);
  std::printf("[ %s ] mjd_transitionFD (all %d dofs, centered) %.1f us\n",
              which.c_str(), m->nv, fd_us);
  // Where the time goes: one Euler step from each stage on (what the
  // position, velocity and torque perturbations cost), with and without the
  // model's frictionloss (a constraint solve in every step).
  const int nv = m->nv;
  auto stage_us = [&](int stage) {
    return time_us(
        [&] {
          mju_copy(s->qpos, d->qpos, m->nq);
          mju_copy(s->qvel, d->qvel, nv);
          mju_copy(s->qacc_warmstart, d->qacc_warmstart, nv);
          mj_forwardSkip(m, s.get(), stage, 1);
          mj_Euler(m, s.get());
        },
        2000);
  };
  mj_copyData(s.get(), m, d);
  mj_forward(m, s.get());
  std::printf(
      "[ %s ] Euler step from stage none/pos/vel: %.2f / %.2f / %.2f us "
      "(%d frictionloss constraints)\n",
      which.c_str(), stage_us(mjSTAGE_NONE), stage_us(mjSTAGE_POS),
      stage_us(mjSTAGE_VEL), s->nefc);
}

}  // namespace
}  // namespace ortholab
