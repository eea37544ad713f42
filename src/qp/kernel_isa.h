// The instruction-set path of the Riccati solver's dense kernels, chosen at
// run time: the portable path (Eigen's SSE2 code, the default x86-64
// target) or AVX2 with FMA on a CPU that has both. The two paths round
// differently (fused multiply-adds, another summation order), so the path
// is part of a run's identity (report/identity.h, "isa"); each path gives
// the same bits run to run. ORTHOLAB_ISA=portable forces the portable path
// on any CPU, so any machine reproduces the portable bytes.
#pragma once

#include <string>

namespace ortholab {

enum class KernelIsa { kPortable, kAvx2Fma };

// "portable" or "avx2+fma".
const char* KernelIsaName(KernelIsa isa);

// Whether this CPU runs the AVX2 + FMA path.
bool CpuHasAvx2Fma();

// The path for a value of ORTHOLAB_ISA: "" or "auto" the best path this
// CPU runs, "portable" the portable one, "avx2" the AVX2 + FMA one. Throws
// InputError naming ORTHOLAB_ISA for any other value, or for "avx2" on a
// CPU without AVX2 and FMA.
KernelIsa KernelIsaFor(const std::string& value);

// The path of this process: KernelIsaFor(getenv("ORTHOLAB_ISA")), read once.
KernelIsa ActiveKernelIsa();

}  // namespace ortholab
