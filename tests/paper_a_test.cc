// Paper A's claims on the shipped experiments (experiments/paper_a/), so a
// regression of either controller or of the fixator model fails CI.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>

#include "experiment/runner.h"

namespace ortholab {
namespace {

RunOutput RunShipped(const std::string& name,
                     const std::vector<std::string>& sets = {}) {
  ExperimentSpec spec =
      LoadExperiment("experiments/paper_a/" + name + ".json", sets);
  ModelPtr model = LoadExperimentModel(spec);
  return RunExperiment(spec, model.get());
}

class PaperAOrdering : public ::testing::TestWithParam<std::string> {};

TEST_P(PaperAOrdering, AdaptiveBeatsFixedImpedanceInAhAndSettles) {
  RunOutput fixed = RunShipped(GetParam() + "_impedance");
  RunOutput adaptive = RunShipped(GetParam() + "_adaptive");
  ASSERT_EQ(fixed.status, RunStatus::kOk) << fixed.message;
  ASSERT_EQ(adaptive.status, RunStatus::kOk) << adaptive.message;
  EXPECT_LT(adaptive.metrics["ah"].get<double>(),
            fixed.metrics["ah"].get<double>());
  EXPECT_TRUE(adaptive.metrics["settled"].get<bool>());
}

INSTANTIATE_TEST_SUITE_P(Cases, PaperAOrdering, ::testing::Values("t1", "t3"));

TEST(PaperATest, T2FixedImpedanceThatKnowsTheTibiaBeatsAdaptive) {
  // The paper's reading of the baseline: it knows the experiment's bone
  // (2500 N/m). On the ramp both then settle at once and the fixed
  // impedance, with no estimate to converge, has the smaller AH: the
  // paper's T2 ordering is not reproduced on the device protocol.
  RunOutput fixed = RunShipped("t2_impedance");
  RunOutput adaptive = RunShipped("t2_adaptive");
  ASSERT_EQ(fixed.status, RunStatus::kOk) << fixed.message;
  ASSERT_EQ(adaptive.status, RunStatus::kOk) << adaptive.message;
  EXPECT_EQ(fixed.metrics["settling_time_s"].get<double>(), 0.0);
  EXPECT_EQ(adaptive.metrics["settling_time_s"].get<double>(), 0.0);
  EXPECT_LT(fixed.metrics["ah"].get<double>(),
            adaptive.metrics["ah"].get<double>());
}

TEST(PaperATest, T1AdaptiveRecoversFromTheStiffnessChangeAndFixedDoesNot) {
  RunOutput fixed = RunShipped("t1_impedance");
  RunOutput adaptive = RunShipped("t1_adaptive");
  const Json& fa = fixed.metrics["windows"]["after_change"];
  const Json& aa = adaptive.metrics["windows"]["after_change"];
  EXPECT_TRUE(aa["settled"].get<bool>());
  EXPECT_LT(aa["steady_error"].get<double>(),
            0.8);  // inside the 2 % band of 40 N
  EXPECT_FALSE(fa["settled"].get<bool>());
  // Fixed impedance on the stiffer bone: e = kd (f_r - k (x_d - x_e)) / (kd +
  // k) with k = 1500 in series with the rods (3 kp = 1.5e5 N/m) and x_d - x_e =
  // 40 / 800 m: about -12 N.
  const double k = 1500.0 * 1.5e5 / (1500.0 + 1.5e5),
               e = 800 * (40 - k * 0.05) / (800 + k);
  EXPECT_NEAR(fa["steady_error"].get<double>(), std::fabs(e), 0.1);
}

TEST(PaperATest, DefaultTractionLimitStopsT1AtTheStiffnessJump) {
  // At the change the bone force jumps by 700 N/m x 50 mm = 35 N, to 75 N:
  // with the prototype's 75 N limit the run ends there, as a status.
  RunOutput out = RunShipped("t1_adaptive", {"safety.limits.0.max_abs=75"});
  EXPECT_EQ(out.status, RunStatus::kSafetyLimit);
  EXPECT_GE(out.sim_time_s, 6.0);
  EXPECT_LT(out.sim_time_s, 6.1);
}

}  // namespace
}  // namespace ortholab

namespace ortholab {
namespace {

TEST(PaperATest, StiffnessEventTakesEffectAtTheFirstStepAtOrAfterSixSeconds) {
  RunOutput out = RunShipped("t1_adaptive");
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  const auto& t = out.trace.values[0];
  const auto& bone = out.trace.values[out.trace.Column("bone_force")];
  const auto& length = out.trace.values[out.trace.Column("bone_length")];
  // Row k is the state at k ms; bone_force = k_e (L - L0) with L0 = -25 mm.
  ASSERT_DOUBLE_EQ(t[6000], 6.0);
  EXPECT_NEAR(bone[5999] / (length[5999] + 0.025), 800.0, 1e-6);
  EXPECT_NEAR(bone[6000] / (length[6000] + 0.025), 1500.0, 1e-6);
}

}  // namespace
}  // namespace ortholab

// The force spikes at push-rod reversals (docs/paper_a.md, "The spikes at
// push-rod reversals"): the load cells read the servos' actuator force, which
// is the bone force plus the inertial force of the moving mass; when the rate
// limiter flips the command from +v_max to -v_max in one step, the servos'
// proportional term jumps by kp_total * 2 v_max dt before the mass has moved.
namespace ortholab {
namespace {

struct SpikeRun {
  RunOutput out;
  double moving_mass_kg = 0.0;  // moving ring, tibia and the three rods
  double kp_total_Npm = 0.0;    // the three push-rod servos in parallel
  double dt_s = 0.0;
};

SpikeRun RunT1ForSpikes(const std::string& name,
                        const std::vector<std::string>& sets = {}) {
  ExperimentSpec spec =
      LoadExperiment("experiments/paper_a/" + name + ".json", sets);
  ModelPtr model = LoadExperimentModel(spec);
  SpikeRun r;
  for (const char* body : {"moving_ring", "tibia", "rod1", "rod2", "rod3"}) {
    const int id = mj_name2id(model.get(), mjOBJ_BODY, body);
    EXPECT_GE(id, 0) << body;
    r.moving_mass_kg += model->body_mass[id];
  }
  for (const char* rod : {"rod1", "rod2", "rod3"}) {
    const int id = mj_name2id(model.get(), mjOBJ_ACTUATOR, rod);
    EXPECT_GE(id, 0) << rod;
    r.kp_total_Npm += model->actuator_gainprm[id * mjNGAIN];
  }
  r.out = RunExperiment(spec, model.get());
  r.dt_s = r.out.trace.values[0][1] - r.out.trace.values[0][0];
  return r;
}

// Rows to look at: after the first 10 ms (the start-up transient) and away
// from the stiffness event's 50 ms (the bone force itself jumps there).
bool Away(double t_s) { return t_s > 0.01 && (t_s < 5.9995 || t_s > 6.05); }

// Largest |load cells - bone| on the rows where the command turns over.
double LargestReversalSpike(const Trace& tr) {
  const auto& t = tr.values[0];
  const auto& u = tr.values[tr.Column("u.rod1")];
  const auto& cells = tr.values[tr.Column("traction_force")];
  const auto& bone = tr.values[tr.Column("bone_force")];
  double largest = 0.0;
  for (size_t k = 2; k < tr.rows(); ++k) {
    const bool turns = (u[k] - u[k - 1]) * (u[k - 1] - u[k - 2]) < 0.0;
    if (turns && Away(t[k])) {
      largest = std::max(largest, std::fabs(cells[k] - bone[k]));
    }
  }
  return largest;
}

TEST(PaperASpikeTest, LoadCellsMinusBoneIsTheMovingMassTimesItsAcceleration) {
  SpikeRun r = RunT1ForSpikes("t1_adaptive");
  ASSERT_EQ(r.out.status, RunStatus::kOk) << r.out.message;
  const Trace& tr = r.out.trace;
  const auto& t = tr.values[0];
  const auto& v = tr.values[tr.Column("traction_vel")];
  const auto& cells = tr.values[tr.Column("traction_force")];
  const auto& bone = tr.values[tr.Column("bone_force")];
  double worst_N = 0.0, largest_N = 0.0;
  for (size_t k = 0; k + 1 < tr.rows(); ++k) {
    if (!Away(t[k])) continue;
    // Semi-implicit Euler: the state of row k+1 has v + a dt.
    const double inertia_N = r.moving_mass_kg * (v[k + 1] - v[k]) / r.dt_s;
    worst_N = std::max(worst_N, std::fabs(cells[k] - bone[k] - inertia_N));
    largest_N = std::max(largest_N, std::fabs(cells[k] - bone[k]));
  }
  EXPECT_NEAR(r.moving_mass_kg, 0.7, 1e-12);
  EXPECT_GT(largest_N, 5.0);  // the spikes are there ...
  EXPECT_LT(worst_N, 0.01);   // ... and every newton of them is m a
}

TEST(PaperASpikeTest, ReversalSpikeIsTheServoAnsweringTheRateLimitersFlip) {
  // Full-speed reversal: the command's step changes by 2 v_max dt at once.
  for (double v_max : {0.02, 0.01}) {
    SpikeRun r = RunT1ForSpikes(
        "t1_adaptive", {"controller.max_speed_mps=" + std::to_string(v_max)});
    ASSERT_EQ(r.out.status, RunStatus::kOk) << r.out.message;
    const double predicted_N = r.kp_total_Npm * 2.0 * v_max * r.dt_s;
    EXPECT_NEAR(LargestReversalSpike(r.out.trace), predicted_N, 1e-3)
        << "v_max " << v_max;
  }
  EXPECT_NEAR(1.5e5 * 2.0 * 0.02 * 0.001, 6.0, 1e-12);  // the +-6 N seen
}

TEST(PaperASpikeTest, BoneSeesNoSpikeAndItGoesWithoutTheRateLimiter) {
  SpikeRun limited = RunT1ForSpikes("t1_impedance");
  ASSERT_EQ(limited.out.status, RunStatus::kOk) << limited.out.message;
  const Trace& tr = limited.out.trace;
  const auto& t = tr.values[0];
  const auto& bone = tr.values[tr.Column("bone_force")];
  double bone_step_N = 0.0;
  for (size_t k = 1; k < tr.rows(); ++k) {
    if (Away(t[k]))
      bone_step_N = std::max(bone_step_N, std::fabs(bone[k] - bone[k - 1]));
  }
  EXPECT_GT(LargestReversalSpike(tr), 5.0);
  EXPECT_LT(bone_step_N, 0.1);  // 20 mm/s x 1 ms x 1500 N/m = 0.03 N
  // The impedance's own command is smooth (a second-order filter): without
  // the limiter it turns over with no velocity jump and the spike is gone.
  SpikeRun free = RunT1ForSpikes(
      "t1_impedance", {"controller.max_speed_mps=0", "safety.limits=[]"});
  ASSERT_EQ(free.out.status, RunStatus::kOk) << free.out.message;
  EXPECT_LT(LargestReversalSpike(free.out.trace), 1.0);
}

}  // namespace
}  // namespace ortholab
