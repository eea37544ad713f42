// The three tiers of failure (DESIGN.md): bad user input is an InputError
// that names the file and JSON path; a numerical failure inside a run is a
// run status (experiment/run_status.h); a broken invariant aborts.
#pragma once

#include <ortholab/error.h>

#include <string>

namespace ortholab {

// Aborts with a message: for broken internal invariants only.
[[noreturn]] void Fatal(const std::string& message);

#define ORTHOLAB_CHECK(cond, msg)                               \
  do {                                                          \
    if (!(cond))                                                \
      ::ortholab::Fatal(std::string(__FILE__) + ":" +           \
                        std::to_string(__LINE__) +              \
                        ": check failed: " #cond ": " + (msg)); \
  } while (0)

}  // namespace ortholab
