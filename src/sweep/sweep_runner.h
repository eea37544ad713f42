// Runs the variants of a sweep in N worker processes (sweep/worker_pool.h)
// into DIR/<id>/result.json,
// resumably (complete results are skipped; every file is written atomically,
// so a kill -9 at any moment loses at most the runs in flight), shardable,
// and summarises them into summary.json / summary.csv that depend only on the
// results on disk, never on thread count or order of completion.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "sweep/evaluate.h"
#include "sweep/sweep_spec.h"

namespace ortholab {

struct SweepPlan {
  std::string file;       // the experiment (or sweep file) it came from
  std::string spec_file;  // the base experiment's file (anchors its paths)
  Json base;              // resolved base spec (overrides applied)
  // The base's document (migrated, overrides applied): each variant sets
  // its values here and is parsed once (VariantDocument).
  Json document;
  SweepSpec sweep;
  // A sweep file's `pivot`: how the report and `table` show it ({"rows",
  // "cols", "metrics", "agg", "higher_is_better", "all", "title"}); null if
  // none. Written to sweep.json and summary.json; not part of the plan's
  // identity.
  Json pivot;
};

// Reads an experiment with a `sweep` object, or a sweep file
// {"base": "EXP.json", "sweep": {...}}; `grid`/`zip` add shell axes
// ("--grid"), `sets` fix fields for every variant ("--set"). Validates every
// swept path against the resolved base. Throws InputError.
SweepPlan LoadSweepPlan(const std::string& file,
                        const std::vector<std::string>& grid,
                        const std::vector<std::string>& zip,
                        const std::vector<std::string>& sets);

// The variant's spec document before parsing: base with its swept values.
// A value the variant cannot have (an uncertainty draw at a grid point
// lacking the field, a draw that is no finite number, a path its axis
// value cannot take) throws its InputError; with `rejected`, sets it to the
// error's text instead and returns the document with the values it could
// set: the variant is then an `error` result.
Json VariantDocument(const SweepPlan& plan, int64_t index,
                     std::string* rejected = nullptr);

struct SweepOptions {
  std::string out_dir;
  int jobs = 0;  // 0: every core
  int shard_index = 0,
      shard_count = 1;  // run indices i with i % count == index
  bool trace = false;
  bool force = false;  // replace another sweep's plan in out_dir
  // --layout folders: every variant also gets DIR/<id>/ with result.json and
  // timing.json (the layout before the store); else only a traced one does.
  bool layout_folders = false;
  // The store's rows are committed every commit_rows rows or commit_s
  // seconds, whichever comes first: a kill -9 loses at most those.
  int64_t commit_rows = 512;
  double commit_s = 0.5;
  // Variants per message to a worker: 0 picks it from how long variants run
  // (kBatchWork_s of work, at most kMaxBatch); N > 0 always N (tests).
  int64_t batch_variants = 0;
  bool progress = true;
  bool progress_tty = false;   // redraw one line instead of printing lines
  IsolationOptions isolation;  // --run-timeout, --run-memory, --retry-failed
  // Called after each variant of this shard (run, reused or rejected) with
  // the count done so far, the shard's total and whether it was ok; from the
  // calling thread (the Python package's progress callback).
  std::function<void(int64_t done, int64_t total, bool ok)> on_variant;
};

// A batch of variants handed to a worker in one message is about this much
// work, and at most this many variants.
inline constexpr double kBatchWork_s = 0.005;
inline constexpr int64_t kMaxBatch = 32;

struct SweepOutcome {
  int64_t total = 0;    // variants in this shard
  int64_t ran = 0;      // run now
  int64_t skipped = 0;  // complete results found
  int64_t not_ok = 0;   // status other than ok (ran or skipped)
  // Of `ran`: variants whose complete result was there but built from other
  // inputs (report/identity.h), and why: "2 variants rerun: probe.xml
  // changed" ("" when none).
  int64_t rerun = 0;
  std::string rerun_message;
};

// Throws InputError("--out", "", ...) naming the file when out_dir holds
// (at any depth) a file the sweep reads: the sweep or experiment file, the
// base spec, any file a string of the base spec or of an axis names (the
// MJCF, CSV references, a controller's model, plugins) and the loaded
// plugins. The sweep writes its plan, summary and variant folders there;
// --force never overrides this. Nothing is written before it.
void RefuseInputsInOutput(const SweepPlan& plan, const std::string& out_dir);

// Throws InputError("--out", "", ...) when out_dir holds an input
// (RefuseInputsInOutput), or when out_dir/sweep.json holds another plan and
// not `force`. The same plan (also named by another path
// to the experiment) is fine: it resumes.
void CheckSweepFolder(const SweepPlan& plan, const std::string& out_dir,
                      bool force);

// Writes DIR/sweep.json (the plan; CheckSweepFolder first) and runs this
// shard's variants, skipping each whose folder holds a complete, verified
// result of its spec and identity (report/result.h ReadCompleteRun; with
// retry_failed only an ok one). Each run goes to one of `jobs` worker
// processes. Bad input found before the first run throws InputError; a
// variant that fails (its spec is out of range, the run diverges, its worker
// crashes, times out or runs out of memory) is a result with that status,
// named on stderr.
SweepOutcome RunSweep(const SweepPlan& plan, const SweepOptions& options);

// Writes summary.json and summary.csv into `dest_dir` (empty: DIR) from
// DIR/sweep.json and DIR's results store (or, without one, the variants'
// result.json files), in variant order: the same bytes wherever they are
// written. Throws InputError naming the missing variants when some have no
// result (a shard not merged yet).
void WriteSweepSummary(const std::string& out_dir,
                       const std::string& dest_dir = "");

// When a sweep (and a merge) writes its summary files (`--summaries`,
// docs/sweep.md "Summaries at scale"): always, never, or (auto) when the plan
// has at most kAutoSummaryMaxVariants variants; `ortholab summary DIR`
// writes them from the store on demand.
enum class SummaryPolicy { kAuto, kAlways, kNever };
inline constexpr int64_t kAutoSummaryMaxVariants = 20000;
// "auto", "always", "never"; InputError("--summaries", ...) otherwise.
SummaryPolicy ParseSummaryPolicy(const std::string& name);
bool WritesSummaries(SummaryPolicy policy, int64_t plan_size);
// Removes DIR/summary.json and DIR/summary.csv (stale once the store is
// written again without them).
void RemoveSummaries(const std::string& out_dir);

// Combines shard output folders into `out_dir` (run folders copied with
// their trace.csv and timing.json, plan checked to be the same in every
// input and in out_dir), then writes the summary. Everything is checked
// before anything is written (InputError: another plan, a variant with no
// complete result anywhere, results built from different inputs: two
// results of one variant with different identities, or results whose
// identities disagree on an input they share, a file, a plugin, the
// ortholab build or MuJoCo; the message names it). The identities are
// compared with each other, not with the files here: a merge may run where
// the inputs are not; a new out_dir is built beside it and renamed
// into place, so a failed merge leaves nothing. `merge DIR --out DIR`
// merges in place. Shards with a results store (report/results_store.h):
// their rows (each verified) go into out_dir's store, with the variant
// folders they have; every store must hold the plan of the first (meta
// plan_identity, plan_size, paths; else InputError naming the store), and
// the missing variants are named by plan index.
void MergeSweeps(const std::vector<std::string>& inputs,
                 const std::string& out_dir);

}  // namespace ortholab
