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
#include "core/text.h"

namespace ortholab {
namespace {

// A failure message: one line, at most this long.
constexpr size_t kMaxMessageBytes = 512;

std::string OneLine(const std::string& s) {
  return ShortForMessage(s, kMaxMessageBytes);
}

// Messages on a worker's socket: 8 bytes of length (little-endian), then a
// JSON document.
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

bool SendMessage(int fd, const std::string& text) {
  char head[8];
  uint64_t n = text.size();
  for (int i = 0; i < 8; ++i)
    head[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  return WriteAll(fd, head, 8) && WriteAll(fd, text.data(), text.size());
}

// The length of the message at the start of `buf`, when its head is there.
std::optional<uint64_t> MessageLength(const std::string& buf) {
  if (buf.size() < 8) return std::nullopt;
  uint64_t n = 0;
  for (int i = 0; i < 8; ++i)
    n |= static_cast<uint64_t>(static_cast<unsigned char>(buf[i])) << (8 * i);
  return n;
}

// A whole message, blocking; false at end of file or on an error.
bool ReceiveMessage(int fd, std::string* text) {
  std::string buf;
  char chunk[1 << 16];
  for (;;) {
    if (auto n = MessageLength(buf); n && buf.size() - 8 >= *n) {
      *text = buf.substr(8, *n);
      return true;
    }
    const ssize_t k = ::read(fd, chunk, sizeof chunk);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    buf.append(chunk, static_cast<size_t>(k));
  }
}

// One job in the worker: its reply, whatever it did short of dying.
Json RunJob(const WorkerJob& job, const std::string& text) {
  try {
    return {{"result", job(Json::parse(text))}};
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
  for (std::string text;;) {
    if (!ReceiveMessage(fd, &text)) ::_exit(0);
    const Json reply = RunJob(job, text);
    if (!SendMessage(
            fd, reply.dump(-1, ' ', false, Json::error_handler_t::replace)))
      ::_exit(0);
    if (reply.contains("retire")) ::_exit(0);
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
    if (w.pid > 0) Reap(&w, w.busy);  // an idle one exits on end of file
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
  w->inherited_MB = std::max(0.0, inherited_MB);
}

std::string WorkerPool::Reap(Worker* w, bool kill) {
  if (kill) ::kill(w->pid, SIGKILL);
  ::close(w->fd);  // an idle worker reads end of file and exits
  int status = 0;
  pid_t r = 0;
  // One that is not killed gets a moment to end by itself (it closed its
  // socket by exiting, or it retired), then it is killed.
  for (int waited_ms = 0;; waited_ms += 5) {
    r = ::waitpid(w->pid, &status, kill ? 0 : WNOHANG);
    if (r < 0 && errno == EINTR) continue;
    if (r != 0) break;
    if (waited_ms >= 2000) {
      ::kill(w->pid, SIGKILL);
      kill = true;
      continue;
    }
    ::usleep(5000);
  }
  w->pid = -1;
  w->fd = -1;
  w->inbox.clear();
  if (r < 0) return "the worker vanished";
  if (WIFSIGNALED(status)) return SignalText(WTERMSIG(status));
  if (WIFEXITED(status))
    return "exited with status " + std::to_string(WEXITSTATUS(status)) +
           " during the run";
  return "the worker ended";
}

void WorkerPool::Submit(const Json& task, int64_t tag, double timeout_s) {
  // A live idle worker first: a new one is forked only when none is.
  auto it = std::find_if(workers_.begin(), workers_.end(),
                         [](const Worker& w) { return !w.busy && w.pid > 0; });
  if (it == workers_.end())
    it = std::find_if(workers_.begin(), workers_.end(),
                      [](const Worker& w) { return !w.busy; });
  if (it == workers_.end())
    throw std::logic_error("WorkerPool::Submit: no idle worker");
  const std::string text = task.dump();
  // A worker that retired or died while idle is replaced.
  for (int attempt = 0;; ++attempt) {
    if (it->pid < 0) Spawn(&*it);
    if (SendMessage(it->fd, text)) break;
    Reap(&*it, true);
    if (attempt > 0)
      throw std::runtime_error("cannot hand a job to a new worker");
  }
  it->busy = true;
  it->tag = tag;
  it->timeout_s = timeout_s;
  it->deadline =
      timeout_s > 0
          ? Clock::now() + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(timeout_s))
          : Clock::time_point::max();
  ++busy_;
}

WorkerReply WorkerPool::Finish(Worker* w, WorkerReply reply) {
  reply.tag = w->tag;
  w->busy = false;
  --busy_;
  return reply;
}

// Reads what `w` sent; the reply when it is whole, a crash at end of file.
std::optional<WorkerReply> WorkerPool::ReadReply(Worker* w) {
  char chunk[1 << 16];
  const ssize_t k = ::read(w->fd, chunk, sizeof chunk);
  if (k < 0 && (errno == EINTR || errno == EAGAIN)) return std::nullopt;
  WorkerReply reply;
  reply.pid = w->pid;
  if (k <= 0) {
    reply.status = kWorkerCrashed;
    reply.message = Reap(w, false);
    return Finish(w, std::move(reply));
  }
  w->inbox.append(chunk, static_cast<size_t>(k));
  const std::optional<uint64_t> n = MessageLength(w->inbox);
  if (!n || w->inbox.size() - 8 < *n) return std::nullopt;
  Json doc = Json::parse(w->inbox.substr(8, *n), nullptr, false);
  w->inbox.clear();
  if (!doc.is_object()) {
    reply.status = kWorkerCrashed;
    reply.message = "sent a malformed reply";
    Reap(w, true);
  } else {
    reply.status = doc.value("status", "");
    reply.message = doc.value("message", "");
    if (doc.contains("result")) reply.result = std::move(doc["result"]);
    if (doc.contains("input_error")) reply.input_error = doc["input_error"];
    reply.write_error = doc.value("write_error", false);
    if (doc.contains("retire")) Reap(w, false);
  }
  return Finish(w, std::move(reply));
}

WorkerReply WorkerPool::Wait() {
  if (busy_ == 0) throw std::logic_error("WorkerPool::Wait: nothing running");
  std::vector<pollfd> fds;
  std::vector<Worker*> polled;
  for (;;) {
    fds.clear();
    polled.clear();
    Clock::time_point next = Clock::time_point::max();
    for (Worker& w : workers_) {
      if (!w.busy) continue;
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
      if (auto reply = ReadReply(polled[i])) return *std::move(reply);
    }
    const Clock::time_point now = Clock::now();
    for (Worker* w : polled) {
      if (!w->busy) continue;
      WorkerReply reply;
      reply.pid = w->pid;
      if (now >= w->deadline) {
        reply.status = kWorkerTimeout;
        reply.message = "ran over its wall-clock limit of " +
                        FormatNumber(w->timeout_s, kMessageDigits) +
                        " s (--run-timeout)";
      } else if (memory_MB_ > 0) {
        // Only what the worker added since its fork counts.
        const double mb = ResidentMB(w->pid) - w->inherited_MB;
        if (mb <= memory_MB_) continue;
        reply.status = kWorkerOutOfMemory;
        reply.message = "resident memory " + FormatNumber(mb, 4) +
                        " MB over the limit of " +
                        FormatNumber(memory_MB_, kMessageDigits) +
                        " MB (--run-memory)";
      } else {
        continue;
      }
      Reap(w, true);
      return Finish(w, std::move(reply));
    }
  }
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
