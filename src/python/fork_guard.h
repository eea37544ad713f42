// Forking worker processes (sweep/worker_pool.h) from a Python process.
// A ReleasedCall releases the GIL for the C++ it wraps and marks the thread;
// a fork on that thread then takes the GIL back and runs Python's own fork
// protocol around it (PyOS_BeforeFork, PyOS_AfterFork_Parent/_Child), so the
// child's interpreter is consistent (one thread, the GIL free) for a Python
// controller a worker runs. A fork elsewhere (os.fork) is left alone.
#pragma once

#include <pybind11/pybind11.h>

namespace ortholab {

// Registers the pthread_atfork handlers (once per process; module init).
void InstallForkGuard();

class ReleasedCall {
 public:
  ReleasedCall();
  ~ReleasedCall();
  ReleasedCall(const ReleasedCall&) = delete;
  ReleasedCall& operator=(const ReleasedCall&) = delete;

 private:
  pybind11::gil_scoped_release release_;
  bool outer_;  // the thread's mark before this call
};

}  // namespace ortholab
