// `ortholab bench loop`: the run loop (controller, logging, health checks)
// against a bare mj_step loop on the same model and number of steps, run as
// `run` runs it (no trace kept in memory), with the peak resident memory.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "app/commands.h"
#include "core/error.h"
#include "core/files.h"
#include "experiment/runner.h"
#include "report/result.h"

namespace ortholab {
namespace {

// Peak resident memory of this process so far, in KiB.
long MaxRssKb() {
  struct rusage usage {};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

}  // namespace

int CommandBenchLoop(const BenchOptions& o) {
  if (o.repeats < 1)
    throw InputError("--repeats", "", "expected an integer >= 1");
  if (!(o.duration_s > 0))
    throw InputError("--duration", "", "expected a number > 0");
  ExperimentSpec spec = LoadExperiment(o.experiment);
  spec.duration_s = o.duration_s;
  ModelPtr model = LoadExperimentModel(spec);

  const double dt_s = spec.timestep_s ? *spec.timestep_s : model->opt.timestep;
  double best_loop_s = 1e300, best_bare_s = 1e300;
  long steps = 0;
  RunLoopOptions options;
  options.keep_trace = false;
  for (int r = 0; r < o.repeats; ++r) {
    RunOutput out = RunExperiment(spec, model.get(), options);
    if (out.status != RunStatus::kOk) {
      throw InputError(spec.file, "",
                       std::string("benchmark run ended ") +
                           RunStatusName(out.status) + ": " + out.message);
    }
    steps = out.steps;
    best_loop_s = std::min(best_loop_s, out.wall_time_s);

    // The bare loop gets the same model copy, timestep and step count.
    Plant bare(model.get());
    if (spec.timestep_s) bare.model()->opt.timestep = *spec.timestep_s;
    auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < steps; ++k) mj_step(bare.model(), bare.data());
    best_bare_s = std::min(
        best_bare_s,
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count());
  }
  Json j = {{"experiment", spec.name},
            {"steps", steps},
            {"repeats", o.repeats},
            {"timestep_s", dt_s},
            {"bare_steps_per_s", steps / best_bare_s},
            {"loop_steps_per_s", steps / best_loop_s},
            {"ratio", best_bare_s / best_loop_s},
            {"loop_realtime_factor", steps * dt_s / best_loop_s},
            {"max_rss_kb", MaxRssKb()},
            {"versions", VersionsJson()}};
  std::printf("%s", DumpJson(j).c_str());
  return kExitOk;
}

}  // namespace ortholab

// `ortholab bench sweep`: a sweep of N variants run by child processes of
// this binary with --jobs 1 and --jobs 2 (wall-time ratio), and with N and
// 10 N variants (peak resident memory of each child, from wait4).
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

namespace ortholab {
namespace {

struct ChildRun {
  double wall_s = 0.0;
  long max_rss_kb = 0;
};

ChildRun RunChild(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  std::string self = "/proc/self/exe";
  argv.push_back(self.data());
  std::vector<std::string> copy = args;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  auto t0 = std::chrono::steady_clock::now();
  pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  struct rusage usage {};
  if (wait4(pid, &status, 0, &usage) != pid || !WIFEXITED(status) ||
      WEXITSTATUS(status) != 0) {
    throw std::runtime_error("benchmark sweep child failed");
  }
  ChildRun r;
  r.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  r.max_rss_kb = usage.ru_maxrss;
  return r;
}

}  // namespace

int CommandBenchSweep(const BenchSweepOptions& o) {
  if (o.variants < 2)
    throw InputError("--variants", "", "expected an integer >= 2");
  namespace fs = std::filesystem;
  if (o.axis.find('=') == std::string::npos)
    throw InputError("--axis", "", "expected PATH=LO:HI, got '" + o.axis + "'");
  LoadExperiment(o.experiment);  // bad input fails here, not in a child
  fs::path tmp = fs::temp_directory_path() /
                 ("ortholab_bench_sweep_" + std::to_string(getpid()));
  fs::remove_all(tmp);
  auto sweep = [&](int jobs, int variants, const std::string& name) {
    return RunChild({"sweep", o.experiment, "--grid",
                     o.axis + ":" + std::to_string(variants), "--jobs",
                     std::to_string(jobs), "--quiet", "--out",
                     (tmp / name).string()});
  };
  ChildRun one = sweep(1, o.variants, "j1");
  ChildRun two = sweep(2, o.variants, "j2");
  Json j = {{"experiment", o.experiment},
            {"axis", o.axis},
            {"variants", o.variants},
            {"jobs1_wall_s", one.wall_s},
            {"jobs2_wall_s", two.wall_s},
            {"speedup_2_vs_1", one.wall_s / two.wall_s},
            {"jobs1_max_rss_kb", one.max_rss_kb},
            {"jobs2_max_rss_kb", two.max_rss_kb},
            {"versions", VersionsJson()}};
  if (o.memory_factor > 1) {
    const int big = o.variants * o.memory_factor;
    ChildRun large = sweep(2, big, "big");
    j["large_variants"] = big;
    j["large_jobs2_wall_s"] = large.wall_s;
    j["large_jobs2_max_rss_kb"] = large.max_rss_kb;
    j["rss_large_vs_small"] = static_cast<double>(large.max_rss_kb) /
                              static_cast<double>(two.max_rss_kb);
  }
  fs::remove_all(tmp);
  std::printf("%s", DumpJson(j).c_str());
  return kExitOk;
}

}  // namespace ortholab
