// The sweep fixtures shared by sweep_runner_test.cc (running, resuming)
// and sweep_summary_test.cc (the summary and merge).
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "controllers/impedance.h"
#include "sweep/sweep_runner.h"
#include "test_util.h"

namespace ortholab::testing {

// Options of shard `shard` of `shards` into `out_dir`, 2 jobs, quiet.
inline SweepOptions ShardOptions(const std::string& out_dir, int shard = 0,
                                 int shards = 1) {
  SweepOptions o;
  o.out_dir = out_dir;
  o.jobs = 2;
  o.progress = false;
  o.shard_index = shard;
  o.shard_count = shards;
  o.layout_folders = true;  // these tests edit the variants' folders
  return o;
}

// A short spring experiment with a 3 x 2 grid in the file.
inline constexpr char kSweepSpec[] = R"({
  "name": "spring_sweep",
  "model": "spring.xml",
  "duration": 0.3,
  "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800},
  "reference": {"type": "step", "final": 40},
  "metrics": {"signal": "force", "reference": "ref",
              "windows": [{"name": "late", "t0_s": 0.2}]},
  "sweep": {"grid": {"controller.kd": [200, 800, 3200], "controller.bd": [50, 100]}}
})";

class SweepRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.Write("spring.xml", kSpringExampleMjcf);
    spec_ = dir_.Write("sweep.json", kSweepSpec);
  }
  SweepOptions Options(const std::string& out, int jobs) {
    SweepOptions o;
    o.out_dir = dir_.File(out);
    o.jobs = jobs;
    o.progress = false;
    o.layout_folders = layout_folders_;
    return o;
  }
  std::string Run(const std::string& out, int jobs,
                  const std::vector<std::string>& grid = {},
                  const std::vector<std::string>& sets = {}) {
    SweepPlan plan = LoadSweepPlan(spec_, grid, {}, sets);
    RunSweep(plan, Options(out, jobs));
    WriteSweepSummary(dir_.File(out));
    return ReadAll(dir_.File(out + "/summary.csv"));
  }
  // Resumes the sweep into "r": `ran` variants run again and the other
  // `skipped` are reused, the summary is `clean` again, and a third run has
  // nothing to do.
  void ExpectResumeRestores(int ran, int skipped, const std::string& clean) {
    SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
    SweepOutcome again = RunSweep(plan, Options("r", 2));
    EXPECT_EQ(again.ran, ran);
    EXPECT_EQ(again.skipped, skipped);
    WriteSweepSummary(dir_.File("r"));
    EXPECT_EQ(ReadAll(dir_.File("r/summary.csv")), clean);
    EXPECT_EQ(RunSweep(plan, Options("r", 2)).ran, 0);
  }
  TempDir dir_;
  std::string spec_;
  // Today's layout too (the tests that edit the variants' folders).
  bool layout_folders_ = true;
};

// The ids of the plan in DIR, in plan order.
inline std::vector<std::string> Ids(const std::string& summary_json) {
  std::vector<std::string> ids;
  const Json summary = Json::parse(ReadAll(summary_json));
  for (const auto& v : summary["variants"]) ids.push_back(v["id"]);
  return ids;
}

// Two models (one split over an include) times two CSV references.
class SweepInputsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.Write("a.xml", kSpringExampleMjcf);
    dir_.Write("b.xml",
               "<mujoco><include file=\"parts/b_body.xml\"/></mujoco>");
    Stiffness("800");
    dir_.Write("r1.csv", "t,f\n0,0\n0.1,40\n");
    dir_.Write("r2.csv", "t,f\n0,0\n0.1,20\n");
    spec_ = dir_.Write("sweep.json", R"({
      "name": "inputs", "model": "a.xml", "duration": 0.3,
      "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800},
      "reference": {"type": "csv", "file": "r1.csv", "column": "f"},
      "metrics": {"signal": "force", "reference": "ref"},
      "sweep": {"grid": {"model": ["a.xml", "b.xml"],
                         "reference.file": ["r1.csv", "r2.csv"]}}})");
  }
  // b's include: the spring model with the bone's stiffness `k`.
  void Stiffness(const std::string& k) {
    std::string body = kSpringExampleMjcf;
    const size_t at = body.find("stiffness=\"800\"");
    body.replace(at, 15, "stiffness=\"" + k + "\"");
    dir_.Write("parts/b_body.xml", body);
  }
  SweepOutcome Run(const std::string& out, int shard = 0, int shards = 1) {
    return RunSweep(LoadSweepPlan(spec_, {}, {}, {}),
                    ShardOptions(dir_.File(out), shard, shards));
  }
  // Every variant's result.json of `out` equals the fresh folder's.
  void ExpectSameAsFresh(const std::string& out, const std::string& fresh) {
    EXPECT_EQ(Run(fresh).ran, 4);
    for (const auto& e :
         std::filesystem::directory_iterator(dir_.File(fresh))) {
      if (!e.is_directory()) continue;
      const std::string id = e.path().filename().string();
      EXPECT_EQ(ReadAll(dir_.File(out + "/" + id + "/result.json")),
                ReadAll(e.path().string() + "/result.json"))
          << id;
    }
  }
  TempDir dir_;
  std::string spec_;
};

}  // namespace ortholab::testing
