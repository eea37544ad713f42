// Errors a controller (or any user of the library) reports: bad user input
// is an InputError naming the file and the JSON path, and leads to exit code
// kExitBadInput. A numerical failure inside a run is that run's status; a
// broken internal invariant throws (the run's status `error`). Each run goes
// to a worker process, so a controller that crashes or hangs costs only its
// run (status crashed, timeout, out_of_memory).
#pragma once

#include <ortholab/export.h>

#include <stdexcept>
#include <string>

namespace ortholab {

// Process exit codes, documented in README.md.
enum ExitCode : int {
  kExitOk = 0,
  kExitCheckFailed = 1,  // `check`: a threshold failed or a result is missing
  kExitBadInput = 2,     // bad spec, bad CLI usage, unreadable file, plugin
  kExitRunNotOk = 3,     // `run`: its status is not ok
  kExitInternal = 4,     // could not write results, or an internal failure
};

// Bad user input. what() is one line: "FILE: PATH: MESSAGE", with empty parts
// left out. FILE names where the input came from: a file, or a command-line
// flag ("--axes", "--set"); PATH is a JSON path inside it
// ("controller.joints.1"), empty when the whole input is meant. A controller's
// Reset may throw it with an empty file and a path such as "controller.joints";
// the run loop adds the spec file. Each part is kept short (file 1024, path
// 512, message 2048 bytes; a longer one is cut and ends "... (N bytes)") with
// control characters escaped, so what() stays one line whatever the input held.
class ORTHOLAB_API InputError : public std::runtime_error {
 public:
  InputError(const std::string& file, const std::string& path,
             const std::string& message);
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  const std::string& message() const { return message_; }

 private:
  std::string file_, path_, message_;
};

}  // namespace ortholab
