// Trade-off fronts (sweep/pareto.h): the epsilon levels, the dominance
// filter and the pareto.json / pareto.csv writers on hand-made points, and
// a front of two conflicting target distances on the spring plant.
#include "sweep/pareto.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "controllers/impedance.h"
#include "core/error.h"
#include "core/files.h"
#include "test_models.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::ReadAll;
using testing::TempDir;

ParetoPoint Point(const std::string& tune, double a, double b,
                  bool meets = true) {
  ParetoPoint p;
  p.tune = tune;
  p.params = {{"controller.kd", a * 100}, {"controller.bd", b * 10}};
  p.obj1 = a;
  p.obj2 = b;
  p.meets_constraints = meets;
  p.feasible = meets;
  return p;
}

TEST(ParetoTest, ParsesTwoObjectives) {
  EXPECT_EQ(
      ParsePareto("rms_error, windows.all.peak_torque_rate"),
      (std::vector<std::string>{"rms_error", "windows.all.peak_torque_rate"}));
  // A comma inside parentheses belongs to its objective.
  EXPECT_EQ(ParsePareto("p95(a,b),c"),
            (std::vector<std::string>{"p95(a,b)", "c"}));
  for (const char* bad : {"ah", "ah,b,c", "ah,", ",b"})
    EXPECT_INPUT_ERROR([&] { ParsePareto(bad); }, bad, "two objectives");
  EXPECT_INPUT_ERROR([] { ParsePareto("ah,ah"); }, "ah,ah", "different");
}

TEST(ParetoTest, LevelsLieStrictlyInsideTheRangeFromTheLooseEnd) {
  const std::vector<double> levels = EpsilonLevels(1.0, 5.0, 3);
  ASSERT_EQ(levels.size(), 3u);
  EXPECT_DOUBLE_EQ(levels[0], 4.0);
  EXPECT_DOUBLE_EQ(levels[1], 3.0);
  EXPECT_DOUBLE_EQ(levels[2], 2.0);
  EXPECT_EQ(EpsilonLevels(1.0, 5.0, 1), std::vector<double>{3.0});
  // No conflict: one point is the front.
  EXPECT_TRUE(EpsilonLevels(2.0, 2.0, 4).empty());
  EXPECT_TRUE(EpsilonLevels(3.0, 2.0, 4).empty());
}

TEST(ParetoTest, MarksPointsAnotherFeasiblePointBeats) {
  std::vector<ParetoPoint> pts = {
      Point("min_obj1", 1, 5),
      Point("min_obj2", 4, 1),
      Point("level_1", 2, 3),
      Point("level_2", 3, 3),                       // beaten by level_1
      Point("level_3", 2, 3),                       // equal: kept
      Point("level_4", 0.5, 0.5, /*meets=*/false),  // infeasible
  };
  MarkDominated(pts);
  EXPECT_FALSE(pts[0].dominated);
  EXPECT_FALSE(pts[1].dominated);
  EXPECT_FALSE(pts[2].dominated);
  EXPECT_TRUE(pts[3].dominated);
  EXPECT_FALSE(pts[4].dominated);
  // An infeasible point dominates nothing, and is itself not dominated here.
  EXPECT_FALSE(pts[5].dominated);
  pts[5].meets_constraints = true;
  MarkDominated(pts);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(pts[i].dominated) << i;
}

TEST(ParetoTest, WritesJsonAndCsv) {
  std::vector<ParetoPoint> pts = {Point("min_obj1", 1, 5),
                                  Point("level_1", 2, 3)};
  pts[1].epsilon = 3.5;
  pts[1].metrics = {{"ah", 0.25}};
  pts[0].feasible = false;
  const Json j = ParetoJson({"ah", "p95(rms_error)"}, pts);
  EXPECT_EQ(j["objectives"], Json({"ah", "p95(rms_error)"}));
  ASSERT_EQ(j["points"].size(), 2u);
  EXPECT_EQ(j["points"][0]["epsilon"], nullptr);
  EXPECT_EQ(j["points"][0]["feasible"], false);
  EXPECT_EQ(j["points"][1]["epsilon"], 3.5);
  EXPECT_EQ(j["points"][1]["objectives"], Json({2.0, 3.0}));
  EXPECT_EQ(j["points"][1]["params"]["controller.kd"], 200.0);
  EXPECT_EQ(j["points"][1]["metrics"]["ah"], 0.25);
  EXPECT_EQ(j["points"][1]["dominated"], false);
  EXPECT_EQ(j["points"][1]["tune"], "level_1");
  EXPECT_EQ(ParetoCsv({"ah", "p95(rms_error)"}, pts),
            "tune,ah,p95(rms_error),epsilon,controller.bd,controller.kd,"
            "feasible,dominated\n"
            "min_obj1,1,5,,50,100,false,false\n"
            "level_1,2,3,3.5,30,200,true,false\n");
}

// Fixed impedance on the spring plant: its steady error falls as x_d grows.
const std::string kParetoSpec =
    testing::SpringImpedanceSpec("pareto_spring", "0.3");

// OBJ1 = |e - 10|, OBJ2 = |e - 5| over the steady error e: between e = 10
// and e = 5 their sum is 5, a straight front from (0, 5) to (5, 0).
TEST(ParetoRunTest, TracesAStraightFrontAndSharesOneRunCache) {
  TempDir dir;
  dir.Write("spring.xml", kSpringExampleMjcf);
  ParetoOptions o;
  o.tune.experiment = dir.Write("spec.json", kParetoSpec);
  o.tune.params = {"controller.x_d_m=0:0.1"};
  o.tune.algorithm = "cobyla";
  o.tune.max_evals = 25;
  o.tune.out_dir = dir.File("front");
  o.pareto = "|steady_error - 10|,|steady_error - 5|";
  o.points = 2;
  const ParetoOutcome out = RunPareto(o);
  ASSERT_EQ(out.points.size(), 4u);
  const std::vector<std::string> order = {"min_obj1", "level_1", "level_2",
                                          "min_obj2"};
  const std::vector<double> obj2 = {5.0, 10.0 / 3, 5.0 / 3, 0.0};
  for (size_t i = 0; i < 4; ++i) {
    const ParetoPoint& p = out.points[i];
    EXPECT_EQ(p.tune, order[i]);
    EXPECT_NEAR(p.obj2, obj2[i], 0.05) << p.tune;
    EXPECT_NEAR(p.obj1 + p.obj2, 5.0, 0.05) << p.tune;
    EXPECT_TRUE(p.feasible) << p.tune;
    EXPECT_FALSE(p.dominated) << p.tune;
    EXPECT_TRUE(p.metrics.contains("steady_error")) << p.metrics.dump();
  }
  EXPECT_FALSE(out.points[0].epsilon.has_value());
  EXPECT_NEAR(*out.points[1].epsilon, 10.0 / 3, 0.05);
  // Level 1 starts where min_obj1 ended.
  const Json h1 = Json::parse(ReadAll(dir.File("front/level_1/history.json")));
  EXPECT_EQ(h1["evaluations"][0]["params"]["controller.x_d_m"].get<double>(),
            out.points[0].params.at("controller.x_d_m"));
  // One cache: each tune's start point was simulated by the tune before.
  EXPECT_GE(out.runs_reused, 3);
  EXPECT_TRUE(std::filesystem::is_symlink(dir.File("front/level_2/runs")));
  const Json j = Json::parse(ReadAll(dir.File("front/pareto.json")));
  EXPECT_EQ(j, out.pareto);
  EXPECT_EQ(j["objectives"][1], "|steady_error - 5|");
  EXPECT_NE(ReadAll(dir.File("front/pareto.csv")).find("level_2,"),
            std::string::npos);
  // A rerun simulates nothing and writes the same front.
  const ParetoOutcome again = RunPareto(o);
  EXPECT_EQ(again.runs_executed, 0);
  EXPECT_EQ(ReadAll(dir.File("front/pareto.json")), DumpJson(out.pareto));

  o.points = 0;
  EXPECT_INPUT_ERROR([&] { RunPareto(o); }, "0", "at least 1");
}

// The CLI: --pareto and --points on `tune`, their errors exit 2.
TEST(ParetoRunTest, TuneParetoOnTheCommandLine) {
  TempDir dir;
  dir.Write("spring.xml", kSpringExampleMjcf);
  const std::string spec = dir.Write("spec.json", kParetoSpec);
  const std::string tune = "tune " + spec +
                           " --param controller.x_d_m=0:0.1 --quiet --out " +
                           dir.File("front");
  testing::Cli r = testing::RunCli(
      dir, tune +
               " --algorithm cobyla --max-evals 6 --points 1 --pareto "
               "'|steady_error - 10|,|steady_error - 5|'");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("pareto: 3 tunes"), std::string::npos) << r.out;
  const Json j = Json::parse(ReadAll(dir.File("front/pareto.json")));
  EXPECT_EQ(j["points"].size(), 3u);
  r = testing::RunCli(dir, tune + " --points 3");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--points: 3: needs --pareto OBJ1,OBJ2"),
            std::string::npos)
      << r.err;
  r = testing::RunCli(dir, tune + " --pareto ah");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--pareto: ah: expected two objectives"),
            std::string::npos)
      << r.err;
  r = testing::RunCli(dir, tune + " --pareto ah,rms_error --aggregate success");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--aggregate: success: --pareto needs"),
            std::string::npos)
      << r.err;
}

}  // namespace
}  // namespace ortholab
