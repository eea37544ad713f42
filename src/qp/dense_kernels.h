// Small dense products of the Riccati sweep on the AVX2 + FMA path
// (kernel_isa.h), written for its column-major blocks: register blocks of
// 4 rows (one 256-bit register, the rows past the edge masked) by up to 4
// columns, each A column loaded once per block and fused-multiply-added
// with a broadcast of B. Only called when ActiveKernelIsa() (or the
// solver's setting) is KernelIsa::kAvx2Fma; the portable path keeps Eigen.
#pragma once

namespace ortholab {
namespace riccati {

// C (m x n, leading dimension ldc) += A B, or -= with `subtract`.
// A: m x k column-major (lda). B: k x n column-major (ldb), or with
// b_transposed its transpose is stored, B(l, j) = b[j + l * ldb].
// lower: only the column blocks' rows from the block holding the diagonal
// (the upper triangle is then partly updated: callers never read it).
struct GemmArgs {
  int m, n, k;
  const double* a;
  int lda;
  const double* b;
  int ldb;
  bool b_transposed;
  double* c;
  int ldc;
  bool subtract;
  bool lower;
};

void GemmAvx2(const GemmArgs& g);

}  // namespace riccati
}  // namespace ortholab
