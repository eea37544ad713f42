// Worker processes that run one job at a time each, isolated from the
// process that hands them out: a segfault, abort(), exit(), any thrown type,
// an endless loop or unbounded memory in a job costs only that job. A worker
// may be handed a batch of jobs in one message (SubmitBatch): it runs them in
// order and replies to each as it finishes, so a job that kills its worker
// costs that job alone, and the batch's jobs after it run again on another
// worker (their replies come from there). The pool
// is started once per command and reused (a worker is forked when first
// needed and keeps its state, e.g. a ModelCache, across jobs); a worker that
// dies is replaced by the next Submit. Workers are forked from the caller's
// thread, so they inherit the process as it is then (plugins loaded, the
// plan parsed); the process should run no other thread at that moment.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <deque>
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

// One job of a batch: its task, the caller's tag, and its wall-clock limit
// (> 0; counted from when the worker starts it).
struct WorkerTask {
  Json task;
  int64_t tag = 0;
  double timeout_s = 0;
};

struct WorkerReply {
  int64_t tag = 0;  // the Submit's
  pid_t pid = -1;   // the worker that ran it
  // Wall-clock seconds from the job's start (its predecessor's reply, or
  // its Submit) to its reply, as the parent saw them.
  double elapsed_s = 0;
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

  // A worker holds no job, and no job waits to run again.
  bool HasIdle() const { return HasRoom(1); }
  // A worker holds fewer than `depth` jobs, and no job waits to run again:
  // a batch handed to it now waits in its socket while it finishes those.
  bool HasRoom(size_t depth) const;
  // Jobs handed out and not replied to yet (also those to run again).
  int busy() const { return busy_; }
  // Hands `task` to an idle worker (forking one if needed). `timeout_s` > 0:
  // wall-clock seconds after which the worker is killed (status timeout).
  // Throws std::runtime_error when no worker can be started.
  void Submit(const Json& task, int64_t tag, double timeout_s);
  // Hands the jobs, in order, in one message to the worker that holds the
  // fewest (HasRoom first); each gets its own reply from Wait. When the
  // worker dies (or is killed, or retires) on one of them, that one gets
  // the failed reply and the ones after it are handed to the next worker
  // free, in order.
  void SubmitBatch(std::vector<WorkerTask> tasks);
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
    // The jobs handed to it, in the order it runs them: the first runs now.
    std::deque<WorkerTask> queue;
    Clock::time_point started;   // when the first job started
    Clock::time_point deadline;  // its timeout; Clock::time_point::max(): none
    std::string inbox;           // what it sent: taken up to inbox_pos
    size_t inbox_pos = 0;
    bool eof = false;  // its socket reached end of file
    bool busy() const { return !queue.empty(); }
    // The parent's resident memory when this worker was forked: the pages
    // it inherited, which are not its job's.
    double inherited_MB = 0;
  };
  void Spawn(Worker* w);
  // Kills (when `kill`; else after 2 s) and reaps `w`; returns how it
  // ended, as a crashed message. The jobs it held after the first go to
  // retry_.
  std::string Reap(Worker* w, bool kill);
  // `w`'s first job done with `reply`; the next one starts.
  WorkerReply Finish(Worker* w, WorkerReply reply);
  // The reply at the start of w->inbox, when it is whole.
  std::optional<WorkerReply> TakeReply(Worker* w);
  void Send(Worker* w, std::vector<WorkerTask> tasks);
  void StartFront(Worker* w, Clock::time_point now);
  // A busy worker over its first job's timeout or (every kMemoryPollMs) the
  // memory limit: killed, and that job's failed reply.
  std::optional<WorkerReply> CheckLimits();

  WorkerJob job_;
  double memory_MB_;
  std::vector<Worker> workers_;
  std::vector<int> close_in_workers_;
  std::vector<WorkerTask> retry_;  // jobs of a dead worker, to run again
  int busy_ = 0;
  Clock::time_point next_memory_check_;
};

// The wall-clock limit of a run of `resolved` (a resolved spec): `flag_s`
// when given (--run-timeout), else 600 s plus 100 s per simulated second, so
// only a run slower than 1/100 of real time (or an endless loop) is ended.
double RunTimeout_s(const std::optional<double>& flag_s, const Json& resolved);

}  // namespace ortholab
