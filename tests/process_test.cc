#include "core/process.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>

namespace ortholab {
namespace {

using ProcessTestClock = std::chrono::steady_clock;

double MsSince(ProcessTestClock::time_point t0) {
  return std::chrono::duration<double, std::milli>(ProcessTestClock::now() - t0)
      .count();
}

// A child that sleeps `ms` and exits 0.
pid_t SleepingChild(int ms) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::usleep(static_cast<useconds_t>(1000 * ms));
    ::_exit(0);
  }
  return pid;
}

// The wait ends with the child, long before its timeout: a parent that
// times its child (bench) or reaps a worker adds no sleep to its wall time.
TEST(ExitWatchTest, WakesWhenTheChildEnds) {
  const pid_t pid = SleepingChild(30);
  ASSERT_GT(pid, 0);
  ExitWatch watch(pid);
  ASSERT_TRUE(watch.exact()) << "this kernel has pidfds (Linux >= 5.3)";
  const auto t0 = ProcessTestClock::now();
  EXPECT_TRUE(watch.Wait(10'000));
  EXPECT_LT(MsSince(t0), 5'000.0);
  int status = 0;
  // Ended, not yet reaped: WNOHANG reaps it now.
  EXPECT_EQ(::waitpid(pid, &status, WNOHANG), pid);
  EXPECT_TRUE(WIFEXITED(status));
}

// A child that lives on: the wait times out and says so; the child is
// still there to be killed and reaped.
TEST(ExitWatchTest, TimesOutOnALiveChild) {
  const pid_t pid = SleepingChild(60'000);
  ASSERT_GT(pid, 0);
  ExitWatch watch(pid);
  const auto t0 = ProcessTestClock::now();
  EXPECT_FALSE(watch.Wait(20));
  EXPECT_GE(MsSince(t0), 19.0);
  int status = 0;
  EXPECT_EQ(::waitpid(pid, &status, WNOHANG), 0);
  ::kill(pid, SIGKILL);
  EXPECT_EQ(::waitpid(pid, &status, 0), pid);
}

}  // namespace
}  // namespace ortholab
