// Shared by the fuzz targets: a scratch folder for the inputs that readers
// take by path, and the rule every target enforces: bad input is reported as
// an InputError (exit 2), never as another exception (exit 4) or a crash.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <typeinfo>

#include "core/error.h"
#include "core/paths.h"

namespace ortholab::fuzz {

// A folder of this process under $TMPDIR, made on first use and removed at
// exit; targets write their inputs there.
inline const std::string& ScratchDir() {
  static const std::string dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string templ =
        std::string(tmp && *tmp ? tmp : "/tmp") + "/ortholab_fuzz.XXXXXX";
    if (::mkdtemp(templ.data()) == nullptr) std::abort();
    static const std::string keep = templ;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(keep, ec);
    });
    return templ;
  }();
  return dir;
}

// Writes `size` bytes to ScratchDir()/name (creating parent folders) and
// returns the path.
inline std::string WriteInput(const std::string& name, const uint8_t* data,
                              size_t size) {
  std::filesystem::path path = std::filesystem::path(ScratchDir()) / name;
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data),
            static_cast<std::streamsize>(size));
  if (!out) std::abort();
  return path.string();
}

// The shipped experiments (and a small ref.csv) under ScratchDir(), once, so
// an input may name a base spec, a model or a reference CSV as a shipped
// experiment does.
inline void CopyShippedExperiments() {
  namespace fs = std::filesystem;
  static bool done = false;
  if (done) return;
  done = true;
  fs::path to = fs::path(ScratchDir()) / "experiments";
  fs::copy(fs::path(DataDir()) / "experiments", to,
           fs::copy_options::recursive);
  std::ofstream(to / "ref.csv") << "t,y\n0,0\n0.5,1\n1,2\n";
}

// A property the target checks on accepted input; a failure is a crash.
inline void Require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz property violated: %s\n", what);
    std::abort();
  }
}

// Runs `f`: an InputError is the expected answer to bad input; any other
// exception aborts, so the fuzzer keeps the input that caused it.
template <class F>
void ExpectOnlyInputErrors(F&& f) {
  try {
    f();
  } catch (const InputError&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "exception other than InputError: %s: %s\n",
                 typeid(e).name(), e.what());
    std::abort();
  }
}

}  // namespace ortholab::fuzz
