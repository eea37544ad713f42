// The paper-A controllers closed-loop on a small spring plant: closed-form
// steady states of both.
#include "controllers/impedance.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "experiment/runner.h"
#include "test_util.h"

namespace ortholab {
namespace {

constexpr double kKp = 40000;  // servo stiffness of kSpringExampleMjcf
constexpr double kKe = 800;    // bone stiffness
constexpr double kXe = -0.01;  // bone rest position

// Sets the bone's rest position: MJCF cannot hold a negative springlength
// (MuJoCo 2.2.2 reads it as "the length at qpos_spring").
Json BoneRestEnvironment() {
  return {{"initial",
           {{{"element", "tendon"},
             {"name", "bone"},
             {"field", "spring_length"},
             {"value", kXe}}}}};
}

class ImpedanceLoopTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_.Write("spring.xml", kSpringExampleMjcf); }
  RunOutput Run(const Json& controller, double duration_s) {
    Json doc = {{"name", "loop"},
                {"model", "spring.xml"},
                {"duration", duration_s},
                {"controller", controller},
                {"reference", {{"type", "constant"}, {"value", 40.0}}},
                {"environment", BoneRestEnvironment()},
                {"metrics", {{"signal", "force"}, {"reference", "ref"}}}};
    ExperimentSpec spec = ParseExperiment(doc, dir_.File("spec.json"));
    ModelPtr model = LoadExperimentModel(spec);
    return RunExperiment(spec, model.get());
  }
  static double Last(const RunOutput& out, const std::string& column) {
    return out.trace.values[out.trace.Column(column)].back();
  }
  testing::TempDir dir_;
};

TEST_F(ImpedanceLoopTest, FixedImpedanceWithNominalBoneHasTheClosedFormError) {
  // The servo in series with the bone: k_s = kp k_e / (kp + k_e).
  const double ks = kKp * kKe / (kKp + kKe), kd = 800, fr = 40;
  for (double nominal : {0.0, 800.0, 1500.0}) {
    RunOutput out = Run(
        {{"type", "impedance"}, {"x_d_m", kXe}, {"nominal_ke_Npm", nominal}},
        3.0);
    ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
    const double x_d = kXe + (nominal > 0 ? fr / nominal : 0.0);
    const double e_ss = kd * (fr - ks * (x_d - kXe)) / (kd + ks);
    EXPECT_NEAR(fr - Last(out, "force"), e_ss, 1e-6)
        << "nominal k_e " << nominal;
    EXPECT_NEAR(Last(out, "impedance.x_d_m"), x_d, 1e-12);
  }
}

TEST_F(ImpedanceLoopTest, AdaptiveWithPaperGainsTracksTheForce) {
  // Paper A's gains and k~_e(0) = x~_e(0) = 0 (lifted to ke_min).
  RunOutput out = Run({{"type", "adaptive_impedance"},
                       {"xi1", 50},
                       {"xi2", 80},
                       {"ke0_Npm", 0},
                       {"xe0_m", 0},
                       {"ke_min_Npm", 800}},
                      4.0);
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  ASSERT_FALSE(out.metrics["settling_time_s"].is_null());
  EXPECT_LT(out.metrics["settling_time_s"].get<double>(), 1.0);
  // At rest f~ = f, kd (x_c - x_d) = -f and the servo deflects f / kp, so
  // e = f_r / (kp (1/k~ + 1/kd) + 1): the servo's compliance, not the law,
  // leaves this residual (zero for an ideal position loop).
  const double k_hat = Last(out, "adaptive_impedance.ke_hat_Npm");
  const double e = 40.0 / (kKp * (1.0 / k_hat + 1.0 / 800.0) + 1.0);
  EXPECT_NEAR(40.0 - Last(out, "force"), e, 1e-6);
  // The estimated force matches the measured one.
  EXPECT_NEAR(Last(out, "adaptive_impedance.f_hat_N"), Last(out, "force"),
              1e-6);
}

TEST_F(ImpedanceLoopTest, AdaptiveStartsAtZeroEstimateWithoutDividingByZero) {
  RunOutput out =
      Run({{"type", "adaptive_impedance"}, {"ke0_Npm", 0}, {"ke_min_Npm", 100}},
          0.5);
  // Finite throughout (the run would be `diverged` otherwise) and the
  // projection holds k~ at or above its floor.
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  for (double k :
       out.trace.values[out.trace.Column("adaptive_impedance.ke_hat_Npm")]) {
    ASSERT_GE(k, 100.0);
  }
}

TEST(AdaptiveImpedanceConfigTest, RejectsNonPositiveFloor) {
  Json bad = {{"type", "adaptive_impedance"}, {"ke_min_Npm", 0}};
  EXPECT_THROW(ParseControllerSpec(bad, "x.json", "controller"), InputError);
}

}  // namespace
}  // namespace ortholab

namespace ortholab {
namespace {

// The estimator alone: under a sine reference (excitation) and with the
// bone's own force as the measurement, k~_e and x~_e converge to the bone.
RunOutput RunEstimation(const std::string& force_signal, double duration_s) {
  testing::TempDir dir;
  dir.Write("spring.xml", kSpringExampleMjcf);
  Json doc = {{"name", "estimation"},
              {"model", "spring.xml"},
              {"duration", duration_s},
              {"controller",
               {{"type", "adaptive_impedance"},
                {"xi1", 1e4},
                {"xi2", 3.0},
                {"ke_min_Npm", 100.0},
                {"force_signal", force_signal}}},
              {"reference",
               {{"type", "sine"},
                {"offset", 20.0},
                {"amplitude", 10.0},
                {"frequency_hz", 0.5}}},
              {"environment", BoneRestEnvironment()},
              {"sensors",
               {{"derived",
                 {{{"name", "bone_force"},
                   {"type", "tendon_force"},
                   {"tendon", "bone"}}}}}},
              {"metrics", {{"signal", "force"}, {"reference", "ref"}}}};
  ExperimentSpec spec = ParseExperiment(doc, dir.File("spec.json"));
  ModelPtr model = LoadExperimentModel(spec);
  return RunExperiment(spec, model.get());
}

double LastOf(const RunOutput& out, const std::string& column) {
  return out.trace.values[out.trace.Column(column)].back();
}

TEST(AdaptiveEstimationTest, EstimatesConvergeToTheBoneUnderExcitation) {
  RunOutput out = RunEstimation("bone_force", 30.0);
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  EXPECT_NEAR(LastOf(out, "adaptive_impedance.ke_hat_Npm"), kKe, 0.02 * kKe);
  EXPECT_NEAR(LastOf(out, "adaptive_impedance.xe_hat_m"), kXe,
              0.02 * std::fabs(kXe));
}

TEST(AdaptiveEstimationTest, LoadCellInertiaBiasesTheFitByMassOmegaSquared) {
  // The servo's load cell reads k_e (x - x_e) + m xdd; under a sine of
  // angular frequency w, xdd = -w^2 (x - mean x), so the best fit is
  // k' = k_e - m w^2 (1 kg carriage, w = pi rad/s): 790.1 N/m, not 800.
  RunOutput out = RunEstimation("force", 30.0);
  ASSERT_EQ(out.status, RunStatus::kOk) << out.message;
  const double w = 2 * M_PI * 0.5, k_fit = kKe - 1.0 * w * w;
  EXPECT_NEAR(LastOf(out, "adaptive_impedance.ke_hat_Npm"), k_fit, 0.003 * kKe);
}

}  // namespace
}  // namespace ortholab
