// `ortholab tune`: finds a closed-form optimum, keeps to its bounds, resumes
// without simulating again, penalises failed runs and rejects bad input.
#include "sweep/tune.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <optional>
#include <set>

#include "controllers/impedance.h"
#include "core/error.h"
#include "core/text.h"
#include "experiment/uncertainty.h"
#include "report/results_store.h"
#include "store_edit_util.h"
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
  // kSpec named `name` with bone stiffness `ke_Npm`: its file.
  std::string Bone(const std::string& name, double ke_Npm) {
    Json other = Json::parse(kSpec);
    other["name"] = name;
    other["environment"] = {{"initial",
                             {{{"element", "tendon"},
                               {"name", "bone"},
                               {"field", "stiffness"},
                               {"value", ke_Npm}}}}};
    return dir_.Write(name + ".json", other.dump());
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
  // The result.json bytes the run cache OUT/runs/ holds for run `id`.
  static std::string StoredResult(const std::string& out,
                                  const std::string& id) {
    const auto row = ResultsStore::OpenReadOnly(out + "/runs").FindById(id);
    EXPECT_TRUE(row.has_value()) << id;
    return row ? row->result : "";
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
    // The runs are rows of the cache's store, with no folder.
    auto rows = [&] {
      return ResultsStore::OpenReadOnly(o.out_dir + "/runs").Count();
    };
    const int64_t n_runs = rows();
    EXPECT_EQ(n_runs, first.runs_executed);
    for (const auto& e : fs::directory_iterator(o.out_dir + "/runs"))
      EXPECT_FALSE(e.is_directory()) << e.path();
    TuneOutcome second = RunTune(o);
    EXPECT_EQ(second.runs_executed, 0) << algorithm;
    EXPECT_EQ(second.runs_reused, second.evaluations) << algorithm;
    EXPECT_EQ(rows(), n_runs);
    EXPECT_EQ(ReadAll(o.out_dir + "/best.json"), best) << algorithm;
    EXPECT_EQ(ReadAll(o.out_dir + "/history.csv"), history) << algorithm;
  }
}

TEST_F(TuneTest, ResumeRerunsAnEmptiedOrEditedResult) {
  TuneOptions o = Options({"controller.kd=200:3000"}, "edited");
  o.max_evals = 6;
  o.layout_folders = true;  // the folders resume, as before the store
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

// A resume from the store reuses its verified rows and reruns a row whose
// bytes were edited (its checksum no longer holds), which it replaces.
TEST_F(TuneTest, ResumeFromTheStoreRerunsATamperedRow) {
  TuneOptions o = Options({"controller.kd=200:3000"}, "tampered");
  o.max_evals = 6;
  const TuneOutcome first = RunTune(o);
  const std::string best = ReadAll(o.out_dir + "/best.json");
  const std::string history = ReadAll(o.out_dir + "/history.json");
  EXPECT_EQ(RunTune(o).runs_executed, 0);
  const std::string id = first.best["runs"][0];
  const std::string runs = o.out_dir + "/runs";
  const std::string original = StoredResult(o.out_dir, id);
  testing::EditStoredMetric(runs, id, "ah");  // checksum kept
  const TuneOutcome second = RunTune(o);
  EXPECT_EQ(second.runs_executed, 1);
  EXPECT_EQ(second.runs_reused, first.runs_executed + first.runs_reused - 1);
  EXPECT_EQ(StoredResult(o.out_dir, id), original);
  EXPECT_EQ(ReadAll(o.out_dir + "/best.json"), best);
  EXPECT_EQ(ReadAll(o.out_dir + "/history.json"), history);
  EXPECT_EQ(RunTune(o).runs_executed, 0);
}

// --layout folders: a folder per run (today's layout) beside the store,
// holding the same bytes; the outputs are those of the store's layout.
TEST_F(TuneTest, LayoutFoldersWritesAFolderPerRunBesideTheStore) {
  TuneOptions store = Options({"controller.kd=200:3000"}, "as_store");
  store.max_evals = 4;
  TuneOptions folders = store;
  folders.out_dir = dir_.File("as_folders");
  folders.layout_folders = true;
  const TuneOutcome a = RunTune(store);
  const TuneOutcome b = RunTune(folders);
  EXPECT_EQ(a.runs_executed, b.runs_executed);
  for (const char* f : {"best.json", "history.json", "history.csv"})
    EXPECT_EQ(ReadAll(store.out_dir + "/" + f),
              ReadAll(folders.out_dir + "/" + f))
        << f;
  int n = 0;
  ResultsStore::OpenReadOnly(folders.out_dir + "/runs")
      .ForEach([&](const StoredRun& row) {
        EXPECT_TRUE(row.folder);
        EXPECT_EQ(ReadAll(folders.out_dir + "/runs/" + row.id + "/result.json"),
                  row.result);
        EXPECT_EQ(StoredResult(store.out_dir, row.id), row.result);
        ++n;
      });
  EXPECT_EQ(n, b.runs_executed);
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

// An expression that overflows a finite metric scores the penalty too.
TEST_F(TuneTest, AnObjectiveThatOverflowsGetsThePenalty) {
  TuneOptions o = Options({"controller.kd=200:2000"}, "overflow");
  o.objective = "1e308*ah + 1e308*ah";
  o.max_evals = 1;
  const TuneOutcome out = RunTune(o);
  EXPECT_EQ(out.best["objective"].get<double>(), kTunePenalty);
  const Json h = History("overflow");
  EXPECT_EQ(h["evaluations"][0]["scenarios"][0]["status"], "null_metric");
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
  const std::string file = Bone("stiff_bone", 1600);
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

// Every aggregate over three bones: the evaluation's objective is that
// aggregate of its cases' objectives, and best.json holds all of them.
TEST_F(TuneTest, QuantileAndCvarAggregatesOverScenarios) {
  std::vector<std::string> files;
  for (double ke : {1200.0, 1600.0, 2400.0})
    files.push_back(Bone("bone_" + std::to_string(static_cast<int>(ke)), ke));
  for (const char* agg : {"p90", "p95", "cvar90", "success"}) {
    TuneOptions o = Options({"controller.x_d_m=0:0.1"}, agg);
    o.scenarios = files;
    o.objective = "steady_error";
    o.aggregate = agg;
    o.max_evals = 4;
    const TuneOutcome out = RunTune(o);
    const Json h = History(agg);
    for (const auto& e : h["evaluations"]) {
      ASSERT_EQ(e["scenarios"].size(), 4u);
      std::vector<double> v;
      for (const auto& c : e["scenarios"]) v.push_back(c["objective"]);
      const double expected =
          std::string(agg) == "success" ? 0.0 : AggregateValues(agg, v);
      EXPECT_DOUBLE_EQ(e["objective"].get<double>(), expected) << agg;
    }
    const Json& a = out.best["aggregates"];
    std::vector<double> v;
    for (const auto& c :
         h["evaluations"][out.best["best_eval"].get<int>()]["scenarios"])
      v.push_back(c["objective"]);
    for (const char* name : {"mean", "max", "p90", "p95", "cvar90", "cvar95"})
      EXPECT_DOUBLE_EQ(a[name].get<double>(), AggregateValues(name, v)) << name;
    EXPECT_EQ(a["success"], 1.0);
    // The best point's metrics, aggregated the same way.
    EXPECT_GT(out.best["metrics"]["steady_error"].get<double>(), 0.0);
  }
}

// A target distance: the rest point whose steady error is 5 N, in closed
// form (FindsTheClosedFormRestPoint).
TEST_F(TuneTest, TargetDistanceFindsTheTarget) {
  const double ks = kKp * kKe / (kKp + kKe);
  const double x_target = (kFr - 5.0 * (800 + ks) / 800) / ks;
  TuneOptions o = Options({"controller.x_d_m=0:0.1"}, "target");
  o.objective = "|steady_error - 5|/0.1";
  o.max_evals = 40;
  const TuneOutcome out = RunTune(o);
  EXPECT_NEAR(out.best["params"]["controller.x_d_m"].get<double>(), x_target,
              1e-5);
  EXPECT_LT(out.best["objective"].get<double>(), 0.05);
}

// A tune file: its experiment and scenarios relative to it, flags over its
// keys; errors name the file and the key.
TEST_F(TuneTest, TuneFileRelativePathsAndFlagsOverride) {
  fs::create_directories(dir_.File("study"));
  const std::string file = dir_.Write("study/tune.json", R"({
    "experiment": "../spec.json", "params": ["controller.kd=200:2000"],
    "objective": "ah", "aggregate": "max", "scenarios": ["../spec.json"],
    "algorithm": "sbplx", "max_evals": 3, "seed": 4, "set": ["duration=1"]})");
  const std::optional<TuneOptions> f = ReadTuneFile(file);
  ASSERT_TRUE(f);
  EXPECT_EQ(fs::weakly_canonical(f->experiment), fs::weakly_canonical(spec_));
  ASSERT_EQ(f->scenarios.size(), 1u);
  EXPECT_EQ(fs::weakly_canonical(f->scenarios[0]), fs::weakly_canonical(spec_));
  EXPECT_EQ(f->aggregate, "max");
  EXPECT_EQ(f->algorithm, "sbplx");
  EXPECT_EQ(f->max_evals, 3);
  EXPECT_EQ(f->seed, 4u);
  EXPECT_EQ(f->sets, std::vector<std::string>{"duration=1"});
  TuneOptions flags = Options({"controller.bd=10:100"}, "file");
  flags.max_evals = 2;
  flags.objective = "rms_error";
  const TuneOptions o = OverlayTuneFlags(*f, flags, {"--max-evals"});
  EXPECT_EQ(o.max_evals, 2);            // the flag
  EXPECT_EQ(o.objective, "ah");         // the file's
  EXPECT_EQ(o.params, f->params);       // the file's
  EXPECT_EQ(o.out_dir, flags.out_dir);  // flags only
  EXPECT_EQ(OverlayTuneFlags(*f, flags, {"--param"}).params, flags.params);
  const TuneOutcome out = RunTune(o);
  EXPECT_EQ(out.evaluations, 2);
  EXPECT_EQ(out.best["algorithm"], "sbplx");
  EXPECT_EQ(out.best["aggregate"], "max");
  // An experiment is no tune file.
  EXPECT_FALSE(ReadTuneFile(spec_));
  EXPECT_FALSE(ReadTuneFile(dir_.File("missing.json")));
}

TEST_F(TuneTest, TuneFileErrorsNameTheFileAndKey) {
  struct Case {
    const char* body;
    const char* expected;  // prefix of the error after "FILE: "
  };
  const Case cases[] = {
      {R"({"experiment": "spec.json", "paramz": []})", "paramz: unknown key"},
      {R"({"experiment": 3})", "experiment: expected a non-empty string"},
      {R"({"experiment": "spec.json", "params": ["controller.kd=1:2", 7]})",
       "params.1: expected a non-empty string"},
      {R"({"experiment": "spec.json", "params": ["controller.kd=5:1"]})",
       "params.0: expected LO < HI"},
      {R"({"experiment": "spec.json", "params": "controller.kd=1:2"})",
       "params: expected an array of strings"},
      {R"({"experiment": "spec.json", "objective": "ah+"})",
       "objective: expected a metric key"},
      {R"({"experiment": "spec.json", "aggregate": "median"})",
       "aggregate: expected mean, max"},
      {R"({"experiment": "spec.json", "algorithm": "newton"})",
       "algorithm: unknown algorithm"},
      {R"({"experiment": "spec.json", "max_evals": 0})",
       "max_evals: expected an integer >= 1"},
      {R"({"experiment": "spec.json", "seed": -1})",
       "seed: expected an integer >= 0"},
  };
  int k = 0;
  for (const Case& c : cases) {
    const std::string file =
        dir_.Write("bad" + std::to_string(k++) + ".json", c.body);
    try {
      ReadTuneFile(file);
      ADD_FAILURE() << c.body << " was read";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind(file + ": " + c.expected, 0), 0u)
          << e.what();
    }
  }
  // Found only once the experiment is read: still the file's key.
  const std::string file =
      dir_.Write("later.json", R"({"experiment": "spec.json", "max_evals": 2,
        "params": ["controller.kd=100:900", "controller.nope=1:2"],
        "objective": "ahh"})");
  TuneOptions o =
      OverlayTuneFlags(*ReadTuneFile(file), Options({}, "later"), {});
  std::string message = InputErrorOf(o);
  EXPECT_EQ(message.rfind(file + ": params.1: controller.nope: ", 0), 0u)
      << message;
  o.params.pop_back();
  message = InputErrorOf(o);
  EXPECT_EQ(message.rfind(file + ": objective: ahh: no such metric", 0), 0u)
      << message;
}

// A constraint that moves the optimum: the steady error, minimised over
// rest points up to its zero, must stay >= 5 N; the constrained optimum is
// the closed-form rest point of a 5 N error, met at the best point with the
// reported margin, by every algorithm path.
TEST_F(TuneTest, AConstraintMovesTheOptimumAndIsMetAtTheBest) {
  const double ks = kKp * kKe / (kKp + kKe);
  const double x_opt = kFr / ks;
  const double x5 = (kFr - 5.0 * (800 + ks) / 800) / ks;
  struct Case {
    const char* algorithm;
    const char* local;
    const char* method;
    double tolerance;  // on the objective above 5
  };
  for (const Case& c : {Case{"cobyla", "bobyqa", "native", 0.05},
                        Case{"auglag", "bobyqa", "native", 0.05},
                        Case{"auglag", "cobyla", "native", 0.05},
                        Case{"isres", "bobyqa", "native", 2.0},
                        Case{"bobyqa", "bobyqa", "penalty", 0.05},
                        Case{"sbplx", "bobyqa", "penalty", 0.05}}) {
    const std::string name = std::string(c.algorithm) + "_" + c.local;
    TuneOptions o =
        Options({"controller.x_d_m=0:" + FormatNumber(x_opt, 17)}, name);
    o.objective = "steady_error";
    o.constraints = {"steady_error >= 5"};
    o.algorithm = c.algorithm;
    o.local = c.local;
    o.max_evals = 40;
    const TuneOutcome out = RunTune(o);
    const Json& b = out.best;
    EXPECT_EQ(b["constraint_method"], c.method) << name;
    ASSERT_EQ(b["constraints"].size(), 1u);
    const Json& k = b["constraints"][0];
    EXPECT_EQ(k["expression"], "steady_error >= 5");
    EXPECT_EQ(k["aggregate"], "max");
    EXPECT_EQ(k["bound"], 5.0);
    EXPECT_TRUE(k["met"].get<bool>()) << name;
    EXPECT_TRUE(b["feasible"].get<bool>()) << name;
    EXPECT_TRUE(out.feasible);
    EXPECT_DOUBLE_EQ(k["margin"].get<double>(), k["value"].get<double>() - 5.0);
    EXPECT_DOUBLE_EQ(k["value"].get<double>(), b["objective"].get<double>());
    EXPECT_GE(b["objective"].get<double>(), 5.0) << name;
    EXPECT_LT(b["objective"].get<double>(), 5.0 + c.tolerance) << name;
    if (c.tolerance < 1)
      EXPECT_NEAR(b["params"]["controller.x_d_m"].get<double>(), x5, 2e-4)
          << name;
    EXPECT_EQ(out.best_params.at("controller.x_d_m"),
              b["params"]["controller.x_d_m"].get<double>());
    EXPECT_EQ(out.best_objective, b["objective"].get<double>());
    EXPECT_EQ(out.best_metrics["steady_error"], b["objective"]);
    // The best is the best feasible evaluation: every lower objective in
    // the history is infeasible.
    const Json h = History(name);
    for (const auto& e : h["evaluations"]) {
      ASSERT_TRUE(e.contains("feasible"));
      if (e["objective"].get<double>() < b["objective"].get<double>())
        EXPECT_FALSE(e["feasible"].get<bool>()) << name;
      if (std::string(c.method) == "penalty") {
        const double excess =
            std::max(0.0, 5.0 - e["constraints"][0].get<double>());
        EXPECT_DOUBLE_EQ(e["merit"].get<double>(),
                         e["objective"].get<double>() +
                             kConstraintPenalty * excess * excess);
      } else {
        EXPECT_FALSE(e.contains("merit"));
      }
    }
  }
}

// success: the fraction of cases ok with every constraint met in that case.
TEST_F(TuneTest, SuccessCountsCasesThatMeetEveryConstraint) {
  // At x_d = 0 the errors are kd f_r / (kd + k_s): 20.2 N and 13.7 N.
  TuneOptions o = Options({"controller.x_d_m=0:0.1"}, "success");
  o.scenarios = {Bone("stiff_bone", 1600)};
  o.objective = "steady_error";
  o.aggregate = "success";
  o.constraints = {"steady_error <= 17", "mean(steady_error) <= 17",
                   "success >= 0.9"};
  o.max_evals = 1;
  const TuneOutcome out = RunTune(o);
  const Json& b = out.best;
  EXPECT_EQ(b["objective"], 0.5);  // 1 - success
  EXPECT_EQ(b["aggregates"]["success"], 0.5);
  const Json& k = b["constraints"];
  ASSERT_EQ(k.size(), 3u);
  EXPECT_FALSE(k[0]["met"].get<bool>());  // the max, 20.2
  EXPECT_GT(k[0]["value"].get<double>(), 20);
  EXPECT_LT(k[0]["margin"].get<double>(), -3);
  EXPECT_TRUE(k[1]["met"].get<bool>());  // the mean, 17.0 - 0.03
  EXPECT_EQ(k[2]["value"], 0.5);
  EXPECT_EQ(k[2]["aggregate"], "success");
  EXPECT_FALSE(k[2]["met"].get<bool>());
  EXPECT_DOUBLE_EQ(k[2]["margin"].get<double>(), 0.5 - 0.9);
  EXPECT_FALSE(b["feasible"].get<bool>());
  EXPECT_FALSE(out.feasible);
}

TEST_F(TuneTest, StartOverridesTheStartPoint) {
  TuneOptions o =
      Options({"controller.kd=200:3000", "controller.bd=20:400"}, "start");
  o.start = {{"controller.kd", 1234.5}, {"controller.bd", 1e9}};
  o.max_evals = 1;
  const TuneOutcome out = RunTune(o);
  EXPECT_EQ(out.best["start"]["params"]["controller.kd"], 1234.5);
  EXPECT_EQ(out.best["start"]["params"]["controller.bd"], 400.0);  // clamped
  o.start = {{"controller.md", 1.0}};
  EXPECT_NE(InputErrorOf(o).find("start: controller.md: not a tuned --param"),
            std::string::npos);
}

TEST(TuneParseTest, Constraints) {
  TuneConstraint c = ParseTuneConstraint("windows.recovery.overshoot_pct <= 5");
  EXPECT_EQ(c.aggregate, "max");
  EXPECT_TRUE(c.upper);
  EXPECT_EQ(c.bound, 5);
  ASSERT_EQ(c.terms.size(), 1u);
  EXPECT_EQ(c.terms[0].key, "windows.recovery.overshoot_pct");
  EXPECT_DOUBLE_EQ(c.Margin(3), 2);
  c = ParseTuneConstraint("p95(rms_error + 0.5*|ah - 2|) >= -1e-3");
  EXPECT_EQ(c.aggregate, "p95");
  EXPECT_FALSE(c.upper);
  EXPECT_EQ(c.bound, -1e-3);
  ASSERT_EQ(c.terms.size(), 2u);
  EXPECT_EQ(c.terms[1].kind, ObjectiveTerm::Kind::kAbsDistance);
  EXPECT_DOUBLE_EQ(c.Margin(1), 1 + 1e-3);
  c = ParseTuneConstraint("(ah - 3)^2 <= 1");
  EXPECT_EQ(c.aggregate, "max");
  EXPECT_EQ(c.terms[0].kind, ObjectiveTerm::Kind::kSquaredDistance);
  c = ParseTuneConstraint(" success >= 0.9 ");
  EXPECT_EQ(c.aggregate, "success");
  EXPECT_TRUE(c.terms.empty());
  for (const char* bad : {"ah < 5", "ah <= x", "<= 5", "p97(ah) <= 1",
                          "success(ah) >= 1", "ah+ <= 1", "ah"}) {
    try {
      ParseTuneConstraint(bad);
      ADD_FAILURE() << bad << " parsed";
    } catch (const InputError& e) {
      EXPECT_EQ(
          std::string(e.what()).rfind(std::string("--constraint: ") + bad, 0),
          0u)
          << e.what();
    }
  }
}

// The spring with an uncertainty block over its bone's stiffness.
constexpr char kBlock[] = R"({"seed": 3, "draws": 4, "parameters": {
    "environment.initial.0.value": {"uniform": [800, 2500]}}})";

// Each scenario runs once per draw, with the draw's values in its spec; the
// tune file's block and --draws override the experiment's.
TEST_F(TuneTest, EachScenarioRunsOncePerDraw) {
  Json doc = Json::parse(ReadAll(Bone("drawn", 800)));
  doc["uncertainty"] = Json::parse(kBlock);
  const std::string exp = dir_.Write("drawn.json", doc.dump());
  TuneOptions o = Options({"controller.x_d_m=0:0.1"}, "draws");
  o.experiment = exp;
  o.scenarios = {Bone("stiff_bone", 1600)};
  o.objective = "steady_error";
  o.aggregate = "max";
  o.max_evals = 3;
  const TuneOutcome out = RunTune(o);
  EXPECT_EQ(out.best["draws"], 4);
  const Json h = History("draws");
  const UncertaintyBlock block =
      ParseUncertainty(Json::parse(kBlock), exp, "uncertainty");
  std::set<double> stiffness;
  for (const auto& e : h["evaluations"]) {
    ASSERT_EQ(e["scenarios"].size(), 8u);
    double worst = 0;
    for (int k = 0; k < 8; ++k) {
      const Json& c = e["scenarios"][k];
      EXPECT_EQ(c["draw"], k % 4);
      EXPECT_EQ(c["scenario"], k < 4 ? "drawn" : "stiff_bone");
      const Json r =
          Json::parse(StoredResult(o.out_dir, c["id"].get<std::string>()));
      const Json& ke = r["spec"]["environment"]["initial"][0]["value"];
      const auto draw = UncertaintyDraw(block, r["spec"], k % 4);
      ASSERT_EQ(draw.size(), 1u);
      EXPECT_EQ(ke, draw[0].second) << k;
      stiffness.insert(ke.get<double>());
      worst = std::max(worst, c["objective"].get<double>());
    }
    EXPECT_EQ(e["objective"].get<double>(), worst);
  }
  EXPECT_EQ(stiffness.size(), 4u);  // the same 4 draws on both scenarios
  EXPECT_NE(ReadAll(o.out_dir + "/history.csv").find("drawn.d3.objective"),
            std::string::npos);
  // --draws and a tune file's block.
  o = Options({"controller.x_d_m=0:0.1"}, "draws2");
  o.experiment = exp;
  o.draws = 2;
  o.max_evals = 1;
  EXPECT_EQ(RunTune(o).best["draws"], 2);
  o.uncertainty = ParseUncertainty(
      Json::parse(R"({"draws": 3, "parameters": {"controller.md":
                      {"relative": [-0.1, 0.1]}}})"),
      "tune.json", "uncertainty");
  o.draws = -1;
  o.out_dir = dir_.File("draws3");
  RunTune(o);
  const Json h3 = History("draws3");
  ASSERT_EQ(h3["evaluations"][0]["scenarios"].size(), 3u);
}

TEST_F(TuneTest, UncertaintyErrors) {
  TuneOptions o = Options({"controller.kd=100:900"}, "unc_bad");
  o.draws = 3;
  EXPECT_NE(InputErrorOf(o).find("--draws: 3: there is no uncertainty block"),
            std::string::npos);
  o.draws = -1;
  o.uncertainty = ParseUncertainty(
      Json::parse(R"({"draws": 2, "parameters": {"controller.kd":
                      {"uniform": [1, 2]}}})"),
      "tune.json", "uncertainty");
  EXPECT_NE(InputErrorOf(o).find("--param: controller.kd: is drawn by the "
                                 "uncertainty block too"),
            std::string::npos)
      << InputErrorOf(o);
  o.uncertainty = ParseUncertainty(
      Json::parse(R"({"parameters": {"controller.md": {"uniform": [1, 2]}}})"),
      "tune.json", "uncertainty");
  EXPECT_NE(InputErrorOf(o).find("tune.json: uncertainty.draws: expected"),
            std::string::npos)
      << InputErrorOf(o);
  o.uncertainty.reset();
  Json doc = Json::parse(kSpec);
  doc["uncertainty"] = Json::parse(kBlock);
  o.scenarios = {dir_.Write("with_block.json", doc.dump())};
  EXPECT_NE(InputErrorOf(o).find("with_block.json: uncertainty: a scenario "
                                 "has no uncertainty block"),
            std::string::npos)
      << InputErrorOf(o);
  // A path the spec lacks: the block's check.
  o.scenarios.clear();
  o.uncertainty = ParseUncertainty(
      Json::parse(R"({"draws": 2, "parameters": {"controller.nope":
                      {"uniform": [1, 2]}}})"),
      "tune.json", "uncertainty");
  EXPECT_NE(InputErrorOf(o).find("tune.json"), std::string::npos)
      << InputErrorOf(o);
  o.uncertainty.reset();
  o.jobs = 0;
  EXPECT_NE(InputErrorOf(o).find("--jobs: 0"), std::string::npos);
}

// --jobs runs an evaluation's cases in parallel: every output file, run
// folders included, is byte-identical to --jobs 1's, and a --jobs 2 rerun
// of a --jobs 1 tune resumes without simulating.
TEST_F(TuneTest, JobsGiveByteIdenticalOutputsAndResume) {
  Json doc = Json::parse(ReadAll(Bone("drawn", 800)));
  doc["uncertainty"] = Json::parse(kBlock);
  const std::string exp = dir_.Write("drawn.json", doc.dump());
  auto options = [&](const std::string& out, int jobs) {
    TuneOptions o =
        Options({"controller.x_d_m=0:0.1", "controller.kd=200:2000"}, out);
    o.experiment = exp;
    o.objective = "steady_error";
    o.aggregate = "p95";
    o.constraints = {"max(ah) <= 20"};
    o.algorithm = "cobyla";
    o.max_evals = 6;
    o.jobs = jobs;
    return o;
  };
  const TuneOutcome one = RunTune(options("jobs1", 1));
  const TuneOutcome two = RunTune(options("jobs2", 2));
  EXPECT_EQ(one.runs_executed, two.runs_executed);
  EXPECT_GT(two.runs_executed, 6);
  for (const char* f : {"best.json", "history.json", "history.csv"})
    EXPECT_EQ(ReadAll(dir_.File(std::string("jobs1/") + f)),
              ReadAll(dir_.File(std::string("jobs2/") + f)))
        << f;
  // The stores hold the same rows, in the same order.
  int rows = 0;
  ResultsStore::OpenReadOnly(dir_.File("jobs1/runs"))
      .ForEach([&](const StoredRun& row) {
        const auto other = ResultsStore::OpenReadOnly(dir_.File("jobs2/runs"))
                               .FindById(row.id);
        ASSERT_TRUE(other.has_value()) << row.id;
        EXPECT_EQ(other->index, row.index);
        EXPECT_EQ(other->result, row.result) << row.id;
        ++rows;
      });
  EXPECT_EQ(rows, one.runs_executed);
  const std::string best = ReadAll(dir_.File("jobs1/best.json"));
  const TuneOutcome again = RunTune(options("jobs1", 2));
  EXPECT_EQ(again.runs_executed, 0);
  EXPECT_EQ(again.runs_reused, one.runs_executed + one.runs_reused);
  EXPECT_EQ(ReadAll(dir_.File("jobs1/best.json")), best);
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
  o = Options({"controller.kd=100:900"}, "bad_local");
  o.local = "newton";
  EXPECT_NE(InputErrorOf(o).find("--local: newton: expected bobyqa or cobyla"),
            std::string::npos);
  o = Options({"controller.kd=100:900"}, "bad_constraint_key");
  o.constraints = {"p95(ahh) <= 1"};
  EXPECT_NE(InputErrorOf(o).find("--constraint: ahh: no such metric"),
            std::string::npos);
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

// Each aggregate on values whose answer is known by hand.
TEST(TuneAggregateTest, KnownValues) {
  const std::vector<double> ten = {7, 1, 9, 3, 5, 2, 10, 4, 8, 6};
  EXPECT_DOUBLE_EQ(AggregateValues("mean", ten), 5.5);
  EXPECT_DOUBLE_EQ(AggregateValues("max", ten), 10);
  // Linear interpolation: h = 9 q; p90 at h = 8.1, p95 at h = 8.55.
  EXPECT_DOUBLE_EQ(AggregateValues("p90", ten), 9.1);
  EXPECT_DOUBLE_EQ(AggregateValues("p95", ten), 9.55);
  // Worst 10 % of 10 values: the worst one; 5 %: half a value, the worst.
  EXPECT_DOUBLE_EQ(AggregateValues("cvar90", ten), 10);
  EXPECT_DOUBLE_EQ(AggregateValues("cvar95", ten), 10);
  std::vector<double> forty;
  for (int i = 1; i <= 40; ++i) forty.push_back(i);
  // 4 worst of 40: (37+38+39+40)/4; 5 %: the worst 2.
  EXPECT_DOUBLE_EQ(AggregateValues("cvar90", forty), 38.5);
  EXPECT_DOUBLE_EQ(AggregateValues("cvar95", forty), 39.5);
  std::vector<double> thirty;
  for (int i = 1; i <= 30; ++i) thirty.push_back(i);
  // 3 worst of 30 for 10 %; 1.5 for 5 %: (30 + 0.5 * 29) / 1.5.
  EXPECT_DOUBLE_EQ(AggregateValues("cvar90", thirty), 29);
  EXPECT_DOUBLE_EQ(AggregateValues("cvar95", thirty), (30 + 0.5 * 29) / 1.5);
  // p95 of 30: h = 27.55 -> 28 + 0.55.
  EXPECT_DOUBLE_EQ(AggregateValues("p95", thirty), 28.55);
  for (const char* a : {"mean", "max", "p90", "p95", "cvar90", "cvar95"})
    EXPECT_EQ(AggregateValues(a, {3.5}), 3.5) << a;
  EXPECT_TRUE(IsTuneAggregate("success"));
  EXPECT_FALSE(IsTuneAggregate("median"));
}

TEST(TuneParseTest, TargetDistances) {
  auto terms = ParseObjective(
      "2*|ah - 8.58|/0.5 + (rms_error - -1)^2 + "
      "|windows.step.ah+2| + 0.1*(ah - 3)^2/4");
  ASSERT_EQ(terms.size(), 4u);
  using Kind = ObjectiveTerm::Kind;
  EXPECT_EQ(terms[0].kind, Kind::kAbsDistance);
  EXPECT_EQ(terms[0].weight, 2);
  EXPECT_EQ(terms[0].key, "ah");
  EXPECT_EQ(terms[0].target, 8.58);
  EXPECT_EQ(terms[0].scale, 0.5);
  EXPECT_DOUBLE_EQ(TermValue(terms[0], 9.58), 4.0);
  EXPECT_DOUBLE_EQ(TermValue(terms[0], 7.58), 4.0);
  EXPECT_EQ(terms[1].kind, Kind::kSquaredDistance);
  EXPECT_EQ(terms[1].target, -1);
  EXPECT_DOUBLE_EQ(TermValue(terms[1], 2.0), 9.0);
  EXPECT_EQ(terms[2].key, "windows.step.ah");
  EXPECT_EQ(terms[2].target, -2);
  EXPECT_DOUBLE_EQ(TermValue(terms[2], -5.0), 3.0);
  EXPECT_DOUBLE_EQ(TermValue(terms[3], 7.0), 0.1 * 16 / 4);
  for (const char* bad :
       {"|ah - 1", "(ah - 1)", "(ah - 1)^3", "|ah|", "|ah - x|", "|ah - 1|/0",
        "|ah - 1|/-2", "ah/2", "2*", "(ah 1)^2"}) {
    try {
      ParseObjective(bad);
      ADD_FAILURE() << bad << " parsed";
    } catch (const InputError& e) {
      EXPECT_EQ(
          std::string(e.what()).rfind(std::string("--objective: ") + bad, 0),
          0u)
          << e.what();
    }
  }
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
