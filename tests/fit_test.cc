// The fit driver (sweep/fit.h) with hand-made targets: a parameter is set
// only in the experiments that have its field, held-out targets stay out of
// the objective, the loss is the sum of squares or the sum, bad options are
// refused.
#include "sweep/fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "controllers/impedance.h"
#include "core/error.h"
#include "report/results_store.h"
#include "store_edit_util.h"
#include "test_models.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::TempDir;

const std::string kSpec = testing::SpringImpedanceSpec("fit_spring", "0.3");

FitTarget Target(const std::string& id, const std::string& experiment,
                 double paper, bool holdout) {
  FitTarget t;
  t.id = id;
  t.protocol = "p";
  t.experiment = experiment;
  t.metric = "steady_error";
  t.compare = "equal";
  t.paper = paper;
  t.tolerance = 1.0;
  t.residual = [paper](double x) { return std::fabs(x - paper); };
  t.holdout = holdout;
  return t;
}

class FitTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.Write("spring.xml", kSpringExampleMjcf);
    Json adaptive = Json::parse(kSpec);
    adaptive["name"] = "fit_adaptive";
    adaptive["controller"] = {{"type", "adaptive_impedance"}};
    o_.experiments = {
        {"fit_spring", dir_.Write("spring.json", kSpec)},
        {"fit_adaptive", dir_.Write("adaptive.json", adaptive.dump())}};
    o_.targets = {Target("spring", "fit_spring", 5.0, false),
                  Target("adaptive", "fit_adaptive", 0.0, true)};
    o_.params = {"controller.x_d_m=0:0.1"};
    o_.out_dir = dir_.File("fit");
    o_.max_evals = 3;
  }
  TempDir dir_;
  FitOptions o_;
};

TEST_F(FitTest, AParamIsSetOnlyWhereItsFieldIsAndHoldoutsStayOut) {
  const FitOutcome out = RunFit(o_);
  const Json& bounds = out.fit["param_bounds"][0];
  EXPECT_EQ(bounds["experiments"], Json({"fit_spring"}));
  EXPECT_EQ(bounds["unchanged_in"], Json({"fit_adaptive"}));
  // The adaptive run never changes: simulated once, reused after.
  const Json history =
      Json::parse(testing::ReadAll(dir_.File("fit/history.json")));
  const Json& evals = history["evaluations"];
  ASSERT_EQ(evals.size(), 3u);
  std::set<std::string> spring_runs;
  for (const Json& e : evals) {
    EXPECT_EQ(e["runs"]["fit_adaptive"], evals[0]["runs"]["fit_adaptive"]);
    spring_runs.insert(e["runs"]["fit_spring"].get<std::string>());
  }
  EXPECT_GT(spring_runs.size(), 1u);
  EXPECT_EQ(out.runs_executed, static_cast<int>(spring_runs.size()) + 1);
  EXPECT_EQ(out.runs_executed + out.runs_reused, 6);
  for (const Json& e : evals) {
    // The objective is the fitted residual alone (squared); the held-out
    // one is recorded beside it.
    const double fitted = e["residuals"][0];
    EXPECT_DOUBLE_EQ(e["objective"].get<double>(), fitted * fitted);
    EXPECT_GT(e["residuals"][1].get<double>(), 0.0);
  }
  EXPECT_EQ(out.fit["holdout"][0]["id"], "adaptive");

  EXPECT_EQ(out.fit["loss"], "squares");
  const double r = out.fit["fitted"][0]["residual"];
  EXPECT_DOUBLE_EQ(out.fit["objective"].get<double>(), r * r);

  // The sum: the objective is the residual itself.
  FitOptions sum = o_;
  sum.loss = "sum";
  sum.out_dir = dir_.File("fit_sum");
  const Json& f = RunFit(sum).fit;
  EXPECT_DOUBLE_EQ(f["objective"].get<double>(),
                   f["fitted"][0]["residual"].get<double>());
}

// A discrete field (a unit reading) is tried at every value, each with its
// own continuous fit; the best branch gives the result.
TEST_F(FitTest, ADiscreteFieldIsFittedAtEveryValue) {
  FitOptions o = o_;
  o.params = {"controller.x_d_m=0:0.1", "controller.kd=400,800,1600"};
  const FitOutcome out = RunFit(o);
  const Json& choices = out.fit["choices"];
  ASSERT_EQ(choices.size(), 3u);
  const Json history =
      Json::parse(testing::ReadAll(dir_.File("fit/history.json")));
  const Json& evals = history["evaluations"];
  ASSERT_EQ(evals.size(), 9u);  // --max-evals (3) per value
  double best = 1e300;
  for (size_t b = 0; b < 3; ++b) {
    const double kd = std::vector<double>{400, 800, 1600}[b];
    EXPECT_EQ(choices[b]["choice"]["controller.kd"], kd);
    for (size_t k = 3 * b; k < 3 * b + 3; ++k)
      EXPECT_EQ(evals[k]["params"]["controller.kd"], kd) << k;
    const size_t at = choices[b]["best_eval"];
    EXPECT_GE(at, 3 * b);
    EXPECT_LT(at, 3 * b + 3);
    EXPECT_EQ(choices[b]["objective"], evals[at]["objective"]);
    best = std::min(best, choices[b]["objective"].get<double>());
  }
  EXPECT_EQ(out.fit["objective"].get<double>(), best);
  const size_t at = out.fit["best_eval"];
  EXPECT_EQ(out.fit["params"], evals[at]["params"]);
  const Json& bounds = out.fit["param_bounds"][1];
  EXPECT_EQ(bounds["path"], "controller.kd");
  EXPECT_EQ(bounds["values"], Json({400.0, 800.0, 1600.0}));
  // Without a discrete field fit.json has no "choices".
  EXPECT_FALSE(RunFit(o_).fit.contains("choices"));
}

TEST_F(FitTest, RefusesBadOptions) {
  FitOptions o = o_;
  o.loss = "median";
  EXPECT_INPUT_ERROR([&] { RunFit(o); }, "median", "expected squares or sum");
  o = o_;
  o.algorithm = "direct";
  EXPECT_INPUT_ERROR([&] { RunFit(o); }, "direct", "expected bobyqa");
  o = o_;
  o.targets[0].holdout = true;
  EXPECT_INPUT_ERROR([&] { RunFit(o); }, "", "every claim is held out");
  o = o_;
  o.params = {"controller.type=0:1"};
  EXPECT_INPUT_ERROR([&] { RunFit(o); }, "controller.type",
                     "expected a numeric field");
  o = o_;
  o.params = {"controller.x_d_m=0:1", "controller.x_d_m=0:2"};
  EXPECT_INPUT_ERROR([&] { RunFit(o); }, "controller.x_d_m", "given twice");
  o = o_;
  o.params = {"controller.kd=400,abc"};
  EXPECT_INPUT_ERROR([&] { RunFit(o); }, "controller.kd",
                     "expected PATH=V1,V2,... (numbers), got 'abc'");
  o.params = {"controller.kd=400,400"};
  EXPECT_INPUT_ERROR([&] { RunFit(o); }, "controller.kd", "listed twice");
  o.params = {"controller.kd=0:1", "controller.kd=400,800"};
  EXPECT_INPUT_ERROR([&] { RunFit(o); }, "controller.kd", "given twice");
  o = o_;
  o.jobs = 0;
  EXPECT_INPUT_ERROR([&] { RunFit(o); }, "0", "expected >= 1");
}

// --jobs runs an evaluation's experiments in parallel: fit.json and
// history.json are byte-identical to --jobs 1's, the runs are rows of the
// store DIR/runs/results.sqlite (no folder), a rerun reuses them all, and
// a row whose bytes were edited is rerun and replaced.
TEST_F(FitTest, JobsGiveTheSameFitAndARerunResumesFromTheStore) {
  FitOptions two = o_;
  two.out_dir = dir_.File("fit_jobs2");
  two.jobs = 2;
  const FitOutcome a = RunFit(o_);
  const FitOutcome b = RunFit(two);
  for (const char* f : {"/fit.json", "/history.json"})
    EXPECT_EQ(testing::ReadAll(o_.out_dir + f),
              testing::ReadAll(two.out_dir + f))
        << f;
  EXPECT_EQ(a.runs_executed, b.runs_executed);
  const std::string runs = o_.out_dir + "/runs";
  EXPECT_EQ(ResultsStore::OpenReadOnly(runs).Count(), a.runs_executed);
  for (const auto& e : std::filesystem::directory_iterator(runs))
    EXPECT_FALSE(e.is_directory()) << e.path();

  const std::string fit = testing::ReadAll(o_.out_dir + "/fit.json");
  FitOptions rerun = o_;
  rerun.jobs = 2;
  const FitOutcome again = RunFit(rerun);
  EXPECT_EQ(again.runs_executed, 0);
  EXPECT_EQ(again.runs_reused, a.runs_executed + a.runs_reused);

  const std::string id = a.fit["runs"]["fit_spring"];
  testing::EditStoredMetric(runs, id, "steady_error");  // checksum kept
  const FitOutcome third = RunFit(o_);
  EXPECT_EQ(third.runs_executed, 1);
  EXPECT_EQ(testing::ReadAll(o_.out_dir + "/fit.json"), fit);
}

}  // namespace
}  // namespace ortholab
