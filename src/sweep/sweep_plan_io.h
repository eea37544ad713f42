// The plan on disk (DIR/sweep.json) as the runner (sweep/sweep_runner.cc)
// and the summary and merge (sweep/sweep_summary.cc) both read it. Internal
// to src/sweep: the API is sweep/sweep_runner.h.
#pragma once

#include <cstdint>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "core/json_reader.h"

namespace ortholab::internal {

inline constexpr int kPlanSchema = 1;

std::string PlanPath(const std::string& dir);
std::string ResultPath(const std::string& dir, const std::string& id);

// The identity (as EmitPlan's) of DIR/sweep.json; nullopt when there is
// none, "" when it is not a plan.
std::optional<std::string> ExistingPlanIdentity(const std::string& dir,
                                                Json* pivot = nullptr);

// The InputError for an out_dir that holds another plan.
[[noreturn]] void PlanClash(const std::string& dir, bool suggest_force);

// The InputError for variants that no folder holds a complete result of:
// names the first few and gives `advice` (sweep_summary.cc).
[[noreturn]] void MissingVariants(const std::string& where,
                                  const std::vector<std::string>& missing,
                                  const std::string& advice);

struct PlanRow {
  int64_t index;
  std::string id;
  Json values;
};

// Streams a plan: the head, then each row, without holding them all.
class PlanReader {
 public:
  explicit PlanReader(const std::string& dir);
  const Json& head() const { return head_; }
  bool Next(PlanRow* row);

 private:
  [[noreturn]] void Bad() const;
  std::string path_;
  std::ifstream in_;
  Json head_;
};

}  // namespace ortholab::internal
