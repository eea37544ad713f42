// Paper B's robustness experiments (experiments/paper_b/robust/): the
// controllers predict with their own MJCF, so a plant perturbed through
// environment.initial is a model mismatch; and what the drag force does and
// does not depend on (docs/paper_b.md, "Paper B's drag force").
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "experiment/runner.h"
#include "experiment/spec.h"

namespace ortholab {
namespace {

const char kRobust[] = "experiments/paper_b/robust/";

double Metric(const std::string& experiment,
              const std::vector<std::string>& overrides,
              const std::string& key) {
  ExperimentSpec spec =
      LoadExperiment(std::string(kRobust) + experiment + ".json", overrides);
  ModelPtr model = LoadExperimentModel(spec);
  RunOutput out = RunExperiment(spec, model.get());
  EXPECT_EQ(out.status, RunStatus::kOk) << out.message;
  if (!out.metrics.contains(key) || !out.metrics[key].is_number()) {
    ADD_FAILURE() << experiment << ": no metric " << key;
    return 0.0;
  }
  return out.metrics[key].get<double>();
}

// environment.initial entry 8 is link 2's mass (nominal 3.0 kg). With its
// own model file the MPC keeps predicting the nominal arm and tracks worse
// on the heavier plant; with the default model (a copy of the plant as the
// run starts, environment.initial applied) it sees the change and tracks as
// on the nominal plant.
TEST(PaperBRobustnessTest, OwnModelFileDoesNotSeeThePlantsPerturbation) {
  const std::vector<std::string> short_run = {"duration=1.0"};
  std::vector<std::string> heavy = short_run;
  heavy.push_back("environment.initial.8.value=3.9");
  std::vector<std::string> heavy_copy = heavy;
  heavy_copy.push_back("controller.model=");

  const std::string key = "max_error_j2_rad";
  const double nominal = Metric("tracking_mpc", short_run, key);
  const double mismatched = Metric("tracking_mpc", heavy, key);
  const double informed = Metric("tracking_mpc", heavy_copy, key);
  EXPECT_GT(mismatched, 1.2 * nominal);
  EXPECT_NEAR(informed, nominal, 0.05 * nominal);
}

// In a stable drag the hand pays what the admittance asks for its motion,
// D_d v + M_d a, whatever the tracker: over the whole 8 s path the PID and
// the MPC need the same mean force to within 1 %, not the paper's 84 %
// apart.
TEST(PaperBRobustnessTest, StableDragForceDoesNotDependOnTheTracker) {
  const std::string key = "mean_interaction_force_N";
  const double pid = Metric("drag_pid", {}, key);
  const double mpc = Metric("drag_mpc", {}, key);
  EXPECT_NEAR(pid, mpc, 0.01 * mpc);
  EXPECT_LT(mpc, pid);
}

// Two extra steps of sensor delay make the drag PID's velocity loops ring
// (a limit cycle): the velocity's rms error against its command grows by
// two orders of magnitude. Such a run is not a mean force to compare with
// the paper's.
TEST(PaperBRobustnessTest, DelayMakesTheDragPidsVelocityLoopRing) {
  const std::string key = "velocity_loop_rms_error_j1_radps";
  const double plain = Metric("drag_pid", {"duration=3.0"}, key);
  const double delayed =
      Metric("drag_pid", {"duration=3.0", "sensors.delay_steps=2"}, key);
  EXPECT_LT(plain, 0.002);
  EXPECT_GT(delayed, 100.0 * plain);
}

}  // namespace
}  // namespace ortholab
