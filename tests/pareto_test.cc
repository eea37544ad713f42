// Trade-off fronts (sweep/pareto.h): the epsilon levels, the dominance
// filter and the pareto.json / pareto.csv writers, on hand-made points.
#include "sweep/pareto.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "test_util.h"

namespace ortholab {
namespace {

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

}  // namespace
}  // namespace ortholab
