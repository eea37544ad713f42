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
// 10 N variants (peak resident memory of each child, from wait4); the
// --jobs 2 sweep's scale figures (variants/s, CPU per variant beyond the
// simulation, filesystem entries and bytes of its output, peak memory of
// the parent and of its workers); with --shard-start, one 10-variant shard
// of a 10^6-variant plan (its start is writing and checking the plan).
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "core/process.h"
#include "core/text.h"
#include "report/results_store.h"

namespace ortholab {
namespace {

struct ChildRun {
  double wall_s = 0.0;
  long max_rss_kb = 0;    // the child's or a reaped descendant's (wait4)
  long minor_faults = 0;  // page faults served without I/O (wait4)
  double cpu_s = 0.0;     // user + system, with its reaped descendants
  // Peak resident memory (VmHWM, sampled every 20 ms while it runs) of the
  // child itself and of its largest child process (a sweep's workers).
  long parent_hwm_kb = 0, workers_hwm_kb = 0;
  std::string out;  // its stdout, when captured
};

// VmHWM of process `pid` in kB (0 when it is gone).
long HighWaterKb(const std::string& pid) {
  std::ifstream in("/proc/" + pid + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmHWM:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return 0;
}

// How often a running child's peak memory is sampled.
constexpr int kHighWaterSampleMs = 20;

// Samples the peak memory of `pid` and of its children into *r.
void SampleHighWater(pid_t pid, ChildRun* r) {
  const std::string me = std::to_string(pid);
  r->parent_hwm_kb = std::max(r->parent_hwm_kb, HighWaterKb(me));
  std::ifstream children("/proc/" + me + "/task/" + me + "/children");
  for (std::string child; children >> child;)
    r->workers_hwm_kb = std::max(r->workers_hwm_kb, HighWaterKb(child));
}

// Waits for child `pid`, started at t0: its wall time, peak resident
// memory and minor page faults (wait4), with `sample_memory` sampling the
// peak memory of it and its children while it runs. Throws
// std::runtime_error naming `what` unless it exited 0.
ChildRun Reap(pid_t pid, std::chrono::steady_clock::time_point t0,
              const std::string& what, bool sample_memory = true) {
  int status = 0;
  struct rusage usage {};
  pid_t got;
  ChildRun sampled;
  // Woken by the child's end, not by the next sample: its wall time holds
  // no sampling period. Without sampling, one blocking wait: the timed
  // child has the CPU to itself.
  ExitWatch watch(pid);
  while ((got = wait4(pid, &status, sample_memory ? WNOHANG : 0, &usage)) ==
             0 ||
         (got < 0 && errno == EINTR)) {
    SampleHighWater(pid, &sampled);
    watch.Wait(kHighWaterSampleMs);
  }
  if (got != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error(
        "benchmark child failed: " + what +
        (WIFEXITED(status) ? " exited " + std::to_string(WEXITSTATUS(status))
                           : std::string(" was killed")));
  }
  ChildRun r = sampled;
  r.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  r.max_rss_kb = usage.ru_maxrss;
  r.minor_faults = usage.ru_minflt;
  r.cpu_s = usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
            1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
  return r;
}

// Starts `program` (a path, or a name looked up on PATH) with `args`; its
// stdout into `fds[1]` when `fds` is given (fds[0] closed in the child).
pid_t StartChild(const std::string& program,
                 const std::vector<std::string>& args, int* fds = nullptr) {
  std::vector<std::string> copy = args;
  copy.insert(copy.begin(), program);
  std::vector<char*> argv;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::fflush(nullptr);
  pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    if (fds != nullptr) {
      dup2(fds[1], STDOUT_FILENO);
      close(fds[0]);
      close(fds[1]);
    }
    execvp(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

// Runs `program` with `args` to its end; wall time from fork to reaping,
// peak resident memory from wait4 (and sampled, with `sample_memory`).
// Throws std::runtime_error when it cannot start or does not exit 0.
ChildRun RunChild(const std::string& program,
                  const std::vector<std::string>& args, bool capture = false,
                  bool sample_memory = true) {
  int fds[2] = {-1, -1};
  if (capture && pipe(fds) != 0) throw std::runtime_error("pipe failed");
  auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = StartChild(program, args, capture ? fds : nullptr);
  std::string out;
  if (capture) {
    close(fds[1]);
    char buf[4096];
    for (ssize_t n; (n = read(fds[0], buf, sizeof(buf))) != 0;) {
      if (n > 0) out.append(buf, static_cast<size_t>(n));
      if (n < 0 && errno != EINTR) break;
    }
    close(fds[0]);
  }
  ChildRun r = Reap(pid, t0, ShellQuote(program), sample_memory);
  r.out = std::move(out);
  return r;
}

// What `find DIR | wc -l` and `du -sb DIR` report: entries (DIR too) and
// bytes (regular files and folders, by their apparent size).
void DiskUsage(const std::filesystem::path& dir, long* entries, long* bytes) {
  *entries = 0;
  *bytes = 0;
  auto add = [&](const std::filesystem::path& p) {
    struct stat st {};
    if (lstat(p.c_str(), &st) != 0) return;
    ++*entries;
    *bytes += static_cast<long>(st.st_size);
  };
  add(dir);
  std::error_code ec;
  for (std::filesystem::recursive_directory_iterator it(dir, ec), end;
       !ec && it != end; it.increment(ec))
    add(it->path());
}

// CPU seconds (user + system) of this process so far.
double ProcessCpuSeconds() {
  struct timespec t {};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

// The simulation alone: CPU seconds per run of the experiment in this
// process (model loaded once, no trace kept), the mean of runs filling
// ~0.3 s of CPU; CPU, not wall, so a loaded machine does not inflate it.
double SimulationSecondsPerRun(const std::string& experiment,
                               double duration_s) {
  ExperimentSpec spec = LoadExperiment(experiment);
  if (duration_s > 0) spec.duration_s = duration_s;
  ModelPtr model = LoadExperimentModel(spec);
  // On one kept plant, as a sweep's worker runs its variants.
  PlantCache plants;
  RunLoopOptions options;
  options.keep_trace = false;
  options.plants = &plants;
  RunExperiment(spec, model.get(), options);  // warm
  const double t0_s = ProcessCpuSeconds();
  double elapsed_s = 0.0;
  int runs = 0;
  while (runs < 3 || (elapsed_s < 0.3 && runs < 100'000)) {
    RunExperiment(spec, model.get(), options);
    ++runs;
    elapsed_s = ProcessCpuSeconds() - t0_s;
  }
  return elapsed_s / runs;
}

// The scale figures of one --jobs 2 sweep of `variants` into `out`, keys
// prefixed with `prefix`.
void ScaleFigures(const ChildRun& run, int variants, double simulation_s,
                  const std::filesystem::path& out, const std::string& prefix,
                  Json* j) {
  long entries = 0, bytes = 0;
  DiskUsage(out, &entries, &bytes);
  (*j)[prefix + "variants_per_s"] = variants / run.wall_s;
  (*j)[prefix + "cpu_s"] = run.cpu_s;
  (*j)[prefix + "overhead_ms_per_variant"] =
      1e3 * (run.cpu_s / variants - simulation_s);
  (*j)[prefix + "fs_entries"] = entries;
  (*j)[prefix + "disk_bytes"] = bytes;
  (*j)[prefix + "parent_max_rss_kb"] = run.parent_hwm_kb;
  (*j)[prefix + "workers_max_rss_kb"] = run.workers_hwm_kb;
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
  if (o.repeats < 1)
    throw InputError("--repeats", "", "expected an integer >= 1");
  if (o.duration_s < 0)
    throw InputError("--duration", "", "expected a number >= 0");
  if (o.shard_start && o.shard_axis.find('=') == std::string::npos)
    throw InputError("--shard-axis", "",
                     "expected PATH=LO:HI, got '" + o.shard_axis + "'");
  if (o.shard_start && o.shard_axis.substr(0, o.shard_axis.find('=')) ==
                           o.axis.substr(0, o.axis.find('=')))
    throw InputError(
        "--shard-axis", "",
        "expected another path than --axis's, got '" + o.shard_axis + "'");
  const std::string duration =
      o.duration_s > 0
          ? "duration=" + FormatNumber(o.duration_s, kShortestDigits)
          : "";
  // A sweep of the experiment over `grids` into tmp/NAME, --jobs `jobs`,
  // with `extra` options.
  auto sweep_args = [&](const std::vector<std::string>& grids, int jobs,
                        const std::vector<std::string>& extra,
                        const std::string& name) {
    std::vector<std::string> args = {"sweep", o.experiment};
    for (const std::string& g : grids) args.insert(args.end(), {"--grid", g});
    args.insert(args.end(), {"--jobs", std::to_string(jobs), "--quiet", "--out",
                             (tmp / name).string()});
    args.insert(args.end(), extra.begin(), extra.end());
    if (!duration.empty()) args.insert(args.end(), {"--set", duration});
    return args;
  };
  auto sweep_over = [&](const std::string& binary,
                        const std::vector<std::string>& grids, int jobs,
                        const std::vector<std::string>& extra,
                        const std::string& name) {
    fs::remove_all(tmp / name);  // each repetition runs every variant
    return RunChild(binary, sweep_args(grids, jobs, extra, name));
  };
  auto sweep = [&](const std::string& binary, int jobs, int variants,
                   const std::string& name) {
    return sweep_over(binary, {o.axis + ":" + std::to_string(variants)}, jobs,
                      {}, name);
  };
  // Alternated, the best of each kept: a slow moment of the machine does
  // not count against one of them alone.
  ChildRun one, two, base;
  for (int r = 0; r < o.repeats; ++r) {
    auto best = [&](ChildRun* into, const ChildRun& run) {
      if (r == 0 || run.wall_s < into->wall_s) *into = run;
    };
    best(&one, sweep("/proc/self/exe", 1, o.variants, "j1"));
    best(&two, sweep("/proc/self/exe", 2, o.variants, "j2"));
    if (!o.baseline.empty())
      best(&base, sweep(o.baseline, 2, o.variants, "base"));
  }
  Json j = {{"experiment", o.experiment},
            {"axis", o.axis},
            {"variants", o.variants},
            {"repeats", o.repeats},
            {"jobs1_wall_s", one.wall_s},
            {"jobs2_wall_s", two.wall_s},
            {"speedup_2_vs_1", one.wall_s / two.wall_s},
            {"jobs1_max_rss_kb", one.max_rss_kb},
            {"jobs2_max_rss_kb", two.max_rss_kb},
            {"versions", VersionsJson()}};
  if (!duration.empty()) j["duration_s"] = o.duration_s;
  // Scale: throughput, the CPU per variant beyond its simulation, what the
  // output costs on disk and the memory of the parent and its workers.
  const double simulation_s =
      SimulationSecondsPerRun(o.experiment, o.duration_s);
  j["simulation_ms_per_variant"] = 1e3 * simulation_s;
  ScaleFigures(two, o.variants, simulation_s, tmp / "j2", "jobs2_", &j);
  if (!o.baseline.empty()) {
    // Isolation's cost: --jobs 2 against the baseline binary's --jobs 2.
    j["baseline"] = o.baseline;
    j["baseline_jobs2_wall_s"] = base.wall_s;
    j["jobs2_vs_baseline"] = two.wall_s / base.wall_s;
    ScaleFigures(base, o.variants, simulation_s, tmp / "base",
                 "baseline_jobs2_", &j);
  }
  if (o.shard_start) {
    // One 10-variant shard of a 10^6-variant plan: its start is the plan.
    auto shard = [&](const std::string& binary, const std::string& name) {
      return sweep_over(binary, {o.axis + ":1000", o.shard_axis + ":1000"}, 2,
                        {"--shard", "0/100000"}, name);
    };
    const ChildRun mine = shard("/proc/self/exe", "shard");
    j["shard_plan_variants"] = 1'000'000;
    j["shard_variants"] = 10;
    j["shard_wall_s"] = mine.wall_s;
    j["shard_parent_max_rss_kb"] = mine.parent_hwm_kb;
    j["shard_max_rss_kb"] = mine.max_rss_kb;
    if (!o.baseline.empty()) {
      const ChildRun theirs = shard(o.baseline, "shard_base");
      j["baseline_shard_wall_s"] = theirs.wall_s;
      j["baseline_shard_parent_max_rss_kb"] = theirs.parent_hwm_kb;
      j["baseline_shard_max_rss_kb"] = theirs.max_rss_kb;
    }
  }
  if (o.kill_s > 0) {
    // kill -9 of a --jobs 2 sweep's parent at a random moment, then its
    // resume: its summaries must be those of the sweep never interrupted.
    const std::vector<std::string> args = sweep_args(
        {o.axis + ":" + std::to_string(o.variants)}, 2, {}, "killed");
    fs::remove_all(tmp / "killed");
    std::random_device seed;
    const double at_s =
        o.kill_s *
        (1.0 + 0.5 * std::uniform_real_distribution<double>(0, 1)(seed));
    const auto t0 = std::chrono::steady_clock::now();
    const pid_t pid = StartChild("/proc/self/exe", args);
    int status = 0;
    bool ended = false;  // before the kill
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
               .count() < at_s) {
      if (waitpid(pid, &status, WNOHANG) == pid) {
        ended = true;
        break;
      }
      usleep(10'000);
    }
    if (!ended) {
      ::kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
    }
    j["kill_after_s"] = at_s;
    j["kill_ended_before"] = ended;
    j["kill_rows_committed"] =
        ResultsStore::OpenReadOnly((tmp / "killed").string()).Count();
    const ChildRun resumed = RunChild("/proc/self/exe", args);
    j["kill_resume_wall_s"] = resumed.wall_s;
    j["kill_resume_cpu_s"] = resumed.cpu_s;
    auto bytes = [](const fs::path& p) {
      std::ifstream in(p, std::ios::binary);
      std::ostringstream all;
      all << in.rdbuf();
      return all.str();
    };
    bool same = true;
    for (const char* f : {"summary.csv", "summary.json"})
      same = same && bytes(tmp / "killed" / f) == bytes(tmp / "j2" / f) &&
             !bytes(tmp / "j2" / f).empty();
    j["kill_summaries_identical"] = same;
  }
  if (o.memory_factor > 1) {
    const int big = o.variants * o.memory_factor;
    ChildRun large = sweep("/proc/self/exe", 2, big, "big");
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

// `ortholab bench run`: whole processes on the same MJCF and step count:
// mujoco-testspeed (the engine alone; its own steps/s, which leaves out its
// model load) and `ortholab run` without and with --trace (wall clock of
// the whole process), with peak resident memory from wait4.
namespace ortholab {
namespace {

// The figure mujoco-testspeed prints as "Steps per second : N"; 0 if none.
double TestspeedStepsPerS(const std::string& out) {
  const std::string key = "Steps per second";
  const size_t at = out.find(key);
  if (at == std::string::npos) return 0.0;
  const size_t colon = out.find(':', at);
  if (colon == std::string::npos) return 0.0;
  return std::strtod(out.c_str() + colon + 1, nullptr);
}

// A bare mj_step loop of `steps` on `mjcf` in a forked child: its steps/s
// (timed around the loop only, as testspeed's), wall time and peak memory.
ChildRun BareLoopChild(const std::string& mjcf, long steps,
                       double* steps_per_s) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
  std::fflush(nullptr);
  auto t0 = std::chrono::steady_clock::now();
  pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    close(fds[0]);
    double rate = 0.0;
    char err[1000] = "";
    mjModel* m = mj_loadXML(mjcf.c_str(), nullptr, err, sizeof(err));
    if (m != nullptr) {
      mjData* d = mj_makeData(m);
      auto s0 = std::chrono::steady_clock::now();
      for (long k = 0; k < steps; ++k) mj_step(m, d);
      rate = steps / std::chrono::duration<double>(
                         std::chrono::steady_clock::now() - s0)
                         .count();
    }
    ssize_t ignored = write(fds[1], &rate, sizeof(rate));
    (void)ignored;
    _exit(m != nullptr ? 0 : 1);
  }
  close(fds[1]);
  double rate = 0.0;
  const ssize_t n = read(fds[0], &rate, sizeof(rate));
  close(fds[0]);
  ChildRun r = Reap(pid, t0, "the bare mj_step loop on " + mjcf, false);
  if (n != sizeof(rate)) throw std::runtime_error("no rate from " + mjcf);
  *steps_per_s = rate;
  return r;
}

}  // namespace

int CommandBenchRun(const BenchRunOptions& o) {
  if (o.repeats < 1)
    throw InputError("--repeats", "", "expected an integer >= 1");
  if (!(o.duration_s > 0))
    throw InputError("--duration", "", "expected a number > 0");
  if (o.memory_factor < 1)
    throw InputError("--memory-factor", "", "expected an integer >= 1");
  namespace fs = std::filesystem;
  // Bad input fails here, not in a child.
  ExperimentSpec spec = LoadExperiment(o.experiment);
  spec.duration_s = o.duration_s;
  ModelPtr model = LoadExperimentModel(spec);
  const double dt_s = spec.timestep_s ? *spec.timestep_s : model->opt.timestep;
  if (spec.timestep_s && *spec.timestep_s != model->opt.timestep) {
    throw InputError(spec.file, "timestep",
                     "bench run compares with the MJCF's own timestep; this "
                     "spec overrides it");
  }
  const long steps = ScheduleRun(spec, dt_s).n_steps;

  const bool testspeed = ProgramOnPath("mujoco-testspeed");
  fs::path tmp = fs::temp_directory_path() /
                 ("ortholab_bench_run_" + std::to_string(getpid()));
  fs::remove_all(tmp);
  auto run = [&](bool trace, double duration_s, const std::string& name) {
    std::ostringstream d;
    d.precision(17);
    d << duration_s;
    std::vector<std::string> args = {
        "run",   o.experiment,          "--set",  "duration=" + d.str(),
        "--out", (tmp / name).string(), "--quiet"};
    if (trace) args.push_back("--trace");
    // Peak memory from wait4: no sampling beside the timed run.
    return RunChild("/proc/self/exe", args, false, false);
  };
  // Best of the repeats for each, taken in turn so load hits them alike.
  ChildRun base, plain, traced;
  double base_rate = 0.0;
  base.wall_s = plain.wall_s = traced.wall_s = 1e300;
  for (int r = 0; r < o.repeats; ++r) {
    double rate = 0.0;
    ChildRun b;
    if (testspeed) {
      b = RunChild("mujoco-testspeed",
                   {spec.model_path, std::to_string(steps), "1"}, true, false);
      rate = TestspeedStepsPerS(b.out);
      if (!(rate > 0))
        throw std::runtime_error(
            "no \"Steps per second\" in "
            "mujoco-testspeed's output");
    } else {
      b = BareLoopChild(spec.model_path, steps, &rate);
    }
    base_rate = std::max(base_rate, rate);
    if (b.wall_s < base.wall_s) base = b;
    ChildRun p = run(false, o.duration_s, "plain");
    if (p.wall_s < plain.wall_s) plain = p;
    ChildRun t = run(true, o.duration_s, "trace");
    if (t.wall_s < traced.wall_s) traced = t;
  }
  const double plain_rate = steps / plain.wall_s;
  const double trace_rate = steps / traced.wall_s;
  Json j = {{"experiment", spec.name},
            {"mjcf", spec.model_path},
            {"steps", steps},
            {"duration_s", o.duration_s},
            {"repeats", o.repeats},
            {"baseline", testspeed ? "mujoco-testspeed MJCF STEPS 1 (its own "
                                     "steps/s, model load excluded)"
                                   : "bare mj_step loop in a child process "
                                     "(mujoco-testspeed is not on PATH)"},
            {"baseline_steps_per_s", base_rate},
            {"baseline_wall_s", base.wall_s},
            {"baseline_max_rss_kb", base.max_rss_kb},
            {"baseline_minor_faults", base.minor_faults},
            {"run_wall_s", plain.wall_s},
            {"run_steps_per_s", plain_rate},
            {"run_ratio", plain_rate / base_rate},
            {"run_max_rss_kb", plain.max_rss_kb},
            {"run_minor_faults", plain.minor_faults},
            {"trace_wall_s", traced.wall_s},
            {"trace_steps_per_s", trace_rate},
            {"trace_ratio", trace_rate / base_rate},
            {"trace_max_rss_kb", traced.max_rss_kb},
            {"trace_minor_faults", traced.minor_faults},
            {"versions", VersionsJson()}};
  if (o.memory_factor > 1) {
    // Peak memory of a run memory_factor times longer (no trace).
    ChildRun large = run(false, o.duration_s * o.memory_factor, "large");
    j["large_duration_s"] = o.duration_s * o.memory_factor;
    j["large_run_max_rss_kb"] = large.max_rss_kb;
    j["large_run_minor_faults"] = large.minor_faults;
    j["rss_large_vs_run"] = static_cast<double>(large.max_rss_kb) /
                            static_cast<double>(plain.max_rss_kb);
  }
  fs::remove_all(tmp);
  std::printf("%s", DumpJson(j).c_str());
  return kExitOk;
}

}  // namespace ortholab
