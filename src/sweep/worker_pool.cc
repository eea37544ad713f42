#include "sweep/worker_pool.h"

#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <new>
#include <stdexcept>

#include "core/error.h"
#include "core/files.h"
#include "core/process.h"
#include "core/text.h"

namespace ortholab {
namespace {

// A failure message: one line, at most this long.
constexpr size_t kMaxMessageBytes = 512;

std::string OneLine(const std::string& s) {
  return ShortForMessage(s, kMaxMessageBytes);
}

// Messages on a worker's socket: 8 bytes of length (little-endian), then a
// CBOR document (RFC 8949, nlohmann's: strings are length-prefixed bytes,
// so a result's text crosses without being escaped and scanned again),
// written with one send.
bool WriteAll(int fd, const char* p, size_t n) {
  while (n > 0) {
    const ssize_t k = ::send(fd, p, n, MSG_NOSIGNAL);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    p += k;
    n -= static_cast<size_t>(k);
  }
  return true;
}

std::vector<uint8_t> Encode(const Json& doc) {
  std::vector<uint8_t> out(8, 0);
  Json::to_cbor(doc, out);
  const uint64_t n = out.size() - 8;
  for (int i = 0; i < 8; ++i)
    out[i] = static_cast<uint8_t>((n >> (8 * i)) & 0xff);
  return out;
}

bool SendMessage(int fd, const std::vector<uint8_t>& message) {
  return WriteAll(fd, reinterpret_cast<const char*>(message.data()),
                  message.size());
}

// The message at `*pos` in `buf`, when it is whole (*pos moves past it);
// a document that is no CBOR is discarded (is_discarded()).
std::optional<Json> TakeMessage(const std::string& buf, size_t* pos) {
  if (buf.size() - *pos < 8) return std::nullopt;
  uint64_t n = 0;
  for (int i = 0; i < 8; ++i)
    n |= static_cast<uint64_t>(static_cast<unsigned char>(buf[*pos + i]))
         << (8 * i);
  if (buf.size() - *pos - 8 < n) return std::nullopt;
  const auto begin = buf.begin() + static_cast<std::ptrdiff_t>(*pos + 8);
  Json doc = Json::from_cbor(begin, begin + static_cast<std::ptrdiff_t>(n),
                             true, false);
  *pos += 8 + n;
  return doc;
}

// The next whole message, blocking; false at end of file or on an error.
// `buf` and `pos` carry what was read beyond it (the next batch, sent
// while this one ran) to the next call.
bool ReceiveMessage(int fd, std::string* buf, size_t* pos, Json* doc) {
  char chunk[1 << 16];
  for (;;) {
    if (auto m = TakeMessage(*buf, pos)) {
      *doc = std::move(*m);
      buf->erase(0, *pos);
      *pos = 0;
      return true;
    }
    const ssize_t k = ::read(fd, chunk, sizeof chunk);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    buf->append(chunk, static_cast<size_t>(k));
  }
}

// One job in the worker: its reply, whatever it did short of dying.
Json RunJob(const WorkerJob& job, const Json& task) {
  try {
    return {{"result", job(task)}};
  } catch (const std::bad_alloc&) {
    // The heap may be in any state now: the worker retires after replying.
    return {{"status", kWorkerOutOfMemory},
            {"message", "ran out of memory (std::bad_alloc)"},
            {"retire", true}};
  } catch (const InputError& e) {
    return {
        {"status", kWorkerError},
        {"message", OneLine(e.what())},
        {"input_error",
         {{"file", e.file()}, {"path", e.path()}, {"message", e.message()}}}};
  } catch (const WriteError& e) {
    // The tool's failure (a full disk), not the run's: the parent stops.
    return {{"status", kWorkerError},
            {"message", OneLine(e.what())},
            {"write_error", true}};
  } catch (const std::exception& e) {
    return {{"status", kWorkerError}, {"message", OneLine(e.what())}};
  } catch (...) {
    return {{"status", kWorkerError},
            {"message", "threw a non-standard exception"}};
  }
}

[[noreturn]] void WorkerMain(int fd, pid_t parent, const WorkerJob& job) {
  // A worker never outlives the process that hands it jobs.
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(0);
  std::string buf;
  size_t pos = 0;
  for (Json batch;;) {
    // A batch: the jobs in order, a reply to each as it finishes.
    if (!ReceiveMessage(fd, &buf, &pos, &batch) || !batch.is_array())
      ::_exit(0);
    for (const Json& task : batch) {
      Json reply = RunJob(job, task);
      if (reply.contains("status")) {
        // A failure's text may hold any bytes: made valid UTF-8 here, as
        // every string the parent writes must be.
        reply = Json::parse(
            reply.dump(-1, ' ', false, Json::error_handler_t::replace));
      }
      if (!SendMessage(fd, Encode(reply))) ::_exit(0);
      if (reply.contains("retire")) ::_exit(0);
    }
  }
}

std::string SignalText(int sig) {
  const char* abbrev = ::sigabbrev_np(sig);
  const char* text = ::strsignal(sig);
  return std::string("killed by signal ") +
         (abbrev ? std::string("SIG") + abbrev : std::to_string(sig)) +
         (text ? std::string(" (") + text + ")" : std::string());
}

// Resident memory of `pid` in MB; negative when it cannot be read.
double ResidentMB(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/statm");
  long size = 0, resident = 0;
  if (!(in >> size >> resident)) return -1.0;
  return static_cast<double>(resident) *
         static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

}  // namespace

WorkerPool::WorkerPool(int workers, WorkerJob job, double memory_MB)
    : job_(std::move(job)), memory_MB_(memory_MB) {
  workers_.resize(static_cast<size_t>(std::max(1, workers)));
}

WorkerPool::~WorkerPool() {
  for (Worker& w : workers_) {
    if (w.pid > 0) Reap(&w, w.busy());  // an idle one exits on end of file
  }
}

void WorkerPool::Spawn(Worker* w) {
  int fds[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, fds) != 0)
    throw std::runtime_error(std::string("cannot start a worker: ") +
                             std::strerror(errno));
  std::fflush(nullptr);  // buffered output is not written twice
  const pid_t parent = ::getpid();
  const double inherited_MB = memory_MB_ > 0 ? ResidentMB(parent) : 0.0;
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int e = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw std::runtime_error(std::string("cannot start a worker: ") +
                             std::strerror(e));
  }
  if (pid == 0) {
    // Only this worker's end stays open: the others' ends must reach end of
    // file when their worker dies or the pool closes them.
    for (const Worker& other : workers_) {
      if (other.fd >= 0) ::close(other.fd);
    }
    ::close(fds[0]);
    for (int fd : close_in_workers_) ::close(fd);
    WorkerMain(fds[1], parent, job_);
  }
  ::close(fds[1]);
  w->pid = pid;
  w->fd = fds[0];
  w->inbox.clear();
  w->inbox_pos = 0;
  w->eof = false;
  w->inherited_MB = std::max(0.0, inherited_MB);
}

std::string WorkerPool::Reap(Worker* w, bool kill) {
  if (kill) ::kill(w->pid, SIGKILL);
  ::close(w->fd);  // an idle worker reads end of file and exits
  int status = 0;
  pid_t r = 0;
  // One that is not killed gets a moment to end by itself (it closed its
  // socket by exiting, or it retired), then it is killed. Reaped as soon as
  // it ends: `run`'s wall time ends with its worker's.
  ExitWatch watch(w->pid);
  const auto give_up = Clock::now() + std::chrono::milliseconds(2000);
  for (;;) {
    r = ::waitpid(w->pid, &status, kill ? 0 : WNOHANG);
    if (r < 0 && errno == EINTR) continue;
    if (r != 0) break;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          give_up - Clock::now())
                          .count();
    if (left <= 0) {
      ::kill(w->pid, SIGKILL);
      kill = true;
      continue;
    }
    watch.Wait(static_cast<int>(left));
  }
  w->pid = -1;
  w->fd = -1;
  w->inbox.clear();
  w->inbox_pos = 0;
  w->eof = false;
  // The jobs it held after the one it was on run again elsewhere, in order.
  while (w->queue.size() > 1) {
    retry_.push_back(std::move(w->queue[1]));
    w->queue.erase(w->queue.begin() + 1);
  }
  if (r < 0) return "the worker vanished";
  if (WIFSIGNALED(status)) return SignalText(WTERMSIG(status));
  if (WIFEXITED(status))
    return "exited with status " + std::to_string(WEXITSTATUS(status)) +
           " during the run";
  return "the worker ended";
}

bool WorkerPool::HasRoom(size_t depth) const {
  if (!retry_.empty()) return false;
  return std::any_of(workers_.begin(), workers_.end(),
                     [&](const Worker& w) { return w.queue.size() < depth; });
}

void WorkerPool::StartFront(Worker* w, Clock::time_point now) {
  w->started = now;
  const double timeout_s = w->queue.empty() ? 0 : w->queue.front().timeout_s;
  w->deadline = timeout_s > 0
                    ? now + std::chrono::duration_cast<Clock::duration>(
                                std::chrono::duration<double>(timeout_s))
                    : Clock::time_point::max();
}

void WorkerPool::Send(Worker* w, std::vector<WorkerTask> tasks) {
  Json batch = Json::array();
  for (const WorkerTask& t : tasks) batch.push_back(t.task);
  const std::vector<uint8_t> message = Encode(batch);
  if (w->busy()) {
    // It reads them when it is done with its jobs. One that died meanwhile
    // is read to its end by Wait, and these run again elsewhere.
    SendMessage(w->fd, message);
  } else {
    // A worker that retired or died while idle is replaced.
    for (int attempt = 0;; ++attempt) {
      if (w->pid < 0) Spawn(w);
      if (SendMessage(w->fd, message)) break;
      Reap(w, true);
      if (attempt > 0)
        throw std::runtime_error("cannot hand a job to a new worker");
    }
  }
  const bool was_idle = !w->busy();
  busy_ += static_cast<int>(tasks.size());
  for (WorkerTask& t : tasks) w->queue.push_back(std::move(t));
  if (was_idle) StartFront(w, Clock::now());
}

void WorkerPool::Submit(const Json& task, int64_t tag, double timeout_s) {
  SubmitBatch({WorkerTask{task, tag, timeout_s}});
}

void WorkerPool::SubmitBatch(std::vector<WorkerTask> tasks) {
  if (tasks.empty()) return;
  // The worker holding the fewest jobs; of those, a live one first: a new
  // one is forked only when none is.
  Worker* best = nullptr;
  for (Worker& w : workers_) {
    if (best == nullptr || w.queue.size() < best->queue.size() ||
        (w.queue.size() == best->queue.size() && best->pid < 0 && w.pid > 0))
      best = &w;
  }
  Send(best, std::move(tasks));
}

WorkerReply WorkerPool::Finish(Worker* w, WorkerReply reply) {
  const Clock::time_point now = Clock::now();
  reply.tag = w->queue.front().tag;
  reply.elapsed_s = std::chrono::duration<double>(now - w->started).count();
  w->queue.pop_front();
  --busy_;
  StartFront(w, now);
  return reply;
}

std::optional<WorkerReply> WorkerPool::TakeReply(Worker* w) {
  std::optional<Json> doc = TakeMessage(w->inbox, &w->inbox_pos);
  if (w->inbox_pos == w->inbox.size()) {
    w->inbox.clear();
    w->inbox_pos = 0;
  }
  if (!doc) return std::nullopt;
  WorkerReply reply;
  reply.pid = w->pid;
  if (!doc->is_object()) {
    reply.status = kWorkerCrashed;
    reply.message = "sent a malformed reply";
    Reap(w, true);
  } else {
    reply.status = doc->value("status", "");
    reply.message = doc->value("message", "");
    if (auto r = doc->find("result"); r != doc->end())
      reply.result = std::move(*r);
    if (doc->contains("input_error")) reply.input_error = (*doc)["input_error"];
    reply.write_error = doc->value("write_error", false);
    if (doc->contains("retire")) Reap(w, false);
  }
  return Finish(w, std::move(reply));
}

WorkerReply WorkerPool::Wait() {
  if (busy_ == 0) throw std::logic_error("WorkerPool::Wait: nothing running");
  std::vector<pollfd> fds;
  std::vector<Worker*> polled;
  for (;;) {
    // The jobs of a worker that died go to the next worker free, first.
    if (!retry_.empty()) {
      auto idle = std::find_if(workers_.begin(), workers_.end(),
                               [](const Worker& w) { return !w.busy(); });
      if (idle != workers_.end()) {
        std::vector<WorkerTask> again = std::move(retry_);
        retry_.clear();
        busy_ -= static_cast<int>(again.size());
        Send(&*idle, std::move(again));
      }
    }
    // Replies read already first (one read may bring several).
    for (Worker& w : workers_) {
      if (!w.busy()) continue;
      if (auto reply = TakeReply(&w)) return *std::move(reply);
      if (w.eof) {
        WorkerReply reply;
        reply.pid = w.pid;
        reply.status = kWorkerCrashed;
        reply.message = Reap(&w, false);
        return Finish(&w, std::move(reply));
      }
    }
    if (auto reply = CheckLimits()) return *std::move(reply);
    fds.clear();
    polled.clear();
    Clock::time_point next = Clock::time_point::max();
    for (Worker& w : workers_) {
      if (!w.busy()) continue;
      fds.push_back({w.fd, POLLIN, 0});
      polled.push_back(&w);
      next = std::min(next, w.deadline);
    }
    int timeout_ms = -1;
    if (next != Clock::time_point::max()) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                            next - Clock::now())
                            .count();
      timeout_ms = static_cast<int>(std::clamp<long long>(left + 1, 0, 60000));
    }
    if (memory_MB_ > 0)
      timeout_ms =
          timeout_ms < 0 ? kMemoryPollMs : std::min(timeout_ms, kMemoryPollMs);
    const int n = ::poll(fds.data(), fds.size(), timeout_ms);
    if (n < 0 && errno != EINTR)
      throw std::runtime_error(std::string("poll: ") + std::strerror(errno));
    for (size_t i = 0; n > 0 && i < fds.size(); ++i) {
      if (fds[i].revents == 0) continue;
      Worker* w = polled[i];
      char chunk[1 << 16];
      const ssize_t k = ::read(w->fd, chunk, sizeof chunk);
      if (k < 0 && (errno == EINTR || errno == EAGAIN)) continue;
      if (k <= 0)
        w->eof = true;
      else
        w->inbox.append(chunk, static_cast<size_t>(k));
    }
  }
}

std::optional<WorkerReply> WorkerPool::CheckLimits() {
  const Clock::time_point now = Clock::now();
  const bool memory = memory_MB_ > 0 && now >= next_memory_check_;
  if (memory)
    next_memory_check_ = now + std::chrono::milliseconds(kMemoryPollMs);
  for (Worker& w : workers_) {
    if (!w.busy()) continue;
    WorkerReply reply;
    reply.pid = w.pid;
    if (now >= w.deadline) {
      reply.status = kWorkerTimeout;
      reply.message = "ran over its wall-clock limit of " +
                      FormatNumber(w.queue.front().timeout_s, kMessageDigits) +
                      " s (--run-timeout)";
    } else if (memory) {
      // Only what the worker added since its fork counts.
      const double mb = ResidentMB(w.pid) - w.inherited_MB;
      if (mb <= memory_MB_) continue;
      reply.status = kWorkerOutOfMemory;
      reply.message =
          "resident memory " + FormatNumber(mb, 4) + " MB over the limit of " +
          FormatNumber(memory_MB_, kMessageDigits) + " MB (--run-memory)";
    } else {
      continue;
    }
    Reap(&w, true);
    return Finish(&w, std::move(reply));
  }
  return std::nullopt;
}

WorkerReply WorkerPool::Run(const Json& task, double timeout_s) {
  Submit(task, 0, timeout_s);
  return Wait();
}

std::vector<pid_t> WorkerPool::pids() const {
  std::vector<pid_t> out;
  for (const Worker& w : workers_) {
    if (w.pid > 0) out.push_back(w.pid);
  }
  return out;
}

double RunTimeout_s(const std::optional<double>& flag_s, const Json& resolved) {
  if (flag_s) return *flag_s;
  double duration_s = 0.0;
  if (resolved.is_object() && resolved.contains("duration") &&
      resolved["duration"].is_number())
    duration_s = resolved["duration"].get<double>();
  return 600.0 + 100.0 * std::max(0.0, duration_s);
}

}  // namespace ortholab
