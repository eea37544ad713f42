// The one evaluation of a variant that `sweep`, `tune` and `run` share: a
// spec document becomes a run folder named by its id, reused when the folder
// already holds its complete result. Split in two halves, so the reuse check
// stays in the parent and only the run goes to a worker process.
#pragma once

#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "experiment/spec.h"
#include "plant/plant.h"
#include "report/identity.h"
#include "report/result.h"
#include "report/results_store.h"
#include "sweep/worker_pool.h"

namespace ortholab {

// Models by file, each loaded once and shared read-only by every run; safe
// to use from several threads. Also the plants the runs of this process
// reuse (plants(): one run at a time, as a worker runs them).
class ModelCache {
 public:
  // spec.model_path's model; InputError naming the spec's `model` field
  // when it does not load.
  const mjModel* Get(const ExperimentSpec& spec);
  // The files' hashes for the runs' identities, as loaded models are: once
  // per path while this cache lives.
  IdentityCache& identities() { return identities_; }
  // The model/data pairs RunVariant and ResolveAndRun run on
  // (plant/plant.h): a worker's own after the fork.
  PlantCache* plants() { return &plants_; }

 private:
  IdentityCache identities_;
  std::mutex mu_;
  std::map<std::string, ModelPtr> models_;
  PlantCache plants_;
};

struct VariantEvaluation {
  std::string id;       // VariantId of the resolved spec (of `doc` if rejected)
  Json result;          // the folder's result.json
  bool reused = false;  // found complete on disk, not run now
  // Run again although a complete result of its spec was there: why (its
  // identity's differences, report/identity.h); empty otherwise.
  std::vector<std::string> rerun_why;
  bool ok() const { return result.value("status", "error") == "ok"; }
};

// The first half of an evaluation, done where the plan is (the parent of
// the workers): what the variant is and whether its folder already holds
// its result.
struct VariantCheck {
  std::string id;   // VariantId of `resolved`
  std::string dir;  // PARENT_DIR/<id>
  Json resolved;    // the resolved spec; the document itself when rejected
  // The parser's message, or that of a file the identity cannot read (an
  // include gone), which makes the variant an `error` result as a model
  // that does not load would.
  std::optional<std::string> rejected;
  // RunIdentity of the current files (BuildIdentity() when rejected).
  Json identity;
  // The folder's complete result of this spec and identity
  // (ReadCompleteRun), null when it must run. With `retry_failed`, only an
  // `ok` result counts.
  Json reusable;
  // A complete result of this spec with another identity: its differences.
  std::vector<std::string> rerun_why;
  // Where `reusable` came from: the store's row (its index and bytes), or
  // the folder (`stored` empty).
  std::optional<StoredRun> stored;
};

// Parses `doc` (its paths relative to `spec_file`), computes its identity
// (files hashed once per path in `identities`) and looks for its complete
// result: in `store` (when given: its row of this id, verified like a file,
// report/result.h ReadCompleteRunText), else in PARENT_DIR/<id>/.
VariantCheck CheckVariant(const Json& doc, const std::string& spec_file,
                          const std::string& parent_dir, bool retry_failed,
                          IdentityCache* identities,
                          const ResultsStore* store = nullptr);

// A variant resolved and run where the worker is (a sweep's worker parses
// the variant itself, so the parent does not): `check` as CheckVariant's
// without the reuse lookup; the result run (or the rejected one) with its
// files' bytes in `texts`, written into check.dir only when `write_folder`
// (always with `trace`).
struct VariantRun {
  VariantCheck check;
  Json result;
  RunTexts texts;
  bool folder = false;  // check.dir holds its files
};
VariantRun ResolveAndRun(const Json& doc, const std::string& spec_file,
                         const std::string& parent_dir, ModelCache* models,
                         bool trace, bool write_folder);

// The second half: runs the document into `dir` with the model from
// `models` (trace.csv when `trace`; its identity from models->identities()) and
// returns the result.json written. An InputError from the run is an `error`
// result when `input_errors_are_results`, else it propagates (the folder left
// as it was). Throws WriteError on I/O failure; a document the parser rejects
// throws its InputError (CheckVariant found it first).
Json RunVariant(const Json& doc, const std::string& spec_file,
                const std::string& dir, ModelCache* models, bool trace,
                bool input_errors_are_results);

// Both halves in this process: returns the folder's result when it is
// complete for this spec (report/result.h ReadCompleteRun); else runs it
// (RunVariant, InputErrors as results), or, when the parser rejects the
// document, writes its `error` result. Throws WriteError on I/O
// failure. Isolated evaluation: sweep/worker_pool.h.
VariantEvaluation EvaluateVariant(const Json& doc, const std::string& spec_file,
                                  const std::string& parent_dir,
                                  ModelCache* models, bool trace);

// The limits and resume rule of isolated runs (--run-timeout, --run-memory,
// --retry-failed on `run`, `sweep` and `tune`; docs/sweep.md).
struct IsolationOptions {
  std::optional<double> run_timeout_s;  // none: RunTimeout_s's default
  double run_memory_MB = 0;             // 0: no limit
  bool retry_failed = false;            // rerun every result that is not ok
};

// The result of a variant a worker ran into `dir`: its result.json; or,
// when the worker failed, the failed result written here (WriteFailedRun of
// `resolved` with its `identity`) after a line on stderr "WHAT: STATUS:
// MESSAGE" (none when `what` is empty). An InputError from the run is
// rethrown when not `input_errors_are_results` (the folder left as it was);
// a WriteError the worker met is rethrown (no result: the command stops).
// With `texts`, they get the failed result's bytes, and an empty `dir`
// writes no folder.
Json VariantResult(const WorkerReply& reply, const std::string& dir,
                   const Json& resolved, const Json& identity,
                   const std::string& what, bool input_errors_are_results,
                   RunTexts* texts = nullptr);

// `run`'s evaluation (the CLI's and the Python package's): `spec` into
// OUT_DIR/<name>/ by one worker process, with no reuse. The model loads and
// the identity is computed here first, so bad input throws InputError before
// anything runs. Returns the result.json written (a failed worker's result
// too) and sets `*dir` to the folder.
Json RunExperimentIsolated(const ExperimentSpec& spec,
                           const std::string& out_dir, bool trace,
                           const IsolationOptions& isolation, std::string* dir);

}  // namespace ortholab
