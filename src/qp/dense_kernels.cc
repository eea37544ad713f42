#include "qp/dense_kernels.h"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace ortholab {
namespace riccati {

#if defined(__x86_64__)
namespace {

// One block of 4 R rows (rows i .. i + 4 R - 1, `mask` for the last
// register's rows past m) by NB columns from j: acc = C; acc +-= A(rows, l)
// * B(l, col) for l = 0 .. k - 1 in order; C = acc. Every element gets the
// same fused multiply-adds in the same order whatever the blocking, so
// R = 1 and R = 2 give the same bits; R = 2 keeps 2 NB chains in flight
// (two FMA units at four cycles' latency want eight).
template <int R, int NB, bool kSub, bool kBt>
__attribute__((target("avx2,fma"), always_inline)) inline void Block(
    const GemmArgs& g, int i, int j, __m256i mask) {
  const __m256i full = _mm256_set1_epi64x(-1);
  double* c = g.c + i + j * g.ldc;
  __m256d acc[R][NB];
  for (int r = 0; r < R; ++r) {
    const __m256i mr = r + 1 == R ? mask : full;
    for (int q = 0; q < NB; ++q) {
      acc[r][q] = _mm256_maskload_pd(c + 4 * r + q * g.ldc, mr);
    }
  }
  const double* a = g.a + i;
  for (int l = 0; l < g.k; ++l) {
    __m256d av[R];
    for (int r = 0; r < R; ++r) {
      av[r] =
          _mm256_maskload_pd(a + 4 * r + l * g.lda, r + 1 == R ? mask : full);
    }
    for (int q = 0; q < NB; ++q) {
      const double bv =
          kBt ? g.b[(j + q) + l * g.ldb] : g.b[l + (j + q) * g.ldb];
      const __m256d bb = _mm256_set1_pd(bv);
      for (int r = 0; r < R; ++r) {
        acc[r][q] = kSub ? _mm256_fnmadd_pd(av[r], bb, acc[r][q])
                         : _mm256_fmadd_pd(av[r], bb, acc[r][q]);
      }
    }
  }
  for (int r = 0; r < R; ++r) {
    const __m256i mr = r + 1 == R ? mask : full;
    for (int q = 0; q < NB; ++q) {
      _mm256_maskstore_pd(c + 4 * r + q * g.ldc, mr, acc[r][q]);
    }
  }
}

template <int R, bool kSub, bool kBt>
__attribute__((target("avx2,fma"), always_inline)) inline void Blocks(
    const GemmArgs& g, int i, int j, int nb, __m256i mask) {
  switch (nb) {
    case 4:
      Block<R, 4, kSub, kBt>(g, i, j, mask);
      break;
    case 3:
      Block<R, 3, kSub, kBt>(g, i, j, mask);
      break;
    case 2:
      Block<R, 2, kSub, kBt>(g, i, j, mask);
      break;
    default:
      Block<R, 1, kSub, kBt>(g, i, j, mask);
  }
}

// Column blocks of up to 4, row blocks of 8 (two registers) and a last
// one of 4 when at most 4 rows are left.
template <bool kSub, bool kBt>
__attribute__((target("avx2,fma"))) void GemmAvx2T(const GemmArgs& g) {
  const __m256i full = _mm256_set1_epi64x(-1);
  const int rem = g.m % 4;
  const __m256i edge =
      rem == 0 ? full
               : _mm256_setr_epi64x(-1, rem > 1 ? -1 : 0, rem > 2 ? -1 : 0, 0);
  for (int j = 0; j < g.n; j += 4) {
    const int nb = g.n - j < 4 ? g.n - j : 4;
    int i = g.lower ? (j / 4) * 4 : 0;
    for (; i + 4 < g.m; i += 8) {
      Blocks<2, kSub, kBt>(g, i, j, nb, i + 8 <= g.m ? full : edge);
    }
    if (i < g.m) Blocks<1, kSub, kBt>(g, i, j, nb, i + 4 <= g.m ? full : edge);
  }
}

}  // namespace

__attribute__((target("avx2,fma"))) void GemmAvx2(const GemmArgs& g) {
  if (g.subtract) {
    g.b_transposed ? GemmAvx2T<true, true>(g) : GemmAvx2T<true, false>(g);
  } else {
    g.b_transposed ? GemmAvx2T<false, true>(g) : GemmAvx2T<false, false>(g);
  }
}
#else
void GemmAvx2(const GemmArgs&) {}  // never chosen off x86-64
#endif

}  // namespace riccati
}  // namespace ortholab
