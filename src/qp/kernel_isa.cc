#include "qp/kernel_isa.h"

#include <cstdlib>

#include "core/error.h"

namespace ortholab {

const char* KernelIsaName(KernelIsa isa) {
  return isa == KernelIsa::kAvx2Fma ? "avx2+fma" : "portable";
}

bool CpuHasAvx2Fma() {
#if defined(__x86_64__) || defined(__i386__)
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

KernelIsa KernelIsaFor(const std::string& value) {
  if (value.empty() || value == "auto") {
    return CpuHasAvx2Fma() ? KernelIsa::kAvx2Fma : KernelIsa::kPortable;
  }
  if (value == "portable") return KernelIsa::kPortable;
  if (value == "avx2") {
    if (!CpuHasAvx2Fma()) {
      throw InputError("ORTHOLAB_ISA", "",
                       "avx2: this CPU has no AVX2 with FMA");
    }
    return KernelIsa::kAvx2Fma;
  }
  throw InputError("ORTHOLAB_ISA", "",
                   "expected auto, portable or avx2, got \"" + value + "\"");
}

KernelIsa ActiveKernelIsa() {
  // Read once: the environment does not change the path mid-process.
  static const KernelIsa isa = [] {
    const char* v = std::getenv("ORTHOLAB_ISA");
    return KernelIsaFor(v != nullptr ? v : "");
  }();
  return isa;
}

}  // namespace ortholab
