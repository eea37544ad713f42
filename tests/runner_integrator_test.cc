// The run loop under each integrator (experiment/runner.cc): it steps as
// mj_step does for the model's integrator, with constraints and contacts.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "experiment/runner.h"
#include "runner_test_fixture.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::kSpringXml;
using testing::RunnerTest;
using testing::SpringSpec;

// --- Integrators: the run loop steps as mj_step does for the model's.

// A damped pendulum on a motor, or (`contact`) a two-link arm whose driven
// first joint is pushed into its limit while the free second link falls onto
// a floor: constraints and contacts inside the step.
std::string IntegratorModel(const std::string& integrator, bool contact) {
  const std::string option =
      R"(<option timestep="0.001" integrator=")" + integrator + R"("/>)";
  if (!contact) {
    return "<mujoco>" + option + R"(
      <worldbody><body name="link">
        <joint name="j" type="hinge" axis="0 1 0" damping="0.3" armature="1"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.02" mass="1"/>
      </body></worldbody>
      <actuator><motor name="m" joint="j"/></actuator>
      <sensor><jointpos name="q" joint="j"/><jointvel name="qd" joint="j"/></sensor>
    </mujoco>)";
  }
  return "<mujoco>" + option + R"(
    <worldbody>
      <geom name="floor" type="plane" pos="0 0 -0.25" size="1 1 0.1"/>
      <body name="l1">
        <joint name="j" type="hinge" axis="0 1 0" limited="true" range="-0.2 0.2" damping="0.1" armature="1"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
        <body name="l2" pos="0.3 0 0">
          <joint name="j2" type="hinge" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="0.5"/>
        </body>
      </body>
    </worldbody>
    <actuator><motor name="m" joint="j"/></actuator>
    <sensor><jointpos name="q" joint="j"/><jointvel name="qd" joint="j"/></sensor>
  </mujoco>)";
}

// pid3 holding joint j at 0.5 rad (past the arm's limit) for 0.4 s.
Json IntegratorSpec() {
  return {{"name", "integrator"},
          {"model", "model.xml"},
          {"duration", 0.4},
          {"controller",
           {{"type", "pid3"},
            {"joints", {"j"}},
            {"actuators", {"m"}},
            {"position_signals", {"q"}},
            {"velocity_signals", {"qd"}}}},
          {"reference",
           {{{"type", "constant"}, {"value", 0.5}},
            {{"type", "constant"}, {"value", 0.0}}}},
          {"metrics", {{"signal", "q"}, {"reference", "ref_0"}}}};
}

// qpos and qvel after every step, and the controls each step applied.
struct StateTrace {
  std::vector<double> states, controls;
};

// The run loop's states on model.xml.
StateTrace RunLoopStates(const ExperimentSpec& spec) {
  ModelPtr model = LoadExperimentModel(spec);
  StateTrace t;
  auto hook = [&](const mjModel* m, mjData* d, long,
                  const std::vector<std::string>&, const double*, bool) {
    t.states.insert(t.states.end(), d->qpos, d->qpos + m->nq);
    t.states.insert(t.states.end(), d->qvel, d->qvel + m->nv);
    t.controls.insert(t.controls.end(), d->ctrl, d->ctrl + m->nu);
  };
  RunOutput out = RunExperiment(spec, model.get(), hook);
  EXPECT_EQ(out.status, RunStatus::kOk) << out.message;
  return t;
}

// A hand loop of mj_step from the run's start (reset, mj_forward), each
// step with the controls the run loop applied at it.
std::vector<double> MjStepStates(const std::string& xml,
                                 const std::vector<double>& controls) {
  ModelPtr model = LoadModelFromString(xml);
  const mjModel* m = model.get();
  DataPtr data(mj_makeData(m));
  mjData* d = data.get();
  mj_resetData(m, d);
  mj_forward(m, d);
  std::vector<double> states;
  for (size_t k = 0; k * m->nu < controls.size(); ++k) {
    std::copy_n(controls.begin() + k * m->nu, m->nu, d->ctrl);
    mj_step(m, d);
    states.insert(states.end(), d->qpos, d->qpos + m->nq);
    states.insert(states.end(), d->qvel, d->qvel + m->nv);
  }
  return states;
}

// Bit for bit: == on doubles, and the first step that differs.
long FirstDifference(const std::vector<double>& a,
                     const std::vector<double>& b) {
  if (a.size() != b.size()) return 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::memcmp(&a[i], &b[i], sizeof(double)) != 0)
      return static_cast<long>(i);
  }
  return -1;
}

TEST_F(RunnerTest, EveryIntegratorStepsAsMjStepDoes) {
  for (bool contact : {false, true}) {
    for (const char* integrator : {"Euler", "RK4", "implicit"}) {
      SCOPED_TRACE(std::string(integrator) +
                   (contact ? ", arm" : ", pendulum"));
      const std::string xml = IntegratorModel(integrator, contact);
      dir_.Write("model.xml", xml);
      const StateTrace run = RunLoopStates(Spec(IntegratorSpec()));
      ASSERT_EQ(run.controls.size(), 400u);
      EXPECT_EQ(FirstDifference(run.states, MjStepStates(xml, run.controls)),
                -1);
      if (std::string(integrator) == "Euler") continue;
      // The same controls under Euler go elsewhere: the test can tell.
      EXPECT_NE(FirstDifference(run.states,
                                MjStepStates(IntegratorModel("Euler", contact),
                                             run.controls)),
                -1);
    }
  }
}

TEST_F(RunnerTest, TheArmModelTouchesItsLimitAndTheFloor) {
  // What EveryIntegratorStepsAsMjStepDoes relies on: its arm's steps solve
  // a joint limit and a contact.
  dir_.Write("model.xml", IntegratorModel("RK4", true));
  ExperimentSpec spec = Spec(IntegratorSpec());
  ModelPtr model = LoadExperimentModel(spec);
  bool limit = false, contact = false;
  auto hook = [&](const mjModel*, mjData* d, long,
                  const std::vector<std::string>&, const double*, bool) {
    for (int i = 0; i < d->nefc; ++i) {
      limit |= d->efc_type[i] == mjCNSTR_LIMIT_JOINT;
      contact |= d->efc_type[i] == mjCNSTR_CONTACT_PYRAMIDAL;
    }
  };
  ASSERT_EQ(RunExperiment(spec, model.get(), hook).status, RunStatus::kOk);
  EXPECT_TRUE(limit);
  EXPECT_TRUE(contact);
}

TEST_F(RunnerTest, UnderRk4ATendonForceIsTheRowsState) {
  // The spring's bone tendon is x itself (coef 1, spring length 0): its
  // force is exactly 800 x of the row's position, under RK4 as under Euler
  // (whose step leaves the start's tendon lengths; RK4's leaves its last
  // inner stage's).
  std::string xml = kSpringXml;
  xml.replace(xml.find("<option "), 8, R"(<option integrator="RK4" )");
  dir_.Write("spring.xml", xml);
  Json doc = SpringSpec();
  doc["duration"] = 0.05;
  doc["sensors"] = {
      {"derived",
       {{{"name", "bone_N"}, {"type", "tendon_force"}, {"tendon", "bone"}}}}};
  RunOutput out = Run(doc);
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  const std::vector<double>& x = out.trace.values[out.trace.Column("position")];
  const std::vector<double>& f = out.trace.values[out.trace.Column("bone_N")];
  ASSERT_EQ(x.size(), f.size());
  ASSERT_NE(x.back(), 0.0);
  for (size_t k = 0; k < x.size(); ++k) ASSERT_EQ(f[k], 800 * x[k]) << k;
}

}  // namespace
}  // namespace ortholab
