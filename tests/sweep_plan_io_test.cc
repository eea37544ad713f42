// The plan on disk (sweep/sweep_plan_io.h): its head and no rows, a shard
// that never enumerates the plan, and what an older plan does.
#include "sweep/sweep_plan_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "sweep/sweep_runner.h"
#include "sweep_test_fixture.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::ReadAll;
using testing::ShardOptions;
using testing::TempDir;

// The fixture's spring sweep with a random axis and an uncertainty block:
// 2 x 2 samples x 2 draws.
constexpr char kSeededSweep[] = R"({
  "name": "seeded", "model": "spring.xml", "duration": 0.1,
  "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800},
  "reference": {"type": "step", "final": 40},
  "metrics": {"signal": "force", "reference": "ref"},
  "sweep": {"grid": {"controller.kd": [200, 800]},
            "random": {"samples": 2, "seed": 9,
                       "params": {"controller.md": {"uniform": [0.5, 2]}}}},
  "uncertainty": {"seed": 5, "draws": 2,
                  "parameters": {"reference.final": {"relative": [-0.1, 0.1]}}}
})";

class SweepPlanIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.Write("spring.xml", kSpringExampleMjcf);
    spec_ = dir_.Write("seeded.json", kSeededSweep);
  }
  TempDir dir_;
  std::string spec_;
};

TEST_F(SweepPlanIoTest, SweepJsonIsTheHeadWithItsAxesAndSeedsAndNoRows) {
  const SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
  RunSweep(plan, ShardOptions(dir_.File("p"), 0, 8));  // one variant runs
  const std::string text = ReadAll(dir_.File("p/sweep.json"));
  ASSERT_EQ(text.find('\n'), text.size() - 1) << "one line";
  const Json file = Json::parse(text);
  ASSERT_EQ(file.size(), 1u);
  const Json& head = file["head"];
  EXPECT_EQ(head["schema_version"], 3);
  EXPECT_EQ(head["size"], 8);
  EXPECT_EQ(head["experiment"], "seeded");
  EXPECT_EQ(head["paths"],
            Json({"controller.kd", "controller.md", "reference.final"}));
  EXPECT_EQ(head["axes"]["grid"][0]["values"], Json({200, 800}));
  EXPECT_EQ(head["axes"]["random"]["seed"], 9);
  EXPECT_EQ(head["axes"]["uncertainty"]["seed"], 5);
  EXPECT_EQ(head["axes"]["uncertainty"]["draws"], 2);
  EXPECT_FALSE(head.contains("variants"));
  EXPECT_EQ(text.find("\"id\""), std::string::npos) << "no variant ids";
}

// The head alone gives every variant's values (the rows are computed, not
// read): the axes round-trip, and shards run into one folder, as Slurm's
// array tasks do, summarise byte for byte as the unsharded sweep.
TEST_F(SweepPlanIoTest, ShardsOfASeededPlanEqualTheUnshardedRun) {
  const SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
  const SweepSpec back = internal::SweepAxesFromJson(
      internal::SweepAxesJson(plan.sweep), "sweep.json");
  ASSERT_EQ(back.size(), plan.sweep.size());
  for (int64_t i = 0; i < plan.sweep.size(); ++i)
    EXPECT_EQ(Json(VariantValues(back, i, plan.base)),
              Json(VariantValues(plan.sweep, i, plan.base)))
        << i;
  RunSweep(plan, ShardOptions(dir_.File("whole")));
  WriteSweepSummary(dir_.File("whole"));
  for (int k = 0; k < 3; ++k)
    EXPECT_EQ(RunSweep(plan, ShardOptions(dir_.File("shards"), k, 3)).total,
              k < 2 ? 3 : 2);
  WriteSweepSummary(dir_.File("shards"));
  for (const char* name : {"summary.csv", "summary.json"})
    EXPECT_EQ(ReadAll(dir_.File(std::string("shards/") + name)),
              ReadAll(dir_.File(std::string("whole/") + name)))
        << name;
}

// 10^6 variants in which every odd one is bad input (its reference has no
// `final` to draw), so a plan that lists or checks them all is refused: a
// shard of even indices starts, runs its 10 variants only, and writes a
// plan of a few kB.
TEST_F(SweepPlanIoTest, AShardOfAMillionVariantPlanNeverEnumeratesIt) {
  const std::string file = dir_.Write("million.json", R"({
    "name": "million", "model": "spring.xml", "duration": 0.2,
    "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800},
    "reference": {"type": "step", "final": 40},
    "metrics": {"signal": "force", "reference": "ref",
                "windows": [{"name": "late", "t0_s": 0.1}]},
    "sweep": {"grid": {"duration": {"linspace": [0.15, 0.2, 1000]},
                       "metrics.windows.0.t0_s": {"linspace": [0.05, 0.1, 500]}},
              "zip": {"reference": [{"type": "step", "final": 40},
                                    {"type": "constant", "value": 40}]}},
    "uncertainty": {"seed": 3, "draws": 1,
                    "parameters": {"reference.final": {"relative": [-0.1, 0.1]}}}
  })");
  const SweepPlan plan = LoadSweepPlan(file, {}, {}, {});
  ASSERT_EQ(plan.sweep.size(), 1'000'000);
  EXPECT_THROW(VariantDocument(plan, 1), InputError);  // what a list would meet
  const SweepOutcome o =
      RunSweep(plan, ShardOptions(dir_.File("m"), 0, 100'000));
  EXPECT_EQ(o.total, 10);
  EXPECT_EQ(o.ran, 10);
  EXPECT_EQ(o.not_ok, 0);
  EXPECT_LT(std::filesystem::file_size(dir_.File("m/sweep.json")), 64'000u);
  // The same plan again resumes (its identity is the head's): nothing runs.
  EXPECT_EQ(RunSweep(LoadSweepPlan(file, {}, {}, {}),
                     ShardOptions(dir_.File("m"), 0, 100'000))
                .ran,
            0);
}

// A plan of an older ortholab (schema 1, a row per variant) is refused
// naming its file, by the sweep and the summary; --force rewrites it.
TEST_F(SweepPlanIoTest, AnOlderPlanIsRefusedNamingItsFileUntilForced) {
  const std::string old = dir_.Write(
      "o/sweep.json",
      "{\"head\": {\"paths\": [\"controller.kd\"], \"schema_version\": 1, "
      "\"size\": 1},\n\"variants\": [\n{\"id\": \"0123456789abcdef\", "
      "\"index\": 0, \"values\": [200]}\n]}\n");
  const SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
  auto message = [&](const std::function<void()>& f) -> std::string {
    try {
      f();
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  const std::string refused =
      message([&] { RunSweep(plan, ShardOptions(dir_.File("o"))); });
  EXPECT_NE(refused.find(old), std::string::npos) << refused;
  EXPECT_NE(refused.find("plan schema 1"), std::string::npos) << refused;
  EXPECT_NE(refused.find("--force"), std::string::npos) << refused;
  const std::string summary =
      message([&] { WriteSweepSummary(dir_.File("o")); });
  EXPECT_NE(summary.find("plan schema 1"), std::string::npos) << summary;
  SweepOptions force = ShardOptions(dir_.File("o"));
  force.force = true;
  EXPECT_EQ(RunSweep(plan, force).ran, 8);
  EXPECT_EQ(Json::parse(ReadAll(old))["head"]["schema_version"], 3);
}

// A generated axis (A:B:N, A:B:N:log, linspace, logspace) is written as its
// generator, not its values: the head of a 2000 x 300 grid is a few hundred
// bytes, reads back to the same values, and a list of exactly those values
// is the same plan.
TEST_F(SweepPlanIoTest, AGeneratedAxisIsWrittenAsItsGenerator) {
  const std::string plain = dir_.Write("plain.json", R"({
    "name": "plain", "model": "spring.xml", "duration": 0.1,
    "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800},
    "reference": {"type": "step", "final": 40},
    "metrics": {"signal": "force", "reference": "ref"}})");
  const SweepPlan plan = LoadSweepPlan(
      plain, {"controller.kd=100:3200:2000", "controller.bd=1:1000:300:log"},
      {}, {});
  const Json head = internal::PlanHead(plan);
  const Json& grid = head["axes"]["grid"];
  ASSERT_EQ(grid.size(), 2u);
  EXPECT_EQ(grid[0], Json({{"path", "controller.kd"},
                           {"linspace", Json::array({100, 3200, 2000})}}));
  EXPECT_EQ(grid[1], Json({{"path", "controller.bd"},
                           {"logspace", Json::array({1, 1000, 300})}}));
  EXPECT_LT(head["axes"].dump().size(), 1000u);
  const SweepSpec back =
      internal::SweepAxesFromJson(head["axes"], "sweep.json");
  ASSERT_EQ(back.grid.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    ASSERT_EQ(back.grid[k].values.size(), plan.sweep.grid[k].values.size());
    for (size_t i = 0; i < back.grid[k].values.size(); ++i)
      ASSERT_EQ(back.grid[k].values[i].dump(),
                plan.sweep.grid[k].values[i].dump())
          << k << " " << i;
  }
  // The values of 0:1:5 listed: the same axis, so the same plan identity.
  const SweepPlan ranged =
      LoadSweepPlan(plain, {"controller.md=0.5:2.5:5"}, {}, {});
  const SweepPlan listed =
      LoadSweepPlan(plain, {"controller.md=0.5,1,1.5,2,2.5"}, {}, {});
  EXPECT_EQ(internal::PlanIdentity(internal::PlanHead(ranged)),
            internal::PlanIdentity(internal::PlanHead(listed)));
  // Other lists keep their values.
  const SweepPlan other =
      LoadSweepPlan(plain, {"controller.md=0.5,1,1.6,2,2.5"}, {}, {});
  EXPECT_EQ(internal::PlanHead(other)["axes"]["grid"][0]["values"].size(), 5u);
}

// A plan of schema 2 (axes as value lists) is an older plan too.
TEST_F(SweepPlanIoTest, APlanOfSchemaTwoIsRefusedAsOlder) {
  const SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
  Json head = internal::PlanHead(plan);
  head["schema_version"] = 2;
  dir_.Write("two/sweep.json", "{\"head\": " + head.dump() + "}\n");
  try {
    RunSweep(plan, ShardOptions(dir_.File("two")));
    ADD_FAILURE() << "not refused";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("or 2, its axes as value lists"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace ortholab
