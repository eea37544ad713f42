// The plan on disk (DIR/sweep.json) as the runner (sweep/sweep_runner.cc)
// and the summary and merge (sweep/sweep_summary.cc) both read it. Internal
// to src/sweep: the API is sweep/sweep_runner.h.
//
// Schema 3: one line, the plan's head and no variant rows,
//   {"head": {"schema_version": 3, "experiment", "source", "spec_file",
//             "paths", "size", "base", "document", "axes", "pivot"?}}
// "axes" holds the sweep as parsed (grid and zip axes as their generator,
// {"path", "linspace"|"logspace": [a, b, n]}, when their values are exactly
// what one makes, else with their values,
// the random block with its seed, the uncertainty block with its seed), so
// variant i (its values, document and id) is computed from the head alone
// when it is checked or run: writing or reading a plan never enumerates it.
// A schema 1 or 2 plan (an older ortholab's: one row per variant; axes as
// value lists) is refused
// naming its file; `sweep --force` rewrites it (complete results of the
// same variants are reused: their ids are unchanged).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "sweep/sweep_runner.h"
#include "sweep/sweep_spec.h"

namespace ortholab::internal {

inline constexpr int kPlanSchema = 3;
// summary.json's schema_version: 1, as before plans dropped their rows.
inline constexpr int kSummarySchema = 1;

std::string PlanPath(const std::string& dir);
std::string ResultPath(const std::string& dir, const std::string& id);

// The head of `plan` as sweep.json records it.
Json PlanHead(const SweepPlan& plan);

// The plan's identity: FNV-1a 64 of the head without "source",
// "spec_file" and "pivot" (where the plan was named from and how it is
// shown), so the same sweep named by another path is the same plan.
std::string PlanIdentity(const Json& head);

// The sweep as parsed, and back (InputError naming `file` when it is not).
Json SweepAxesJson(const SweepSpec& sweep);
SweepSpec SweepAxesFromJson(const Json& axes, const std::string& file);

// The id of a variant's document: of its resolved spec when it parses, of
// the document if not (that variant is an `error` result).
std::string VariantDocumentId(const Json& doc, const std::string& spec_file);

// The identity (PlanIdentity) of DIR/sweep.json; nullopt when there is
// none, "" when it is not a plan of this schema.
std::optional<std::string> ExistingPlanIdentity(const std::string& dir,
                                                Json* pivot = nullptr);

// The InputError for an out_dir that holds another plan (or a plan of an
// older schema, named as such).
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

// Reads a plan's head; Next computes the rows one at a time from it (the
// variant's values, and its id by parsing its spec), never holding them
// all. Next needs the plan's input files (the base spec, its model) where
// it runs; readers that have the ids elsewhere (the results store) use
// head() only.
class PlanReader {
 public:
  explicit PlanReader(const std::string& dir);
  const Json& head() const { return head_; }
  int64_t size() const { return size_; }
  bool Next(PlanRow* row);

 private:
  [[noreturn]] void Bad(const std::string& why) const;
  std::string path_;
  Json head_;
  int64_t size_ = 0;
  int64_t next_ = 0;
  std::optional<SweepPlan> plan_;  // rebuilt from the head on first Next
};

}  // namespace ortholab::internal
