// A test controller that holds its actuators at 0 and sleeps on chosen
// calls, for the tests of a run's compute timing (timing.json). It is put
// into a parsed spec directly (UseSleepyController), not into the registry.
#pragma once

#include <ortholab/registry.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <thread>
#include <vector>

#include "experiment/spec.h"

namespace ortholab::testing {

struct SleepyConfig {
  std::vector<double> sleep_calls;  // 1-based calls that sleep
  double sleep_s = 0.0;
  template <class Archive>
  void Serialize(Archive* a) {
    a->Visit(ORTHOLAB_NVP(sleep_calls), {"", "calls that sleep (1-based)"});
    a->Visit(ORTHOLAB_NVP(sleep_s), {"s", "how long they sleep"});
  }
};

class SleepyController : public ConfiguredController<SleepyConfig> {
 public:
  using ConfiguredController::ConfiguredController;
  void Reset(const PlantView& plant) override {
    nu_ = plant.model()->nu;
    calls_ = 0;
  }
  void Compute(const Observation&, const std::vector<double>&, double,
               double* ctrl) override {
    ++calls_;
    std::fill(ctrl, ctrl + nu_, 0.0);
    const auto& s = config_.sleep_calls;
    if (std::find(s.begin(), s.end(), calls_) != s.end())
      std::this_thread::sleep_for(
          std::chrono::duration<double>(config_.sleep_s));
  }

 private:
  int nu_ = 0;
  int calls_ = 0;
};

// `spec` with its controller replaced by a SleepyController sleeping
// `sleep_s` on `calls` (its period_s kept).
inline void UseSleepyController(ExperimentSpec* spec, std::vector<double> calls,
                                double sleep_s) {
  SleepyConfig config;
  config.sleep_calls = std::move(calls);
  config.sleep_s = sleep_s;
  spec->controller.type = "test_sleepy";
  spec->controller.config =
      std::make_shared<TypedControllerConfig<SleepyController, SleepyConfig>>(
          config);
}

}  // namespace ortholab::testing
