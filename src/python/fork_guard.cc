#include "python/fork_guard.h"

#include <pthread.h>

namespace ortholab {
namespace {

// Per thread: inside a ReleasedCall, and the GIL state taken for a fork.
thread_local bool t_in_call = false;
thread_local PyGILState_STATE t_fork_gil;

void Prepare() {
  if (!t_in_call) return;
  t_fork_gil = PyGILState_Ensure();
  PyOS_BeforeFork();
}

void Parent() {
  if (!t_in_call) return;
  PyOS_AfterFork_Parent();
  PyGILState_Release(t_fork_gil);
}

void Child() {
  if (!t_in_call) return;
  // The child's interpreter has this thread only, holding the GIL; the
  // worker's C++ then runs without it, as in the parent.
  PyOS_AfterFork_Child();
  PyGILState_Release(t_fork_gil);
}

}  // namespace

void InstallForkGuard() {
  // Module init runs once per process, with the GIL held.
  static const bool installed = pthread_atfork(&Prepare, &Parent, &Child) == 0;
  (void)installed;
}

ReleasedCall::ReleasedCall() : outer_(t_in_call) { t_in_call = true; }

ReleasedCall::~ReleasedCall() { t_in_call = outer_; }

}  // namespace ortholab
