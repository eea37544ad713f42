// The 3-link arm and reference Jacobians shared by linearize_test.cc (the
// selections against MuJoCo) and linearize_stirling_test.cc (the
// linearizer's output, state, schemes and input checks).
#pragma once

#include <mujoco/mujoco.h>

#include <string>
#include <vector>

#include "model/linearize.h"
#include "plant/plant.h"
#include "test_models.h"

namespace ortholab::testing {

// A 3-link arm with gravity, joint damping and an extra first-order (filter)
// actuator, so the state has an `act` entry that no selected joint owns.
// Contacts are off: the step is smooth in every coordinate.
inline std::string ArmXml(const std::string& integrator = "Euler",
                          const std::string& joint_extra = "") {
  using testing::JointElements;
  const std::string hinge = R"(type="hinge" axis="0 1 0")";
  return testing::ArmMjcf(
      R"(<option timestep="0.001" gravity="0 0 -9.81" integrator=")" +
          integrator + R"(">
           <flag contact="disable"/>
         </option>
         <default><joint damping="0.3" )" +
          joint_extra + "/></default>",
      {{R"(name="j1" type="hinge" axis="0 0 1")", 0.3, 2},
       {R"(name="j2" )" + hinge, 0.25, 1.5, 0.025},
       {R"(name="j3" damping="0.1" )" + hinge, 0.2, 1, 0.02,
        R"(<site name="ee" pos="0.2 0 0"/>)"}},
      testing::Section(
          "actuator",
          JointElements("motor", {{"m1", "j1"}, {"m2", "j2"}, {"m3", "j3"}}) +
              JointElements("general", {{"aux", "j3",
                                         R"(dyntype="filter" dynprm="0.05" )"
                                         R"(gainprm="0.5")"}})));
}

struct Arm {
  ModelPtr model;
  DataPtr data;
};

// The arm at a generic moving state (no symmetry hides a wrong index).
inline Arm MakeArm(const std::string& xml) {
  Arm a;
  a.model = LoadModelFromString(xml);
  a.data.reset(mj_makeData(a.model.get()));
  mjData* d = a.data.get();
  const double qpos[] = {0.3, -0.5, 0.8}, qvel[] = {0.2, -0.4, 0.6};
  const double ctrl[] = {0.5, -1.0, 0.3, 0.7};
  for (int i = 0; i < 3; ++i) d->qpos[i] = qpos[i], d->qvel[i] = qvel[i];
  for (int i = 0; i < 4; ++i) d->ctrl[i] = ctrl[i];
  d->act[0] = 0.2;
  d->time = 0.123;
  // A realistic warmstart: the state after a step from here, as in a run.
  mj_forward(a.model.get(), d);
  for (int i = 0; i < 3; ++i) d->qacc_warmstart[i] = d->qacc[i];
  return a;
}

inline Eigen::VectorXd Ctrl(const mjData* d,
                            const std::vector<int>& actuators) {
  Eigen::VectorXd tau(actuators.size());
  for (size_t i = 0; i < actuators.size(); ++i) tau(i) = d->ctrl[actuators[i]];
  return tau;
}

// MuJoCo's own centered transition Jacobians, restricted to the selected
// joints' dofs (A: [dqpos; dqvel; dact] tangent space) and actuators.
inline void MujocoJacobians(const mjModel* m, mjData* d, double eps,
                            const std::vector<int>& joints,
                            const std::vector<int>& actuators,
                            Eigen::MatrixXd* A, Eigen::MatrixXd* B) {
  const int nx = 2 * m->nv + m->na, k = static_cast<int>(joints.size());
  std::vector<mjtNum> a(nx * nx), b(nx * m->nu);
  mjd_transitionFD(m, d, eps, 1, a.data(), b.data(), nullptr, nullptr);
  // Row-major: a[row * nx + col].
  std::vector<int> idx;
  for (int j : joints) idx.push_back(m->jnt_dofadr[j]);
  for (int j : joints) idx.push_back(m->nv + m->jnt_dofadr[j]);
  A->resize(2 * k, 2 * k);
  B->resize(2 * k, k);
  for (int r = 0; r < 2 * k; ++r) {
    for (int c = 0; c < 2 * k; ++c) (*A)(r, c) = a[idx[r] * nx + idx[c]];
    for (int c = 0; c < k; ++c) (*B)(r, c) = b[idx[r] * m->nu + actuators[c]];
  }
}

// xi = [q; qd] of the selected joints in `d`.
inline Eigen::VectorXd SelectedState(const mjModel* m, const mjData* d,
                                     const std::vector<int>& joints) {
  const int k = static_cast<int>(joints.size());
  Eigen::VectorXd xi(2 * k);
  for (int i = 0; i < k; ++i) {
    xi(i) = d->qpos[m->jnt_qposadr[joints[i]]];
    xi(k + i) = d->qvel[m->jnt_dofadr[joints[i]]];
  }
  return xi;
}

// The straightforward approach the skipping linearizer must reproduce: a
// fresh copy of the data and a full mj_step per evaluation.
inline void PlainJacobians(const mjModel* m, const mjData* d, double h,
                           const std::vector<int>& joints,
                           const std::vector<int>& actuators,
                           Eigen::MatrixXd* A, Eigen::MatrixXd* B) {
  const int k = static_cast<int>(joints.size());
  DataPtr s(mj_makeData(m));
  auto next = [&](int coord, double delta) {
    mj_copyData(s.get(), m, d);
    if (coord < k)
      s->qpos[m->jnt_qposadr[joints[coord]]] += delta;
    else if (coord < 2 * k)
      s->qvel[m->jnt_dofadr[joints[coord - k]]] += delta;
    else
      s->ctrl[actuators[coord - 2 * k]] += delta;
    mj_step(m, s.get());
    return SelectedState(m, s.get(), joints);
  };
  A->resize(2 * k, 2 * k);
  B->resize(2 * k, k);
  for (int c = 0; c < 3 * k; ++c) {
    Eigen::VectorXd col = (next(c, h) - next(c, -h)) / (2 * h);
    if (c < 2 * k)
      A->col(c) = col;
    else
      B->col(c - 2 * k) = col;
  }
}

inline Eigen::VectorXd StepSelected(const mjModel* m, const mjData* d,
                                    const std::vector<int>& joints,
                                    const std::vector<int>& actuators,
                                    const Eigen::VectorXd& xi,
                                    const Eigen::VectorXd& tau) {
  const int k = static_cast<int>(joints.size());
  DataPtr s(mj_makeData(m));
  mj_copyData(s.get(), m, d);
  for (int i = 0; i < k; ++i) {
    s->qpos[m->jnt_qposadr[joints[i]]] = xi(i);
    s->qvel[m->jnt_dofadr[joints[i]]] = xi(k + i);
    s->ctrl[actuators[i]] = tau(i);
  }
  mj_step(m, s.get());
  return SelectedState(m, s.get(), joints);
}

}  // namespace ortholab::testing
