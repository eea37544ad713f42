// The controller contract as a test anyone can run: every registered
// controller (built-in or from a plugin) must build from its registry
// example, round-trip its config, reject unknown keys, bind to its example
// model, produce finite controls without writing past the actuator count,
// and behave the same after Reset as a fresh instance. The gtest suite runs
// it over the registry; `ortholab controllers TYPE --check` runs it on one.
#pragma once

#include <string>
#include <vector>

#include "controllers/registry.h"

namespace ortholab {

struct ContractResult {
  std::string check;  // what was checked, e.g. "finite output"
  bool ok = false;
  // Why it failed; for a pass, an optional note (e.g. "Reset binds no
  // names" for a controller that reads no channel and names no actuator).
  std::string detail;
};

// Runs every check on `entry`'s example_mjcf and example_config. A check
// whose precondition failed (no controller to step) is reported as failed
// with the reason, so the list always has the same checks in the same
// order. Never throws for a misbehaving controller.
std::vector<ContractResult> RunControllerContract(const ControllerEntry& entry);

// Control steps of each rollout.
constexpr int kContractSteps = 50;

}  // namespace ortholab
