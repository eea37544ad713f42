// Paper B's 7-joint arm (mjcf/xmate_er3pro.xml) at the MPC experiments'
// start pose, forwarded: for the tests that linearise it.
#pragma once

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <string>
#include <vector>

#include "plant/plant.h"

namespace ortholab::testing {

struct XmateAtStart {
  ModelPtr model;
  DataPtr data;
  std::vector<int> joints;     // j1..j7
  std::vector<int> actuators;  // motor1..motor7
};

inline XmateAtStart LoadXmateAtStart() {
  XmateAtStart x;
  x.model = LoadModel(std::string(ORTHOLAB_TEST_SOURCE_DIR) +
                      "/mjcf/xmate_er3pro.xml");
  const mjModel* m = x.model.get();
  x.data.reset(mj_makeData(m));
  const double q0[] = {0, -1, -1, 1.5707963267948966, 1, 1, 0};
  for (int i = 1; i <= 7; ++i) {
    const std::string n = std::to_string(i);
    x.joints.push_back(mj_name2id(m, mjOBJ_JOINT, ("j" + n).c_str()));
    x.actuators.push_back(mj_name2id(m, mjOBJ_ACTUATOR, ("motor" + n).c_str()));
    EXPECT_GE(x.joints.back(), 0) << "j" << n;
    EXPECT_GE(x.actuators.back(), 0) << "motor" << n;
    if (x.joints.back() >= 0)
      x.data->qpos[m->jnt_qposadr[x.joints.back()]] = q0[i - 1];
  }
  mj_forward(m, x.data.get());
  return x;
}

}  // namespace ortholab::testing
