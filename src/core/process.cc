#include "core/process.h"

#include <poll.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

namespace ortholab {

ExitWatch::ExitWatch(pid_t pid) {
#if defined(SYS_pidfd_open)
  fd_ = static_cast<int>(::syscall(SYS_pidfd_open, pid, 0));
#else
  (void)pid;
#endif
}

ExitWatch::~ExitWatch() {
  if (fd_ >= 0) ::close(fd_);
}

bool ExitWatch::Wait(int timeout_ms) {
  timeout_ms = std::max(0, timeout_ms);
  if (fd_ < 0) {
    ::usleep(static_cast<useconds_t>(
        1000 * std::min(timeout_ms, kExitWatchFallbackMs)));
    return false;
  }
  // A pidfd is readable once its process has ended.
  pollfd p{fd_, POLLIN, 0};
  int n;
  while ((n = ::poll(&p, 1, timeout_ms)) < 0 && errno == EINTR) {
  }
  return n > 0;
}

}  // namespace ortholab
