// Fuzz target: a thresholds file, read as `check` reads it, against a fixed
// set of results. Property: a malformed file is an InputError; a check that
// cannot be evaluated is a failed check, never an exception.
#include <string>
#include <vector>

#include "fuzz_util.h"
#include "papers/verdict.h"
#include "report/check.h"

namespace {
std::vector<ortholab::ResultRecord> Results() {
  using ortholab::Json;
  auto record = [](const std::string& id, const std::string& status,
                   double ah) {
    Json result = {
        {"experiment", id.substr(id.rfind('/') + 1)},
        {"status", status},
        {"steps", 1000},
        {"metrics",
         {{"ah", ah},
          {"overshoot_pct", 3.5},
          {"steady_error", 0.02},
          {"settling_time_s", nullptr},
          {"stats", {{"mean_force_N", 2.5}}},
          {"windows", {{"after_step", {{"ah", ah / 2}}}}}}},
        {"spec", {{"controller", {{"kd", 100}, {"type", "impedance"}}}}}};
    return ortholab::ResultRecord{id, "/results/" + id, result};
  };
  return {record("paper_a/t1_impedance", "ok", 2.12),
          record("paper_a/t1_adaptive", "ok", 0.36),
          record("spring_1dof_impedance", "diverged", 10.0)};
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ortholab;
  static const std::vector<ResultRecord> results = Results();
  const std::string path = fuzz::WriteInput("thresholds.json", data, size);
  fuzz::ExpectOnlyInputErrors([&] {
    std::vector<CheckOutcome> outcomes = RunChecks(path, results, CheckClaims);
    CheckTable(outcomes);
  });
  return 0;
}
