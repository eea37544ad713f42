#include "sweep/slurm.h"

#include <algorithm>
#include <cctype>
#include <sstream>

#include "core/error.h"

namespace ortholab {
namespace {

bool HasSpace(const std::string& s) {
  return std::any_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isspace(c) != 0 || std::iscntrl(c) != 0;
  });
}

// Slurm time formats: M, M:S, H:M:S, D-H, D-H:M, D-H:M:S, or
// UNLIMITED/INFINITE.
bool IsSlurmTime(const std::string& t) {
  if (t == "UNLIMITED" || t == "INFINITE" || t == "unlimited" ||
      t == "infinite")
    return true;
  std::string rest = t;
  size_t dash = t.find('-');
  if (dash != std::string::npos) {
    std::string days = t.substr(0, dash);
    if (days.empty() || !std::all_of(days.begin(), days.end(), ::isdigit))
      return false;
    rest = t.substr(dash + 1);
  }
  int fields = 0;
  std::stringstream ss(rest);
  for (std::string f; std::getline(ss, f, ':');) {
    if (f.empty() || !std::all_of(f.begin(), f.end(), ::isdigit)) return false;
    ++fields;
  }
  if (!rest.empty() && rest.back() == ':') return false;
  return fields >= 1 && fields <= 3;
}

void CheckPath(const std::string& path, const std::string& option,
               const std::string& what) {
  if (path.empty() || path[0] != '/')
    throw InputError(option, "", what + " must be an absolute path");
  if (HasSpace(path))
    throw InputError(option, "",
                     what + " '" + path +
                         "' contains whitespace, which #SBATCH lines and "
                         "Slurm's --output cannot carry");
}

// The #SBATCH lines shared by both scripts.
void CommonHeader(const SlurmScriptOptions& o, std::ostringstream* s) {
  if (!o.partition.empty()) *s << "#SBATCH --partition=" << o.partition << "\n";
  if (!o.time.empty()) *s << "#SBATCH --time=" << o.time << "\n";
}

}  // namespace

void ValidateSlurmOptions(const SlurmScriptOptions& o) {
  if (o.shards && *o.shards < 1)
    throw InputError("--shards", "",
                     "expected at least 1, got " + std::to_string(*o.shards));
  if (o.shards && *o.shards > o.variants)
    throw InputError("--shards", "",
                     std::to_string(*o.shards) + " shards for " +
                         std::to_string(o.variants) +
                         " variants (at most one shard per variant)");
  if (o.max_parallel && *o.max_parallel < 1)
    throw InputError(
        "--max-parallel", "",
        "expected at least 1, got " + std::to_string(*o.max_parallel));
  if (o.jobs && *o.jobs < 1)
    throw InputError("--jobs", "",
                     "with --slurm, expected at least 1 (CPUs per task), got " +
                         std::to_string(*o.jobs));
  if (o.variants < 1)
    throw InputError("--slurm", "", "the sweep has no variants");
  if (!o.partition.empty() && HasSpace(o.partition))
    throw InputError(
        "--partition", "",
        "expected one partition name (or a,b list), got '" + o.partition + "'");
  if (!o.time.empty() && !IsSlurmTime(o.time))
    throw InputError("--time", "",
                     "expected a Slurm time limit (MINUTES, H:MM:SS, "
                     "D-HH:MM:SS or UNLIMITED), got '" +
                         o.time + "'");
  CheckPath(o.binary, "--slurm", "the ortholab binary");
  CheckPath(o.experiment, "experiment", "the experiment");
  CheckPath(o.out_dir, "--out", "the output folder");
  for (const auto& p : o.plugins) CheckPath(p, "--plugin", "a plugin");
}

int SlurmShardCount(const SlurmScriptOptions& o) {
  if (o.shards) return *o.shards;
  return static_cast<int>(std::min<int64_t>(o.variants, kDefaultSlurmShards));
}

std::string SlurmArrayScript(const SlurmScriptOptions& o) {
  ValidateSlurmOptions(o);
  const int n = SlurmShardCount(o);
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# ortholab sweep as a Slurm job array: task K runs shard K/" << n
    << ".\n"
    << "# Resubmit failed tasks with: sbatch --array=<ids> " << o.out_dir
    << "/slurm/array.sbatch\n"
    << "#SBATCH --job-name=ortholab-sweep\n"
    << "#SBATCH --array=0-" << (n - 1);
  if (o.max_parallel) s << "%" << *o.max_parallel;
  s << "\n";
  CommonHeader(o, &s);
  if (o.jobs) s << "#SBATCH --cpus-per-task=" << *o.jobs << "\n";
  s << "#SBATCH --output=" << o.out_dir << "/slurm/array_%A_%a.out\n\n";
  s << "exec " << ShellQuote(o.binary) << " sweep " << ShellQuote(o.experiment);
  for (const auto& p : o.plugins) s << " --plugin " << ShellQuote(p);
  for (const auto& g : o.grid) s << " --grid " << ShellQuote(g);
  for (const auto& z : o.zip) s << " --zip " << ShellQuote(z);
  for (const auto& v : o.sets) s << " --set " << ShellQuote(v);
  // Each task its own folder: a results store has one writer.
  s << " --out " << ShellQuote(o.out_dir) << "/shards/${SLURM_ARRAY_TASK_ID}"
    << " --shard ${SLURM_ARRAY_TASK_ID}/" << n
    << " --jobs ${SLURM_CPUS_PER_TASK:-1}";
  if (o.trace) s << " --trace";
  if (o.force) s << " --force";
  if (o.isolation.run_timeout_s)
    s << " --run-timeout "
      << FormatNumber(*o.isolation.run_timeout_s, kShortestDigits);
  if (o.isolation.run_memory_MB > 0)
    s << " --run-memory "
      << FormatNumber(o.isolation.run_memory_MB, kShortestDigits);
  if (o.isolation.retry_failed) s << " --retry-failed";
  s << " --quiet\n";
  return s.str();
}

std::string SlurmMergeScript(const SlurmScriptOptions& o) {
  ValidateSlurmOptions(o);
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# Merges the shards of " << o.out_dir
    << " (shards/K) into its store and summary.json/summary.csv.\n"
    << "#SBATCH --job-name=ortholab-merge\n";
  CommonHeader(o, &s);
  s << "#SBATCH --output=" << o.out_dir << "/slurm/merge_%j.out\n\n"
    << "exec " << ShellQuote(o.binary) << " merge " << ShellQuote(o.out_dir)
    << "/shards/* --out " << ShellQuote(o.out_dir);
  if (o.summaries != "auto") s << " --summaries " << o.summaries;
  s << "\n";
  return s.str();
}

std::string SlurmSubmitCommand(const SlurmScriptOptions& o) {
  const std::string dir = o.out_dir + "/slurm";
  return "jid=$(sbatch --parsable " + ShellQuote(dir + "/array.sbatch") +
         ") && sbatch --dependency=afterok:$jid " +
         ShellQuote(dir + "/merge.sbatch");
}

std::string ParseSbatchJobId(const std::string& output) {
  std::stringstream ss(output);
  std::string line, last;
  while (std::getline(ss, line)) {
    if (!line.empty() && std::isdigit(static_cast<unsigned char>(line[0])))
      last = line;
  }
  size_t end = 0;
  while (end < last.size() &&
         std::isdigit(static_cast<unsigned char>(last[end])))
    ++end;
  return last.substr(0, end);
}

}  // namespace ortholab
