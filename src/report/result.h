// result.json, timing.json and trace.csv of one run, and the one writer of
// a run's folder (used by `run`, `sweep`, `tune` and `merge`). result.json
// holds only what the spec determines, so two runs of one spec give
// identical bytes; wall time and other noise go to timing.json.
//
// A run folder never pairs files of different runs. The writer removes the
// stale result.json first, then the stale trace.csv and timing.json, then
// writes trace.csv (streamed during the run, renamed into place only now),
// timing.json and result.json last, each atomically; so result.json present
// means its folder is complete. Each file also names the run it belongs to
// (checksums: FNV-1a 64 as 16 lowercase hex digits, core/files.h):
//   result.json  "spec_fnv1a64"     of the compact dump of its "spec" (the
//                                   sweep id of that spec)
//                "trace_csv"        {"bytes": N, "fnv1a64": H} of trace.csv,
//                                   present only when one was written
//                "content_fnv1a64"  of DumpJson of the document without
//                                   this key
//                "identity"         what besides the spec determines the
//                                   result (report/identity.h)
//   timing.json  "result_content_fnv1a64": the result's content_fnv1a64
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "experiment/runner.h"
#include "experiment/spec.h"

namespace ortholab {

inline constexpr int kResultSchemaVersion = 1;

inline constexpr const char* kResultFileName = "result.json";
inline constexpr const char* kTimingFileName = "timing.json";
inline constexpr const char* kTraceFileName = "trace.csv";

Json VersionsJson();
// The result of a run, without the checksums (the folder writer adds them).
// `identity` is the spec's RunIdentity (computed when null).
Json ResultJson(const ExperimentSpec& spec, const RunOutput& out,
                const Json& identity = Json());
// The `error` result of a spec document the parser rejected (a sweep
// variant or tune point whose values are out of range): its message, no
// metrics, no steps; its identity BuildIdentity() unless given.
Json ErrorResultJson(const Json& doc, const std::string& message,
                     const Json& identity = Json());
// The result of a run that did not end by itself (`status` crashed,
// timeout, out_of_memory, or error from an exception its worker caught):
// `doc` the resolved spec, the message, no metrics, no steps; its identity
// (the spec's RunIdentity, computed by the caller) BuildIdentity() unless
// given.
Json FailedResultJson(const Json& doc, const std::string& status,
                      const std::string& message,
                      const Json& identity = Json());
// timing.json without its result_content_fnv1a64 (the writer adds it):
// wall_time_s, steps_per_s, realtime_factor and kControllerComputeKey,
// ComputeTimingJson of the run's controller compute times.
Json TimingJson(const RunOutput& out);
inline constexpr const char* kControllerComputeKey = "controller_compute";
// {"clock": "steady_clock", "calls", "period_us", "mean_us", "p50_us",
// "p99_us", "max_us" (null without calls), "over_period" (calls over
// period_us), "quantiles": "exact" or "histogram"} (docs/sweep.md).
Json ComputeTimingJson(const ComputeTiming& timing);
// DIR/timing.json when it belongs to `result` (its result_content_fnv1a64
// is the result's content_fnv1a64) and parses; else null (missing, another
// run's, or not JSON).
Json ReadRunTiming(const std::string& dir, const Json& result);
// The same file's bytes ("" when it is not `result`'s).
std::string ReadRunTimingText(const std::string& dir, const Json& result);
std::string TraceCsv(const Trace& trace);

// FNV-1a 64 of spec.dump(): equal to the sweep's VariantId of that spec.
std::string SpecChecksum(const Json& spec);
// FNV-1a 64 of DumpJson(result) without "content_fnv1a64".
std::string ResultContentChecksum(const Json& result);

struct VerifyOptions {
  // Hash the whole trace.csv against the fnv1a64 its result records (for a
  // reader that uses the trace); else only its size is compared.
  bool trace_checksum = false;
};

// The one check every reader (check, table, report, merge, resume, tune)
// makes before it believes a run folder: DIR/result.json parses within the
// input limits, is an object with a string "experiment", a status of
// RunStatusNames(), a "metrics" object and a "spec"; its content_fnv1a64
// and spec_fnv1a64 match its content; the trace.csv it names is there with
// its size (and checksum when asked). True with `result` set; else false
// with `why` saying what failed ("no result.json", "content_fnv1a64 does
// not match its content (edited by hand?)", ...). A result of an older
// version, which has no checksums, is not verified.
bool VerifyResult(const std::string& dir, Json* result, std::string* why,
                  const VerifyOptions& options = {});

// VerifyResult of result.json's text held elsewhere (a results store's
// row, report/results_store.h): the same checks, the trace.csv it names
// looked for in `dir`; `why` names DIR/result.json's checks as for a file.
bool VerifyResultText(const std::string& text, const std::string& dir,
                      Json* result, std::string* why,
                      const VerifyOptions& options = {});

// The bytes of a run's result.json and timing.json ("" none) as the folder
// writer writes them; a sweep's results store keeps them instead of files.
struct RunTexts {
  std::string result, timing;
};
// `result` with the writer's checksums (spec_fnv1a64, content_fnv1a64; a
// trace_csv it holds is kept) as *sealed, and the files' bytes: timing.json's
// (naming the result) when `timing` is given.
RunTexts SealRunTexts(Json result, const Json* timing, Json* sealed = nullptr);

struct RunFolderOptions {
  bool trace = false;  // stream trace.csv
  // false: nothing is written (no folder, no trace): the caller keeps the
  // texts RunIntoFolder gives (a sweep's results store).
  bool write_folder = true;
  // An InputError from the run (a name the model lacks, a model that does
  // not load) becomes an `error` result in the folder (sweep, tune); else it
  // propagates (run). Either way the earlier run's files are gone.
  bool input_errors_are_results = false;
  // The spec's RunIdentity when the caller has it (a sweep computed it to
  // check for reuse); null: computed here.
  Json identity;
  // The run's plant from here (RunLoopOptions::plants); null: its own.
  PlantCache* plants = nullptr;
};

// Runs `spec` on the model `get_model` returns (called once, inside the
// error handling) and writes the run folder `dir` (created if needed; its
// orphaned temporaries removed). Before anything else, an existing `dir`
// loses what an earlier run left (result.json first, then trace.csv and
// timing.json), so a run that dies at any later point (signal, crash, a
// throw from the model or controller, a full disk) leaves no result. The trace
// goes to disk as the run makes it, not into memory. Returns the result.json
// document written (and *texts, if given, the files' bytes). Throws
// std::runtime_error on I/O failure, and refuses a `dir` that is a symlink.
Json RunIntoFolder(const std::string& dir, const ExperimentSpec& spec,
                   const std::function<const mjModel*()>& get_model,
                   const RunFolderOptions& options, RunTexts* texts = nullptr);

// Writes the folder of a spec document the parser rejected: result.json of
// ErrorResultJson (stale trace.csv and timing.json removed). Returns it;
// *texts (if given) gets its bytes, and an empty `dir` with `texts` writes
// nothing.
Json WriteRejectedRun(const std::string& dir, const Json& doc,
                      const std::string& message, const Json& identity = Json(),
                      RunTexts* texts = nullptr);

// Writes the folder of a run whose worker failed (sweep/worker_pool.h):
// result.json of FailedResultJson(doc, status, message), stale trace.csv and
// timing.json removed, with the writer's checksums. Returns it; `texts` and
// an empty `dir` as WriteRejectedRun's.
Json WriteFailedRun(const std::string& dir, const Json& doc,
                    const std::string& status, const std::string& message,
                    const Json& identity = Json(), RunTexts* texts = nullptr);

// Writes DIR/<spec.name>/ from a finished run held in memory (its trace
// when `write_trace`), in the same order and with the same checksums.
// Returns the run's folder. Throws std::runtime_error on I/O failure.
std::string WriteRunFiles(const std::string& out_dir,
                          const ExperimentSpec& spec, const RunOutput& out,
                          bool write_trace);

// The result.json of `dir` when the folder holds a complete run of exactly
// `spec` (a resolved spec, or the document of a rejected one): VerifyResult
// holds with the trace's checksum, its spec is `spec`, and its identity is
// `identity` (the one computed now). Else null: a resume runs it again (also
// a result of an older version, which has no checksums). When a complete
// result of `spec` is there but its identity differs, *why (if given) gets
// the differences (IdentityDifferences: "probe.xml changed"); else it is left
// empty.
Json ReadCompleteRun(const std::string& dir, const Json& spec,
                     const Json& identity,
                     std::vector<std::string>* why = nullptr);
// ReadCompleteRun of result.json's text held elsewhere (a store's row),
// its trace.csv, if it names one, in `dir`.
Json ReadCompleteRunText(const std::string& text, const std::string& dir,
                         const Json& spec, const Json& identity,
                         std::vector<std::string>* why = nullptr);
// The same, knowing only the spec's checksum (a sweep id), for merge.
Json ReadCompleteRunById(const std::string& dir, const std::string& spec_id);

// Copies the complete run folder `from` (ReadCompleteRunById holds) into
// `to` with the writer's order: trace.csv when its result names one
// (its checksum verified while copying), timing.json when it belongs to the
// result, result.json byte for byte last. Throws std::runtime_error on I/O
// failure or a trace that does not match its result.
void CopyRunFolder(const std::string& from, const std::string& to);

// Copies FROM/trace.csv to TO/trace.csv (TO created if needed) when
// `result` names one, its size and checksum verified while copying (a
// results store's variant folder: only its files are in the folder).
// Throws std::runtime_error on I/O failure or a trace that does not match.
void CopyRunTrace(const Json& result, const std::string& from,
                  const std::string& to);

}  // namespace ortholab
