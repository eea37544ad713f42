// Reproduction verdicts: every claim a paper makes, listed in claims.json
// beside its experiments (format in docs/verdicts.md), the paper's value,
// ours under each protocol, and a verdict computed from the results: never
// typed by hand. `table DIR`, `report --paper DIR` and `check` (a
// {"claims": FILE} entry) use it.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "report/check.h"
#include "report/table.h"

namespace ortholab {

// The three verdicts, in order of agreement.
inline constexpr const char* kReproduced = "reproduced";
inline constexpr const char* kDiffers = "differs";
inline constexpr const char* kNotReproduced = "not reproduced";
// A row whose value was calibrated to the paper (its `calibrated` key):
// shown and counted apart, never as reproduced, whatever the numbers.
inline constexpr const char* kCalibrated = "calibrated";

// One claim under one protocol.
struct ClaimVerdict {
  std::string id;          // the claim's id, e.g. "T2.adaptive.ah"
  std::string claim;       // what the paper says, in words
  std::string protocol;    // e.g. "simulation (sec. 4.1, 1-DoF plant)"
  std::string experiment;  // the run our value comes from
  std::string paper;       // the paper's value as shown ("0.36", "< 2 N")
  std::string ours;        // ours as shown ("0.41", "never settles")
  std::string verdict;     // kReproduced, kDiffers, kNotReproduced, kCalibrated
  // The claim group: the claim id up to its first dot ("T2").
  std::string group;
  // Non-empty on a reading row: the alternative set-up it reads ("actuator
  // lag tau_a = 1.5 s"); counted apart from the default rows.
  std::string reading;
  // Non-empty on a calibrated row: what was calibrated to the paper.
  std::string calibrated;
  // Why it is not reproduced: the claim's own one-line reason, then what the
  // numbers say; empty when reproduced.
  std::string reason;
  std::string expect;  // the verdict `check` requires ("" = not guarded)
  // Empty when the row is reproduced or its why fits it (the table, window
  // and direction it states are the row's); else what disagrees, or that
  // no why is given: `check` fails such a row.
  std::string reason_check;
  // Empty when every run the row reads is there and ended ok; else what is
  // wrong ("no result ...", "t1_adaptive: the run ended with status
  // diverged"): `check` fails such a row whatever it expects.
  std::string run;
};

// Calls `each` with a reader over every element of the array `key` of `r`
// (JSON path "key.I" under r's), in order, then Finish()es it (an unknown
// key is refused): a paper file's lists of tables, columns, rows, claims
// and protocols. InputError at `key` when it is missing, not an array or
// empty.
void ForEachListed(JsonReader& r, const std::string& key,
                   const std::function<void(JsonReader& element)>& each);

// True when `dir` holds a claims.json.
bool HasClaims(const std::string& dir);

// The experiment names claims_file refers to, in file order, each once.
// Throws InputError (file, JSON path) for a malformed file.
std::vector<std::string> ClaimExperiments(const std::string& claims_file);

// Every claim and protocol of claims_file with its verdict. A result that is
// missing or not ok is a "not reproduced" row saying so, with `run` set
// (check fails on it whatever it expects).
std::vector<ClaimVerdict> ComputeVerdicts(const std::string& claims_file,
                                          const ResultLookup& lookup);

// The count line of the default rows ("12 rows: 5 reproduced, 4 differ, 2
// not reproduced, 1 calibrated"), or with `readings` of the reading rows
// ("readings (beside the default rows, not counted with them): 3 rows:
// ...", "" when there are none).
std::string VerdictCounts(const std::vector<ClaimVerdict>& verdicts,
                          bool readings);

// The verdict table (claim, paper, protocol, ours, verdict, reason; a
// reading row's protocol says "; reading: TEXT") and the count line, the
// readings' count after "; " when there are any.
std::string VerdictTable(const std::string& title,
                         const std::vector<ClaimVerdict>& verdicts,
                         TableFormat format);

// `check`'s claims entries (report/check.h ClaimsEvaluator): one outcome per
// claim and protocol, passed when the computed verdict is the expected one
// (a verdict that gets better fails too: update expect).
std::vector<CheckOutcome> CheckClaims(const ClaimsCheck& c,
                                      const ResultLookup& lookup);

// A claim under one protocol as a number to fit (`ortholab fit`,
// docs/robust.md "Fitting a set-up to a table").
struct ClaimTarget {
  std::string id, protocol, experiment, metric;
  // equal, at_most, at_least or fills_band (then `paper` is the centre of
  // the band ours must fill and `band` its half-width).
  std::string compare;
  double paper = 0.0;     // the paper's number
  double band = 0.0;      // the verdicts' tolerance: max(abs, rel |paper|)
  std::string json_path;  // of the protocol entry ("claims.0.ours.1")
};

struct ClaimTargets {
  std::vector<ClaimTarget> targets;  // in file order
  std::vector<std::string> ids;      // every claim id, in file order
  // Ids of the less_than / greater_than claims: a relation to another run,
  // no number to fit.
  std::vector<std::string> relations;
};

// The numeric claims of claims_file (InputError for a malformed file).
ClaimTargets ReadClaimTargets(const std::string& claims_file);

// Our value's distance from the claim's band, in band units: |x - p| / band
// for `equal` and `fills_band`, (x - p) / band above the bound for `at_most` (0
// below it), (p - x) / band for `at_least`; it is <= 1 exactly when the verdict
// is "reproduced" before the AH parts rule (a zero band: 0 on the value,
// infinity off it).
double ClaimResidual(const ClaimTarget& t, double ours);

// The title line of claims_file.
std::string ClaimsTitle(const std::string& claims_file);

}  // namespace ortholab
