// `ortholab tune`: finds a closed-form optimum, keeps to its bounds, resumes
// without simulating again, penalises failed runs and rejects bad input.
#include "sweep/tune.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "controllers/impedance.h"
#include "core/error.h"
#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using testing::ReadAll;
using testing::TempDir;

constexpr double kKp = 40000;  // servo stiffness of kSpringExampleMjcf
constexpr double kKe = 800;    // its bone stiffness; rest position 0
constexpr double kFr = 40;     // N, constant force reference

// Fixed impedance on the spring plant, short enough for many evaluations.
constexpr char kSpec[] = R"({
  "name": "tune_spring",
  "model": "spring.xml",
  "duration": 1.5,
  "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800,
                 "x_d_m": 0.0},
  "reference": {"type": "constant", "value": 40},
  "metrics": {"signal": "force", "reference": "ref"}
})";

class TuneTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.Write("spring.xml", kSpringExampleMjcf);
    spec_ = dir_.Write("spec.json", kSpec);
  }
  TuneOptions Options(const std::vector<std::string>& params,
                      const std::string& out) {
    TuneOptions o;
    o.experiment = spec_;
    o.params = params;
    o.out_dir = dir_.File(out);
    return o;
  }
  Json History(const std::string& out) {
    return Json::parse(ReadAll(dir_.File(out + "/history.json")));
  }
  // The InputError message of RunTune(o), or "" if it did not throw one.
  static std::string InputErrorOf(const TuneOptions& o) {
    try {
      RunTune(o);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  TempDir dir_;
  std::string spec_;
};

TEST_F(TuneTest, FindsTheClosedFormRestPoint) {
  // e_ss = kd (f_r - k_s (x_d - x_e)) / (kd + k_s) vanishes at
  // x_d = x_e + f_r / k_s, k_s = kp k_e / (kp + k_e).
  const double ks = kKp * kKe / (kKp + kKe);
  const double x_opt = kFr / ks;
  for (const char* algorithm : {"bobyqa", "sbplx"}) {
    TuneOptions o = Options({"controller.x_d_m=0:0.1"}, algorithm);
    o.objective = "steady_error";
    o.algorithm = algorithm;
    o.max_evals = 40;
    TuneOutcome out = RunTune(o);
    const Json& best = out.best;
    EXPECT_NEAR(best["params"]["controller.x_d_m"].get<double>(), x_opt, 1e-5)
        << algorithm;
    EXPECT_LT(best["objective"].get<double>(), 0.01) << algorithm;
    // The start (x_d = 0) has the closed-form error kd f_r / (kd + k_s).
    EXPECT_NEAR(best["start"]["objective"].get<double>(),
                800 * kFr / (800 + ks), 0.05);
    EXPECT_EQ(best["start"]["params"]["controller.x_d_m"], 0.0);
    EXPECT_GT(best["improvement"]["absolute"].get<double>(), 19.0);
    EXPECT_LE(out.evaluations, 40);
    Json h = History(algorithm);
    EXPECT_EQ(h["evaluations"][0]["params"]["controller.x_d_m"], 0.0);
    EXPECT_EQ(h["evaluations"].size(), best["evaluations"].get<size_t>());
  }
}

TEST_F(TuneTest, OnEvaluationIsCalledOncePerEvaluationWithTheBest) {
  TuneOptions o = Options({"controller.kd=200:2000"}, "cb");
  o.max_evals = 5;
  std::vector<int> indices;
  std::vector<double> objectives, bests;
  o.on_evaluation = [&](int index, int max_evals, double objective,
                        double best) {
    EXPECT_EQ(max_evals, 5);
    indices.push_back(index);
    objectives.push_back(objective);
    bests.push_back(best);
  };
  const TuneOutcome out = RunTune(o);
  ASSERT_EQ(static_cast<int>(indices.size()), out.evaluations);
  for (size_t i = 0; i < indices.size(); ++i) {
    EXPECT_EQ(indices[i], static_cast<int>(i));
    EXPECT_LE(bests[i], objectives[i]);
    if (i > 0) EXPECT_LE(bests[i], bests[i - 1]);
  }
  EXPECT_EQ(bests.back(), out.best["objective"].get<double>());
}

TEST_F(TuneTest, EveryEvaluationIsInsideTheBounds) {
  struct Case {
    const char* algorithm;
    int evals;
  };
  for (Case c : {Case{"direct", 25}, Case{"crs2", 25}, Case{"bobyqa", 25},
                 Case{"neldermead", 25}}) {
    TuneOptions o = Options(
        {"controller.kd=200:3000", "controller.bd=20:400:log"}, c.algorithm);
    o.max_evals = c.evals;
    o.objective = "ah+0.1*rms_error";
    RunTune(o);
    Json h = History(c.algorithm);
    ASSERT_GE(h["evaluations"].size(), 5u) << c.algorithm;
    for (const auto& e : h["evaluations"]) {
      double kd = e["params"]["controller.kd"],
             bd = e["params"]["controller.bd"];
      EXPECT_GE(kd, 200.0) << c.algorithm;
      EXPECT_LE(kd, 3000.0) << c.algorithm;
      EXPECT_GE(bd, 20.0) << c.algorithm;
      EXPECT_LE(bd, 400.0) << c.algorithm;
      EXPECT_LT(e["objective"].get<double>(), kTunePenalty) << c.algorithm;
    }
  }
}

TEST_F(TuneTest, StartIsClampedIntoTheBounds) {
  TuneOptions o = Options({"controller.kd=1000:2000"}, "clamp");
  o.max_evals = 1;
  TuneOutcome out = RunTune(o);
  EXPECT_EQ(out.evaluations, 1);
  EXPECT_EQ(out.best["start"]["params"]["controller.kd"], 1000.0);
  EXPECT_EQ(out.best["params"]["controller.kd"], 1000.0);
}

TEST_F(TuneTest, RerunResumesWithoutSimulating) {
  for (const char* algorithm : {"bobyqa", "crs2"}) {
    TuneOptions o =
        Options({"controller.kd=200:3000", "controller.bd=20:400:log"},
                std::string("resume_") + algorithm);
    o.algorithm = algorithm;
    o.max_evals = 15;
    o.seed = 7;
    TuneOutcome first = RunTune(o);
    EXPECT_GT(first.runs_executed, 0);
    const std::string best = ReadAll(o.out_dir + "/best.json");
    const std::string history = ReadAll(o.out_dir + "/history.csv");
    auto folders = [&] {
      return std::distance(fs::directory_iterator(o.out_dir + "/runs"),
                           fs::directory_iterator());
    };
    const auto n_runs = folders();
    EXPECT_EQ(n_runs, first.runs_executed);
    TuneOutcome second = RunTune(o);
    EXPECT_EQ(second.runs_executed, 0) << algorithm;
    EXPECT_EQ(second.runs_reused, second.evaluations) << algorithm;
    EXPECT_EQ(folders(), n_runs);
    EXPECT_EQ(ReadAll(o.out_dir + "/best.json"), best) << algorithm;
    EXPECT_EQ(ReadAll(o.out_dir + "/history.csv"), history) << algorithm;
  }
}

TEST_F(TuneTest, ResumeRerunsAnEmptiedOrEditedResult) {
  TuneOptions o = Options({"controller.kd=200:3000"}, "edited");
  o.max_evals = 6;
  TuneOutcome first = RunTune(o);
  const std::string best = ReadAll(o.out_dir + "/best.json");
  const std::string history = ReadAll(o.out_dir + "/history.csv");
  // The start's run: its metrics emptied; the best run: a metric edited.
  const Json h = History("edited");
  const std::string start_id = h["evaluations"][0]["scenarios"][0]["id"];
  const std::string best_id = first.best["runs"][0];
  for (const auto& [id, empty] : std::vector<std::pair<std::string, bool>>{
           {start_id, true}, {best_id, false}}) {
    const std::string path = o.out_dir + "/runs/" + id + "/result.json";
    Json r = Json::parse(ReadAll(path));
    if (empty) {
      r["metrics"] = Json::object();
    } else {
      r["metrics"]["ah"] = -1.0;
    }
    dir_.Write("edited/runs/" + id + "/result.json", r.dump(2) + "\n");
  }
  TuneOutcome second = RunTune(o);
  EXPECT_EQ(second.runs_executed, start_id == best_id ? 1 : 2);
  EXPECT_EQ(ReadAll(o.out_dir + "/best.json"), best);
  EXPECT_EQ(ReadAll(o.out_dir + "/history.csv"), history);
}

// The cache holds only while the files hold: the model edited (the same
// physics, other bytes) reruns every cached run, and says why.
TEST_F(TuneTest, AnEditedModelFileRerunsTheCachedRuns) {
  TuneOptions o = Options({"controller.kd=200:3000"}, "inputs");
  o.max_evals = 5;
  const TuneOutcome first = RunTune(o);
  const std::string history = ReadAll(o.out_dir + "/history.csv");
  EXPECT_EQ(RunTune(o).runs_executed, 0);
  dir_.Write("spring.xml", std::string(kSpringExampleMjcf) + "<!-- -->\n");
  const TuneOutcome second = RunTune(o);
  EXPECT_EQ(second.runs_executed, first.runs_executed);
  EXPECT_EQ(second.runs_rerun, first.runs_executed);
  EXPECT_EQ(second.rerun_message, std::to_string(first.runs_executed) +
                                      " variants rerun: spring.xml changed");
  EXPECT_EQ(ReadAll(o.out_dir + "/history.csv"), history);
  EXPECT_EQ(RunTune(o).runs_executed, 0);
}

TEST_F(TuneTest, FailedEvaluationsGetThePenalty) {
  // md must be > 0: the spec rejects part of this range.
  TuneOptions o = Options({"controller.md=-1:2"}, "fail");
  o.algorithm = "direct";
  o.max_evals = 12;
  TuneOutcome out = RunTune(o);
  Json h = History("fail");
  int failed = 0;
  for (const auto& e : h["evaluations"]) {
    const Json& s = e["scenarios"][0];
    if (e["params"]["controller.md"].get<double>() <= 0) {
      EXPECT_EQ(s["status"], "error");
      EXPECT_EQ(e["objective"].get<double>(), kTunePenalty);
      ++failed;
    } else {
      EXPECT_EQ(s["status"], "ok");
    }
  }
  EXPECT_GT(failed, 0);
  EXPECT_GT(out.best["params"]["controller.md"].get<double>(), 0.0);
  EXPECT_LT(out.best["objective"].get<double>(), kTunePenalty);
  EXPECT_NE(ReadAll(dir_.File("fail/history.csv")).find(",error,"),
            std::string::npos);
}

TEST_F(TuneTest, RunsThatHitASafetyLimitGetThePenalty) {
  // A rest point far past the optimum pushes the force over the limit.
  Json doc = Json::parse(kSpec);
  doc["safety"] =
      Json::parse(R"({"limits": [{"signal": "force", "max_abs": 45.0}]})");
  TuneOptions o = Options({"controller.x_d_m=0:0.2"}, "safety");
  o.experiment = dir_.Write("safety.json", doc.dump());
  o.objective = "steady_error";
  o.algorithm = "direct";
  o.max_evals = 15;
  TuneOutcome out = RunTune(o);
  int stopped = 0;
  const Json h = History("safety");
  for (const auto& e : h["evaluations"]) {
    if (e["scenarios"][0]["status"] == "safety_limit") {
      EXPECT_EQ(e["objective"].get<double>(), kTunePenalty);
      ++stopped;
    }
  }
  EXPECT_GT(stopped, 0);
  EXPECT_LT(out.best["objective"].get<double>(), 20.0);
}

TEST_F(TuneTest, AggregatesOverScenarios) {
  // A second scenario with a stiffer bone: the mean and the max differ.
  Json other = Json::parse(kSpec);
  other["name"] = "stiff_bone";
  other["environment"] = {{"initial",
                           {{{"element", "tendon"},
                             {"name", "bone"},
                             {"field", "stiffness"},
                             {"value", 1600.0}}}}};
  std::string file = dir_.Write("stiff.json", other.dump());
  for (const char* agg : {"mean", "max"}) {
    TuneOptions o = Options({"controller.x_d_m=0:0.1"}, agg);
    o.scenarios = {file};
    o.objective = "steady_error";
    o.aggregate = agg;
    o.max_evals = 6;
    RunTune(o);
    const Json h = History(agg);
    for (const auto& e : h["evaluations"]) {
      ASSERT_EQ(e["scenarios"].size(), 2u);
      double a = e["scenarios"][0]["objective"],
             b = e["scenarios"][1]["objective"];
      EXPECT_DOUBLE_EQ(e["objective"].get<double>(), std::string(agg) == "mean"
                                                         ? (a + b) / 2
                                                         : std::max(a, b));
    }
  }
}

TEST_F(TuneTest, BadInputNamesTheOptionAndPath) {
  struct Case {
    std::vector<std::string> params;
    std::string objective, algorithm;
    std::string expected;  // substring of the error
  };
  const std::vector<Case> cases = {
      {{"controller.nope=1:2"}, "ah", "bobyqa", "--param: controller.nope:"},
      {{"controller.kd=5:5"},
       "ah",
       "bobyqa",
       "--param: controller.kd: expected LO < HI"},
      {{"controller.kd=9:5"},
       "ah",
       "bobyqa",
       "--param: controller.kd: expected LO < HI"},
      {{"controller.bd=0:10:log"},
       "ah",
       "bobyqa",
       "--param: controller.bd: a log range needs LO > 0"},
      {{"controller.bd=1:10:lin"}, "ah", "bobyqa", "--param: controller.bd:"},
      {{"controller.bd=a:10"},
       "ah",
       "bobyqa",
       "--param: controller.bd: expected numbers"},
      {{"controller.force_signal=0:1"},
       "ah",
       "bobyqa",
       "--param: controller.force_signal: expected a numeric field"},
      {{"controller.kd=1:2", "controller.kd=3:4"},
       "ah",
       "bobyqa",
       "--param: controller.kd: given twice"},
      {{}, "ah", "bobyqa", "--param"},
      {{"controller.kd=100:900"}, "ah+", "bobyqa", "--objective: ah+:"},
      {{"controller.kd=100:900"}, "x*ah", "bobyqa", "--objective: x*ah:"},
      {{"controller.kd=100:900"},
       "windows..ah",
       "bobyqa",
       "--objective: windows..ah:"},
      {{"controller.kd=100:900"},
       "0.5*ahh",
       "bobyqa",
       "--objective: ahh: no such metric"},
      {{"controller.kd=100:900"},
       "ah",
       "newton",
       "--algorithm: newton: unknown algorithm"},
  };
  int k = 0;
  for (const auto& c : cases) {
    TuneOptions o = Options(c.params, "bad" + std::to_string(k++));
    o.objective = c.objective;
    o.algorithm = c.algorithm;
    o.max_evals = 3;
    std::string message = InputErrorOf(o);
    EXPECT_NE(message.find(c.expected), std::string::npos)
        << "got \"" << message << "\", expected \"" << c.expected << "\"";
  }
  TuneOptions o = Options({"controller.kd=100:900"}, "bad_agg");
  o.aggregate = "median";
  EXPECT_NE(InputErrorOf(o).find("--aggregate: median"), std::string::npos);
  o = Options({"controller.kd=100:900"}, "bad_evals");
  o.max_evals = 0;
  EXPECT_NE(InputErrorOf(o).find("--max-evals"), std::string::npos);
  // A scenario that lacks a tuned path.
  Json other = Json::parse(kSpec);
  other["controller"] = {{"type", "adaptive_impedance"}};
  o = Options({"controller.x_d_m=0:0.1"}, "bad_scenario");
  o.scenarios = {dir_.Write("adaptive.json", other.dump())};
  std::string message = InputErrorOf(o);
  EXPECT_NE(message.find("--param: controller.x_d_m:"), std::string::npos)
      << message;
  EXPECT_NE(message.find("adaptive.json"), std::string::npos) << message;
}

TEST(TuneParseTest, ParamsAndObjectives) {
  TuneParam p = ParseTuneParam("controller.bd=10:500:log");
  EXPECT_EQ(p.path, "controller.bd");
  EXPECT_EQ(p.lo, 10);
  EXPECT_EQ(p.hi, 500);
  EXPECT_TRUE(p.log);
  EXPECT_FALSE(ParseTuneParam("controller.kd=-1:2e3").log);
  auto terms =
      ParseObjective("0.5*ah + 2*windows.after_change.steady_error+rms_error");
  ASSERT_EQ(terms.size(), 3u);
  EXPECT_EQ(terms[0].weight, 0.5);
  EXPECT_EQ(terms[0].key, "ah");
  EXPECT_EQ(terms[1].weight, 2);
  EXPECT_EQ(terms[1].key, "windows.after_change.steady_error");
  EXPECT_EQ(terms[2].weight, 1);
  EXPECT_EQ(terms[2].key, "rms_error");
}

}  // namespace
}  // namespace ortholab
