// The runs of `tune` and `fit` (and of `tune --pareto`'s tunes): their
// cache OUT/runs/ holds a results store (results.sqlite, one writer, as a
// sweep's: report/results_store.h) and, with `--layout folders`, a folder
// per run (result.json, timing.json) as before the store; a pool of worker
// processes runs each evaluation's cases that the cache does not hold
// verified. Also the worker's reply of a variant run without its folder,
// which a sweep's workers send too.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "report/identity.h"
#include "report/results_store.h"
#include "sweep/evaluate.h"
#include "sweep/worker_pool.h"

namespace ortholab {

// A variant run by a worker (ResolveAndRun) as the worker's reply: its id,
// status, message, identity (JSON text), the result's and timing's bytes,
// whether it has a folder, and its metrics (parsed, for the store's
// flattened columns).
Json VariantRunReply(VariantRun run);
// The store's row of a reply of VariantRunReply, at plan index `index`
// (params left empty).
StoredRun StoredRunFromReply(int64_t index, const Json& reply);

// The store's row of the result `result` of run `id`, its files' bytes in
// `texts` (index and params left empty).
StoredRun StoredRunOf(const std::string& id, const Json& result, RunTexts texts,
                      bool folder);

struct RunCacheOptions {
  std::string out_dir;  // the command's --out; the cache is OUT/runs/
  int jobs = 1;         // workers, at most the cases of one evaluation
  IsolationOptions isolation;
  bool layout_folders = false;  // also OUT/runs/<id>/ per run
};

// One run of an evaluation: a spec document, its paths relative to
// `spec_file`; `what` names it on stderr when its worker fails.
struct CacheCase {
  Json doc;
  std::string spec_file;
  std::string what;
};

struct CachedRun {
  std::string id;  // VariantId of the resolved spec
  Json result;     // its result.json
  bool reused = false;
};

class RunCache {
 public:
  // Creates OUT/runs/, removes OUT's orphaned temporaries, opens the store
  // (the one writer) and the pool of min(jobs, max_cases) workers, which
  // run with `models`.
  RunCache(const RunCacheOptions& o, size_t max_cases, ModelCache* models);
  RunCache(const RunCache&) = delete;
  RunCache& operator=(const RunCache&) = delete;

  // Every case's result, in case order, whatever the order the workers
  // finish in: a verified row of the store (or, with folders or a cache of
  // the layout before the store, a complete folder) of the same spec and
  // identity is reused; any other case runs (a document the spec rejects
  // becomes its `error` result). Rows are committed before it returns.
  std::vector<CachedRun> Evaluate(const std::vector<CacheCase>& cases);

  int64_t executed() const { return executed_; }
  int64_t reused() const { return reused_; }
  const RerunReasons& reruns() const { return reruns_; }

 private:
  // Puts the row of a run of `id` (its index: its old row's, else the next
  // free one).
  void Put(StoredRun row, const Json& result);

  RunCacheOptions o_;
  std::string runs_dir_;
  ModelCache* models_;
  ResultsStore store_;
  int64_t next_index_ = 0;
  WorkerPool pool_;
  int64_t executed_ = 0, reused_ = 0;
  RerunReasons reruns_;
};

}  // namespace ortholab
