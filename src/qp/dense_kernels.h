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
  // C's old value read as zero (C = +-A B): the same bits as C zeroed
  // first, without the zeroing pass.
  bool overwrite = false;
};

void GemmAvx2(const GemmArgs& g);

// The Riccati stage's fused Cholesky with triangular solve on its input
// panel (HPIPM's potrf of [R~; S~']): `in` is m x n (lda), its rows
// off .. off + n - 1 the SPD block whose lower triangle is read, the other
// rows the block below it in the stage's order (here S~' above it). Into
// `out` (m x n, ldo; may be `in`): the block's lower Cholesky factor L in
// those rows and X L' = (the other rows) in the rest, column by column
// (left-looking: column j less out(:, l) L(j, l) for l < j in order, by
// fused multiply-adds, then scaled by 1 / L(j, j)). The block's strict
// upper triangle in `out` is left undefined. False when a pivot is not
// positive and finite (out partly written).
bool CholeskyPanelAvx2(int m, int n, int off, const double* in, int lda,
                       double* out, int ldo);

// out (n x n, ldo) = the symmetric matrix whose lower triangle is in's
// (n x n, ldi; its strict upper triangle is not read): a copy, so the
// bits of the plain loops; 4 x 4 blocks below the diagonal are stored
// and stored transposed from registers.
void MirrorLowerAvx2(int n, const double* in, int ldi, double* out, int ldo);

}  // namespace riccati
}  // namespace ortholab
