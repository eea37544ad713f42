// Worker processes that run one job at a time each, isolated from the
// process that hands them out: a segfault, abort(), exit(), any thrown type,
// an endless loop or unbounded memory in a job costs only that job. The pool
// is started once per command and reused (a worker is forked when first
// needed and keeps its state, e.g. a ModelCache, across jobs); a worker that
// dies is replaced by the next Submit. Workers are forked from the caller's
// thread, so they inherit the process as it is then (plugins loaded, the
// plan parsed); the process should run no other thread at that moment.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/json_reader.h"

namespace ortholab {

// What a failed job gets as its status (experiment/runner.h RunStatus).
inline constexpr const char* kWorkerCrashed = "crashed";
inline constexpr const char* kWorkerTimeout = "timeout";
inline constexpr const char* kWorkerOutOfMemory = "out_of_memory";
inline constexpr const char* kWorkerError = "error";

// How often a busy worker's resident memory is read when there is a limit.
inline constexpr int kMemoryPollMs = 10;

// The job a worker runs: a task document in, a reply document out. What it
// throws is the reply's failure: std::bad_alloc out_of_memory, InputError
// kept whole (WorkerReply::input_error), another std::exception `error`
// with its text, anything else `error` "threw a non-standard exception".
using WorkerJob = std::function<Json(const Json& task)>;

struct WorkerReply {
  int64_t tag = 0;  // the Submit's
  pid_t pid = -1;   // the worker that ran it
  // Empty: the job returned `result`. Else crashed, timeout, out_of_memory
  // or error, with `message` one bounded line ("killed by signal SIGSEGV
  // (Segmentation fault)", "exited with status 0 during the run", ...).
  std::string status;
  std::string message;
  Json result;
  // The InputError the job threw: file, path and message (status "error").
  std::optional<Json> input_error;
  // The job threw a WriteError (core/files.h): status "error", and the
  // caller stops rather than record it as the run's result.
  bool write_error = false;
  bool failed() const { return !status.empty(); }
};

class WorkerPool {
 public:
  // Up to `workers` (>= 1) processes running `job`. `memory_MB` > 0: a
  // worker whose resident memory (/proc/PID/statm) goes over it is killed
  // and its job is out_of_memory (polled every kMemoryPollMs while waiting).
  WorkerPool(int workers, WorkerJob job, double memory_MB);
  ~WorkerPool();  // kills the busy workers, ends the idle ones, reaps all
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  bool HasIdle() const { return busy_ < static_cast<int>(workers_.size()); }
  int busy() const { return busy_; }
  // Hands `task` to an idle worker (forking one if needed). `timeout_s` > 0:
  // wall-clock seconds after which the worker is killed (status timeout).
  // Throws std::runtime_error when no worker can be started.
  void Submit(const Json& task, int64_t tag, double timeout_s);
  // The next job to finish (blocks); needs busy() > 0.
  WorkerReply Wait();
  // Submit and Wait for one job, on a pool with nothing else in flight.
  WorkerReply Run(const Json& task, double timeout_s);
  // The workers alive now.
  std::vector<pid_t> pids() const;
  // Closes `fd` in every worker forked from now on (a lock only the parent
  // may hold).
  void CloseInWorkers(int fd) { close_in_workers_.push_back(fd); }

 private:
  using Clock = std::chrono::steady_clock;
  struct Worker {
    pid_t pid = -1;
    int fd = -1;  // our end of the worker's socket
    bool busy = false;
    int64_t tag = 0;
    double timeout_s = 0;
    Clock::time_point deadline;  // timeout; Clock::time_point::max(): none
    std::string inbox;           // the reply read so far
    // The parent's resident memory when this worker was forked: the pages
    // it inherited, which are not its job's.
    double inherited_MB = 0;
  };
  void Spawn(Worker* w);
  // Kills (when `kill`; else after 2 s) and reaps `w`; returns how it
  // ended, as a crashed message.
  std::string Reap(Worker* w, bool kill);
  WorkerReply Finish(Worker* w, WorkerReply reply);
  std::optional<WorkerReply> ReadReply(Worker* w);

  WorkerJob job_;
  double memory_MB_;
  std::vector<Worker> workers_;
  std::vector<int> close_in_workers_;
  int busy_ = 0;
};

// The wall-clock limit of a run of `resolved` (a resolved spec): `flag_s`
// when given (--run-timeout), else 600 s plus 100 s per simulated second, so
// only a run slower than 1/100 of real time (or an endless loop) is ended.
double RunTimeout_s(const std::optional<double>& flag_s, const Json& resolved);

}  // namespace ortholab
