// The three tiers of failure (docs/architecture.md, Errors): bad user input
// is an InputError that names the file and JSON path; a numerical failure
// inside a run is a run status (experiment/runner.h); a broken invariant is
// an InternalError, which a run turns into its `error` status and a command
// into exit 4.
#pragma once

#include <ortholab/error.h>

#include <stdexcept>
#include <string>

namespace ortholab {

// A broken internal invariant (ORTHOLAB_CHECK). A logic_error, never an
// InputError: catching InputError does not catch it.
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

// Throws InternalError("internal error: MESSAGE"): for broken internal
// invariants only. A run that hits one ends with status `error` naming the
// check (file:line); outside a run the command exits 4.
[[noreturn]] void Fatal(const std::string& message);

#define ORTHOLAB_CHECK(cond, msg)                               \
  do {                                                          \
    if (!(cond))                                                \
      ::ortholab::Fatal(std::string(__FILE__) + ":" +           \
                        std::to_string(__LINE__) +              \
                        ": check failed: " #cond ": " + (msg)); \
  } while (0)

}  // namespace ortholab
