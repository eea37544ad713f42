// Slurm job scripts for a sweep: a job array with one task per shard
// (`ortholab sweep ... --shard ${SLURM_ARRAY_TASK_ID}/N`) and a merge job
// that runs after it (`ortholab merge DIR --out DIR`). Pure functions: they
// build text and never call Slurm, so they are testable anywhere.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/text.h"
#include "sweep/evaluate.h"

namespace ortholab {

// Default number of shards: min(variants, kDefaultSlurmShards).
inline constexpr int kDefaultSlurmShards = 64;

struct SlurmScriptOptions {
  std::string binary;      // absolute path of the ortholab binary
  std::string experiment;  // absolute path of the experiment (or sweep file)
  std::string out_dir;     // absolute output folder (shared by every task)
  std::vector<std::string> grid, zip, sets;  // passed through, shell-quoted
  // Controller plugins the sweep loaded (absolute paths), passed on to every
  // task as --plugin so a plugin's controllers run on the cluster too.
  std::vector<std::string> plugins;
  int64_t variants = 0;             // variants in the plan
  std::optional<int> shards;        // --shards (default min(variants, 64))
  std::optional<int> max_parallel;  // --max-parallel: %K on the array
  std::optional<int> jobs;          // --jobs: --cpus-per-task
  std::string partition;            // --partition (empty: cluster default)
  std::string time;                 // --time (empty: partition default)
  bool trace = false;
  bool force = false;  // --force: the tasks replace another plan in out_dir
  // --summaries for the merge job ("auto", "always" or "never"; auto is the
  // merge's default and is not written).
  std::string summaries = "auto";
  // --run-timeout, --run-memory, --retry-failed: passed on to every task.
  IsolationOptions isolation;
};

// Checks the options (shards, max_parallel, jobs >= 1; shards at most the
// number of variants; partition and time one word, time in a Slurm format;
// absolute paths without whitespace, which #SBATCH lines cannot carry) and
// throws InputError naming the option.
void ValidateSlurmOptions(const SlurmScriptOptions& o);

// The number of array tasks for `o` (after ValidateSlurmOptions).
int SlurmShardCount(const SlurmScriptOptions& o);

// DIR/slurm/array.sbatch and DIR/slurm/merge.sbatch. Both validate first.
std::string SlurmArrayScript(const SlurmScriptOptions& o);
std::string SlurmMergeScript(const SlurmScriptOptions& o);

// The shell command that submits both scripts by hand, every path
// shell-quoted: jid=$(sbatch --parsable DIR/slurm/array.sbatch) && sbatch
// --dependency=afterok:$jid DIR/slurm/merge.sbatch
std::string SlurmSubmitCommand(const SlurmScriptOptions& o);

// The job id in the output of `sbatch --parsable` ("123" or "123;cluster");
// empty when there is none.
std::string ParseSbatchJobId(const std::string& output);

}  // namespace ortholab
