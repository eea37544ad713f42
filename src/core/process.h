// Waiting for a child process to end without polling on a timer: the wait
// returns as soon as the child ends, so a parent that times its children
// (bench) or reaps its workers (the pool) adds no sleep's granularity to
// their wall time.
#pragma once

#include <sys/types.h>

namespace ortholab {

// Watches one child process (a Linux pidfd; where the kernel has none,
// Wait sleeps instead, at most kExitWatchFallbackMs at a time).
class ExitWatch {
 public:
  explicit ExitWatch(pid_t pid);
  ~ExitWatch();
  ExitWatch(const ExitWatch&) = delete;
  ExitWatch& operator=(const ExitWatch&) = delete;

  // Blocks until the child has ended or `timeout_ms` passed; true when it
  // has ended (it is left to be reaped with waitpid). Without a pidfd it
  // sleeps min(timeout_ms, kExitWatchFallbackMs) and returns false: the
  // caller checks with waitpid(WNOHANG), as it would anyway.
  bool Wait(int timeout_ms);
  // Whether it waits on a pidfd (false: the sleeping fallback).
  bool exact() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

inline constexpr int kExitWatchFallbackMs = 5;

}  // namespace ortholab
