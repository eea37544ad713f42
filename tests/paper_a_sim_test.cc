// Paper A's simulation protocol (experiments/paper_a/sim/, docs/paper_a.md):
// T1-T3 on spring_1dof without device limits, T1 scored per phase with
// windows that follow the stiffness event, and the nominal bone the fixed
// impedance knows in every experiment.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "experiment/runner.h"

namespace ortholab {
namespace {

// spring_1dof's servo (mjcf/spring_1dof.xml): the bone is seen in series
// with it, so the fixed impedance's steady error is kd (f_r - k_s (x_d -
// x_e)) / (kd + k_s) with k_s = kp k_e / (kp + k_e) (docs/spec.md).
constexpr double kServoKpNpm = 4e4;
constexpr double kKdNpm = 800.0;

double Series(double ke_Npm) {
  return kServoKpNpm * ke_Npm / (kServoKpNpm + ke_Npm);
}

double FixedImpedanceError(double f_r_N, double ke_Npm, double x_d_m) {
  const double k_s = Series(ke_Npm);
  return kKdNpm * (f_r_N - k_s * x_d_m) / (kKdNpm + k_s);
}

ExperimentSpec Load(const std::string& file,
                    const std::vector<std::string>& sets = {}) {
  return LoadExperiment("experiments/paper_a/" + file + ".json", sets);
}

RunOutput RunSim(const std::string& file,
                 const std::vector<std::string>& sets = {}) {
  ExperimentSpec spec = Load(file, sets);
  ModelPtr model = LoadExperimentModel(spec);
  return RunExperiment(spec, model.get());
}

double Metric(const RunOutput& out, const std::string& window,
              const std::string& key) {
  const Json& m = window.empty() ? out.metrics : out.metrics["windows"][window];
  EXPECT_TRUE(m.contains(key) && m[key].is_number()) << window << "." << key;
  return m.value(key, NAN);
}

// The bone's stiffness and rest position as the spec's environment.initial
// sets them (NAN when it does not).
void InitialBone(const Json& spec, double* ke_Npm, double* xe_m) {
  *ke_Npm = *xe_m = NAN;
  for (const Json& s : spec["environment"]["initial"]) {
    if (s["element"] != "tendon" || s["name"] != "bone") continue;
    if (s["field"] == "stiffness") *ke_Npm = s["value"].get<double>();
    if (s["field"] == "spring_length") *xe_m = s["value"].get<double>();
  }
}

const char* const kSimFiles[] = {"t1_impedance", "t1_adaptive",  "t2_impedance",
                                 "t2_adaptive",  "t3_impedance", "t3_adaptive"};

TEST(PaperASimTest, RunsOnTheOneDofPlantWithoutDeviceLimits) {
  for (const char* name : kSimFiles) {
    const Json spec = ExperimentToJson(Load(std::string("sim/") + name));
    EXPECT_NE(spec["model"].get<std::string>().find("spring_1dof.xml"),
              std::string::npos)
        << name;
    EXPECT_EQ(spec["controller"]["max_speed_mps"].get<double>(), 0.0) << name;
    EXPECT_TRUE(spec["safety"]["limits"].empty()) << name;
    double ke_Npm, xe_m;
    InitialBone(spec, &ke_Npm, &xe_m);
    EXPECT_EQ(xe_m, 0.0) << name << ": no pre-tension";
    // The paper's plant: the controller and the tables see the bone's own
    // force f_e = k_e (x - x_e), not the servo's load cell.
    EXPECT_EQ(spec["controller"]["force_signal"], "bone_force") << name;
    EXPECT_EQ(spec["metrics"]["signal"], "bone_force") << name;
  }
}

TEST(PaperASimTest, DeviceRunsScoreTheContactForceBesideTheLoadCells) {
  // Every load-cell window of a device run has a contact-force twin on the
  // bone's own force; the controller still feeds back the load cells.
  for (const std::string name :
       {"t1_impedance", "t1_adaptive", "t2_impedance", "t2_adaptive",
        "t3_impedance", "t3_adaptive", "proto_const_impedance",
        "proto_const_adaptive", "proto_sine_impedance",
        "proto_sine_adaptive"}) {
    const Json spec = ExperimentToJson(Load(name));
    EXPECT_EQ(spec["controller"]["force_signal"], "traction_force") << name;
    EXPECT_EQ(spec["metrics"]["signal"], "traction_force") << name;
    std::vector<std::string> load_cell, contact;
    for (const Json& w : spec["metrics"]["windows"]) {
      const std::string n = w["name"];
      if (w["signal"] == "bone_force") {
        contact.push_back(n);
      } else {
        EXPECT_EQ(w["signal"], "traction_force") << name << " " << n;
        load_cell.push_back(n);
      }
    }
    EXPECT_NE(std::find(contact.begin(), contact.end(), "contact"),
              contact.end())
        << name;
    for (const std::string& n : load_cell) {
      const std::string twin =
          n == "after_change" || n == "recovery" || n == "step" || n == "steady"
              ? "contact_" + n
              : n;
      EXPECT_NE(std::find(contact.begin(), contact.end(), twin), contact.end())
          << name << ": no contact-force twin of " << n;
    }
  }
}

TEST(PaperASimTest, FixedImpedanceKnowsTheNominalBoneOfItsExperiment) {
  // Both protocols: the baseline's rest point is the bone each experiment
  // starts with (T1 800 N/m; T2, T3 and the prototype 2500 N/m).
  for (const std::string name :
       {"sim/t1_impedance", "sim/t2_impedance", "sim/t3_impedance",
        "t1_impedance", "t2_impedance", "t3_impedance", "proto_const_impedance",
        "proto_sine_impedance"}) {
    const Json spec = ExperimentToJson(Load(name));
    double ke_Npm, xe_m;
    InitialBone(spec, &ke_Npm, &xe_m);
    EXPECT_EQ(spec["controller"]["nominal_ke_Npm"].get<double>(), ke_Npm)
        << name;
    EXPECT_EQ(spec["controller"]["x_d_m"].get<double>(), xe_m) << name;
  }
}

TEST(PaperASimTest, T1PhasesFollowTheStiffnessEventAndTheReference) {
  // The paper's step (6 s, 40 N) and a user's (4 s, 30 N): the windows move
  // with the event and the closed forms follow the reference.
  struct Case {
    double event_s, f_r_N;
  };
  for (const Case c : {Case{6.0, 40.0}, Case{4.0, 30.0}}) {
    RunOutput out =
        RunSim("sim/t1_impedance",
               {"environment.events.0.time_s=" + std::to_string(c.event_s),
                "reference.value=" + std::to_string(c.f_r_N)});
    ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
    // The approach ends on the last sample before the event: the bone force
    // jumps on the event's own sample.
    EXPECT_NEAR(Metric(out, "approach", "t1_s"), c.event_s - 0.001, 1e-6);
    EXPECT_DOUBLE_EQ(Metric(out, "recovery", "t0_s"), c.event_s);
    // Before the change the baseline knows the bone: x_d = f_r / 800.
    EXPECT_NEAR(Metric(out, "approach", "steady_error"),
                FixedImpedanceError(c.f_r_N, 800.0, c.f_r_N / 800.0), 1e-3);
    // After it, the bone is 1500 N/m and the baseline still places x_d for
    // 800: the force stays high by the closed form.
    EXPECT_NEAR(
        Metric(out, "recovery", "steady_error"),
        std::fabs(FixedImpedanceError(c.f_r_N, 1500.0, c.f_r_N / 800.0)), 1e-3);
    // Recovery is scored from the post-change peak: the force jumps up.
    const double peak_s = Metric(out, "recovery", "peak_time_s");
    EXPECT_GE(peak_s, c.event_s);
    EXPECT_LT(peak_s, c.event_s + 0.02);
    EXPECT_GT(Metric(out, "recovery", "peak_error"), 0.0);
  }
}

TEST(PaperASimTest, FedTheBoneForceTheAdaptiveLoopRingsAtItsStiffnessFloor) {
  RunOutput fixed1 = RunSim("sim/t1_impedance"),
            adaptive1 = RunSim("sim/t1_adaptive");
  ASSERT_EQ(adaptive1.status, RunStatus::kOk) << adaptive1.message;
  // The first step from k~_e = ke_min (x_d = f_r / k~_eq = 0.45 m) overshoots
  // without a rod-speed limit; the baseline that knows the bone does not.
  EXPECT_GT(Metric(adaptive1, "approach", "overshoot_pct"), 50.0);
  EXPECT_LT(Metric(fixed1, "approach", "overshoot_pct"), 1.0);
  EXPECT_LT(Metric(fixed1, "approach", "ah"),
            Metric(adaptive1, "approach", "ah"));
  // After the jump the loop rings through the bone force (x~_e moves
  // xi2 / k~_e = 0.8 m/(N s), too fast for the 195 rad/s servo): it swings
  // past the reference by more than the reference, then settles.
  EXPECT_GT(Metric(adaptive1, "recovery", "overshoot_pct"), 100.0);
  EXPECT_LT(Metric(adaptive1, "recovery", "steady_error"), 0.8);  // 2 % band
  EXPECT_LT(Metric(fixed1, "recovery", "ah"),
            Metric(adaptive1, "recovery", "ah"));
  for (const std::string c : {"t2", "t3"}) {
    RunOutput fixed = RunSim("sim/" + c + "_impedance");
    RunOutput adaptive = RunSim("sim/" + c + "_adaptive");
    ASSERT_EQ(adaptive.status, RunStatus::kOk) << adaptive.message;
    EXPECT_GT(Metric(adaptive, "", "ah"), Metric(fixed, "", "ah")) << c;
    EXPECT_GT(Metric(adaptive, "", "overshoot_pct"), 100.0) << c;
    EXPECT_LT(Metric(adaptive, "", "steady_error"), 0.8) << c;
    // Fed the servo's load cell instead, whose reading leads the bone's,
    // the same law never leaves the band and beats the baseline.
    RunOutput load_cell =
        RunSim("sim/" + c + "_adaptive", {"controller.force_signal=force"});
    ASSERT_EQ(load_cell.status, RunStatus::kOk) << load_cell.message;
    EXPECT_LT(Metric(load_cell, "", "ah"), Metric(fixed, "", "ah")) << c;
    EXPECT_EQ(Metric(load_cell, "", "settling_time_s"), 0.0) << c;
  }
}

TEST(PaperASimTest, KnowingTheBoneThroughTheServoZeroesTheBaselinesError) {
  // T2 held at 40 N on 2500 N/m: the nominal bone leaves the servo's
  // compliance (0.60 N); the series stiffness k_s leaves nothing.
  RunOutput nominal = RunSim("sim/t2_impedance");
  EXPECT_NEAR(Metric(nominal, "", "steady_error"),
              FixedImpedanceError(40.0, 2500.0, 40.0 / 2500.0), 1e-3);
  RunOutput series =
      RunSim("sim/t2_impedance",
             {"controller.nominal_ke_Npm=" + std::to_string(Series(2500.0))});
  EXPECT_LT(Metric(series, "", "steady_error"), 1e-6);
}

TEST(PaperASimTest, XiOneReadInMillimetresMovesTheStiffnessEstimate) {
  // xi1 [1/(m^2 s)]: the paper's 50 with x in mm is 5e7 in SI; xi2 [1/s]
  // multiplies a force error in N and has no length, so it stays 80.
  auto ke_hat = [](const RunOutput& out, double t_s) {
    const auto& col =
        out.trace.values[out.trace.Column("adaptive_impedance.ke_hat_Npm")];
    return col[static_cast<size_t>(std::lround(t_s / 0.001))];
  };
  RunOutput si = RunSim("sim/t1_adaptive");
  RunOutput mm = RunSim("sim/t1_adaptive", {"controller.xi1=5e7"});
  ASSERT_EQ(mm.status, RunStatus::kOk) << mm.message;
  // In SI k~_e stays at its 100 N/m floor through the approach (the
  // ringing after the change excites it later).
  EXPECT_LT(ke_hat(si, 5.99), 102.0);
  EXPECT_GT(ke_hat(mm, 5.99), 400.0);  // off its 100 N/m floor
  EXPECT_GT(ke_hat(mm, 11.99), 1.5 * ke_hat(mm, 5.99));  // and up with k_e
}

}  // namespace
}  // namespace ortholab
