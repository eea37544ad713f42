#include "qp/dense_kernels.h"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace ortholab {
namespace riccati {

#if defined(__x86_64__)
namespace {

// One 4-row block (rows i .. i + 3, `mask` for those past m) by NB columns
// from j: acc = C; acc +-= A(rows, l) * B(l, col) for l < k; C = acc.
template <int NB>
__attribute__((target("avx2,fma"), always_inline)) inline void Block(
    const GemmArgs& g, int i, int j, __m256i mask) {
  double* c = g.c + i + j * g.ldc;
  __m256d acc[NB];
  for (int q = 0; q < NB; ++q) acc[q] = _mm256_maskload_pd(c + q * g.ldc, mask);
  const double* a = g.a + i;
  for (int l = 0; l < g.k; ++l) {
    const __m256d av = _mm256_maskload_pd(a + l * g.lda, mask);
    for (int q = 0; q < NB; ++q) {
      const double bv =
          g.b_transposed ? g.b[(j + q) + l * g.ldb] : g.b[l + (j + q) * g.ldb];
      const __m256d bb = _mm256_set1_pd(bv);
      acc[q] = g.subtract ? _mm256_fnmadd_pd(av, bb, acc[q])
                          : _mm256_fmadd_pd(av, bb, acc[q]);
    }
  }
  for (int q = 0; q < NB; ++q) _mm256_maskstore_pd(c + q * g.ldc, mask, acc[q]);
}

}  // namespace

__attribute__((target("avx2,fma"))) void GemmAvx2(const GemmArgs& g) {
  const __m256i full = _mm256_set1_epi64x(-1);
  const int rem = g.m % 4;
  const __m256i edge =
      _mm256_setr_epi64x(-1, rem > 1 ? -1 : 0, rem > 2 ? -1 : 0, 0);
  for (int j = 0; j < g.n; j += 4) {
    const int nb = g.n - j < 4 ? g.n - j : 4;
    const int i0 = g.lower ? (j / 4) * 4 : 0;
    for (int i = i0; i < g.m; i += 4) {
      const __m256i mask = i + 4 <= g.m ? full : edge;
      switch (nb) {
        case 4:
          Block<4>(g, i, j, mask);
          break;
        case 3:
          Block<3>(g, i, j, mask);
          break;
        case 2:
          Block<2>(g, i, j, mask);
          break;
        default:
          Block<1>(g, i, j, mask);
      }
    }
  }
}
#else
void GemmAvx2(const GemmArgs&) {}  // never chosen off x86-64
#endif

}  // namespace riccati
}  // namespace ortholab
