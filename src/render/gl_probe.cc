// Which GL backend, and whether it starts: the ORTHOLAB_GL choice and the
// probe that starts a backend in a child process first.
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/text.h"
#include "render/gl_context.h"

namespace ortholab {

const char* DisplayName(GlBackend b) {
  return b == GlBackend::kEgl ? "EGL" : "OSMesa";
}

std::string Probe(GlBackend backend) {
  static std::string results[2];
  static bool probed[2] = {false, false};
  const int slot = backend == GlBackend::kEgl ? 1 : 0;
  if (probed[slot]) return results[slot];
  int fds[2];
  if (::pipe(fds) != 0) return "";
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    return "";
  }
  if (pid == 0) {
    ::close(fds[0]);
    std::string why;
    if (backend == GlBackend::kEgl) {
      EglHandles h;
      why = StartEgl(&h);
    } else {
      std::vector<unsigned char> buf;
      OSMesaContext ctx;
      why = StartOsmesa(16, 16, &buf, &ctx);
    }
    if (why.empty()) {
      why = "ok";
    } else {
      why = "!" + why;
    }
    ssize_t ignored = ::write(fds[1], why.data(), why.size());
    (void)ignored;
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string text;
  char buf[512];
  for (;;) {
    const ssize_t n = ::read(fds[0], buf, sizeof(buf));
    if (n > 0) {
      text.append(buf, static_cast<size_t>(n));
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      break;
    }
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  std::string result;
  if (WIFSIGNALED(status)) {
    const char* sig = strsignal(WTERMSIG(status));
    result = std::string("crashed while starting (signal ") +
             std::to_string(WTERMSIG(status)) + ", " + (sig ? sig : "?") +
             "; seen in a probe process)";
  } else if (text == "ok") {
    result = "";
  } else if (!text.empty() && text[0] == '!') {
    result = text.substr(1);
  } else {
    result = "the probe process ended without a report (status " +
             std::to_string(status) + ")";
  }
  probed[slot] = true;
  results[slot] = result;
  return result;
}

GlBackend ParseGlBackend(const std::string& text) {
  if (text == "auto") return GlBackend::kAuto;
  if (text == "osmesa") return GlBackend::kOsmesa;
  if (text == "egl") return GlBackend::kEgl;
  throw InputError("", "ORTHOLAB_GL",
                   "expected auto, osmesa or egl, got '" + text + "'");
}

GlBackend GlBackendFromEnvironment() {
  const char* env = std::getenv("ORTHOLAB_GL");
  if (!env || !*env) return GlBackend::kAuto;
  return ParseGlBackend(env);
}

std::string GlBackendName(GlBackend backend) {
  return EnumName(backend, {"from-environment", "auto", "osmesa", "egl"});
}

NoGlBackendError::NoGlBackendError(const std::string& detail)
    : std::runtime_error("no GL backend: " + detail) {}

}  // namespace ortholab
