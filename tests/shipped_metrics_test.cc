// The contract of the streaming metrics on every shipped experiment: the
// metrics scored row by row during a run, kept trace or not and through the
// spill file, are bit for bit those of the whole trace scored at the end.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "experiment/runner.h"
#include "experiment/spec.h"

namespace ortholab {
namespace {

// experiments/**/*.json as scripts/run-experiments runs them.
std::vector<std::string> ShippedExperiments() {
  namespace fs = std::filesystem;
  std::vector<std::string> out;
  const fs::path root = fs::path(ORTHOLAB_TEST_SOURCE_DIR) / "experiments";
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() != ".json" || name.rfind("thresholds", 0) == 0 ||
        name == "paper_tables.json" || name == "claims.json" ||
        name.find("sweep") != std::string::npos ||
        name.rfind("robust_", 0) == 0)  // the robust studies' tune files
      continue;
    out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

class ShippedMetricsTest : public ::testing::TestWithParam<std::string> {};

TEST_P(ShippedMetricsTest, StreamingEqualsTheWholeTraceBitForBit) {
  ExperimentSpec spec = LoadExperiment(GetParam());
  // The MPC's runs are the slow ones: their first 2 s, when no window
  // starts later (scripts/run-experiments compares the full runs).
  bool late_window = false;
  for (const auto& w : spec.metrics.windows) late_window |= w.config.t0_s >= 2;
  const bool mpc = spec.controller.type == "mpc" ||
                   spec.controller.ConfigJson().dump().find("\"mpc\"") !=
                       std::string::npos;  // an inner loop
  if (mpc && !late_window) spec.duration_s = std::min(spec.duration_s, 2.0);
  ModelPtr model = LoadExperimentModel(spec);
  const RunOutput kept = RunExperiment(spec, model.get());
  Json whole;
  try {
    whole = ScoreTrace(spec, kept.trace);
  } catch (const std::invalid_argument& e) {
    whole = {{"error", e.what()}};
  }
  EXPECT_EQ(kept.metrics.dump(), whole.dump());

  RunLoopOptions options;
  options.keep_trace = false;
  options.metrics_memory_bytes = 4096;  // a few hundred rows, then the file
  const RunOutput lean = RunExperiment(spec, model.get(), options);
  EXPECT_EQ(lean.status, kept.status);
  EXPECT_EQ(lean.message, kept.message);
  EXPECT_EQ(lean.steps, kept.steps);
  EXPECT_EQ(lean.metrics.dump(), kept.metrics.dump());
  EXPECT_TRUE(lean.trace.values.empty());
}

INSTANTIATE_TEST_SUITE_P(
    Experiments, ShippedMetricsTest, ::testing::ValuesIn(ShippedExperiments()),
    [](const ::testing::TestParamInfo<std::string>& info) {
      std::string s =
          std::filesystem::path(info.param).parent_path().filename().string() +
          "_" + std::filesystem::path(info.param).stem().string();
      for (char& c : s) {
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
      }
      return s;
    });

}  // namespace
}  // namespace ortholab
