// `ortholab fit` from a claims file (app/fit_command.cc): a synthetic table
// made from a known set-up of the spring plant is fitted back from a
// perturbed start; held-out and unreachable claims are reported; bad claims
// files and flags name their file, path and what was expected.
#include <gtest/gtest.h>

#include <filesystem>

#include "controllers/impedance.h"
#include "core/files.h"
#include "experiment/spec.h"
#include "sweep/evaluate.h"
#include "test_models.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::Cli;
using testing::ReadAll;
using testing::RunCli;
using testing::TempDir;

// Fixed impedance on the spring plant; its x_d and bd are what is fitted.
// The file's own values (x_d 0, bd 100) are the perturbed start.
const std::string kSpec = testing::SpringImpedanceSpec("fit_spring", "0.6");

constexpr double kKnownXd = 0.02;  // m
constexpr double kKnownBd = 150;   // N s/m

Json Claim(const std::string& id, const std::string& metric, double paper,
           double tol_abs) {
  return {{"id", id},
          {"claim", "synthetic " + metric},
          {"paper", paper},
          {"tolerance", {{"abs", tol_abs}}},
          {"ours",
           {{{"protocol", "spring"},
             {"experiment", "fit_spring"},
             {"metric", metric}}}}};
}

class FitCommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.Write("spring.xml", kSpringExampleMjcf);
    dir_.Write("spec.json", kSpec);
    // The "paper": our own metrics at the known set-up.
    const ExperimentSpec spec = LoadExperiment(
        dir_.File("spec.json"), {"controller.x_d_m=" + std::to_string(kKnownXd),
                                 "controller.bd=" + std::to_string(kKnownBd)});
    std::string run_dir;
    known_ = RunExperimentIsolated(spec, dir_.File("known"), false, {},
                                   &run_dir)["metrics"];
  }
  // `ortholab fit` of `claims` with the two fitted fields and `flags`.
  Cli Fit(const Json& claims, const std::string& flags) {
    claims_ = dir_.Write("claims.json", claims.dump(1));
    return RunCli(dir_, "fit " + claims_ +
                            " --param controller.x_d_m=0:0.1"
                            " --param controller.bd=20:500:log --quiet --out " +
                            dir_.File("fit") + " " + flags);
  }
  static Json Claims(std::vector<Json> claims) {
    return {{"title", "synthetic table"}, {"claims", claims}};
  }
  TempDir dir_;
  Json known_;
  std::string claims_;
};

TEST_F(FitCommandTest, RecoversAKnownSetUpAndReportsHeldOutClaims) {
  const double steady = known_["steady_error"], rms = known_["rms_error"];
  const double ah = known_["ah"];
  Json claims = Claims({
      Claim("steady", "steady_error", steady, 0.02),
      Claim("rms", "rms_error", rms, 0.02),
      Claim("ah", "ah", ah, 0.05),
      // The force starts 40 N from its reference whatever the set-up.
      Claim("peak", "max_error", 10, 1),
  });
  // A relation names no number: left out, said so.
  claims["claims"].push_back(
      {{"id", "order"},
       {"claim", "below itself"},
       {"compare", "less_than"},
       {"paper_text", "x < 2 x"},
       {"ours",
        {{{"protocol", "spring"},
          {"experiment", "fit_spring"},
          {"metric", "ah"},
          {"than", {{"experiment", "fit_spring"}, {"factor", 2}}}}}}});
  const Cli r = Fit(claims, "--holdout ah --max-evals 40");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const Json fit = Json::parse(ReadAll(dir_.File("fit/fit.json")));

  // The start is far off; the fit lands on the known set-up.
  EXPECT_GT(fit["start"]["objective"].get<double>(), 100.0);
  EXPECT_NEAR(fit["params"]["controller.x_d_m"].get<double>(), kKnownXd,
              0.02 * kKnownXd);
  EXPECT_NEAR(fit["params"]["controller.bd"].get<double>(), kKnownBd,
              0.05 * kKnownBd);
  ASSERT_EQ(fit["fitted"].size(), 3u);
  for (const Json& row : fit["fitted"]) {
    if (row["id"] == "peak") continue;
    EXPECT_LE(row["residual"].get<double>(), 1.0) << row.dump();
    EXPECT_TRUE(row["within"].get<bool>()) << row.dump();
  }
  // The held-out claim is reported at the best point, never fitted.
  ASSERT_EQ(fit["holdout"].size(), 1u);
  EXPECT_EQ(fit["holdout"][0]["id"], "ah");
  EXPECT_LT(fit["holdout"][0]["residual"].get<double>(), 1.0);
  EXPECT_NEAR(fit["holdout"][0]["ours"].get<double>(), ah, 0.05);
  // The peak error is out of reach: named with its best residual
  // (|40 - 10| / 1).
  ASSERT_EQ(fit["unreachable"].size(), 1u);
  EXPECT_EQ(fit["unreachable"][0]["id"], "peak");
  EXPECT_NEAR(fit["unreachable"][0]["best_residual"].get<double>(), 30.0, 1e-6);
  ASSERT_EQ(fit["skipped"].size(), 1u);
  EXPECT_EQ(fit["skipped"][0]["id"], "order");
  EXPECT_NE(r.out.find("held-out claims (not fitted):\n  ah (fit_spring ah)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("peak (spring): best residual 30"), std::string::npos)
      << r.out;
}

TEST_F(FitCommandTest, BadClaimsAndFlagsNameFilePathAndExpected) {
  const Json claims = Claims({Claim("steady", "steady_error", 12, 0.1)});
  Cli r = Fit(claims, "--holdout steddy");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--holdout: steddy: no claim with this id in " +
                       claims_ + " (claims: steady)"),
            std::string::npos)
      << r.err;

  Json missing = claims;
  missing["claims"][0]["ours"][0]["experiment"] = "fit_bone";
  r = Fit(missing, "");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(
      r.err.find(claims_ + ": claims.0.ours.0.experiment: no experiment named "
                           "'fit_bone' beside the claims file"),
      std::string::npos)
      << r.err;

  claims_ = dir_.Write("claims.json", claims.dump(1));
  r = RunCli(dir_, "fit " + claims_ + " --param controller.ki=0:1 --out " +
                       dir_.File("fit_ki"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--param: controller.ki: no experiment the claims name "
                       "has this field (experiments: fit_spring)"),
            std::string::npos)
      << r.err;
}

}  // namespace
}  // namespace ortholab
