#include "qp/dense_kernels.h"

#include <cmath>
#include <cstddef>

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
// Loads / stores 4 rows: masked for a block's last register when the
// block has an edge (kEdge), plain otherwise.
template <bool kMasked>
__attribute__((target("avx2,fma"), always_inline)) inline __m256d Load4(
    const double* p, __m256i mask) {
  if constexpr (kMasked) return _mm256_maskload_pd(p, mask);
  return _mm256_loadu_pd(p);
}
template <bool kMasked>
__attribute__((target("avx2,fma"), always_inline)) inline void Store4(
    double* p, __m256i mask, __m256d v) {
  if constexpr (kMasked) {
    _mm256_maskstore_pd(p, mask, v);
  } else {
    _mm256_storeu_pd(p, v);
  }
}

template <int R, int NB, bool kSub, bool kBt, bool kEdge>
__attribute__((target("avx2,fma"), always_inline)) inline void Block(
    const GemmArgs& g, int i, int j, __m256i mask) {
  double* c = g.c + i + j * g.ldc;
  __m256d acc[R][NB];
  for (int r = 0; r < R; ++r) {
    for (int q = 0; q < NB; ++q) {
      if (g.overwrite) {
        acc[r][q] = _mm256_setzero_pd();
      } else {
        acc[r][q] = r + 1 == R ? Load4<kEdge>(c + 4 * r + q * g.ldc, mask)
                               : Load4<false>(c + 4 * r + q * g.ldc, mask);
      }
    }
  }
  // The sizes and pointers in locals, stepped per l (kept in registers;
  // read through g the loop reloads them every l).
  const int k = g.k;
  const std::ptrdiff_t lda = g.lda, ldb = g.ldb;
  const double* a = g.a + i;
  const double* b = kBt ? g.b + j : g.b + j * ldb;
  for (int l = 0; l < k; ++l) {
    __m256d av[R];
    for (int r = 0; r < R; ++r) {
      av[r] = r + 1 == R ? Load4<kEdge>(a + 4 * r, mask)
                         : Load4<false>(a + 4 * r, mask);
    }
    for (int q = 0; q < NB; ++q) {
      const __m256d bb = _mm256_set1_pd(kBt ? b[q] : b[q * ldb]);
      for (int r = 0; r < R; ++r) {
        acc[r][q] = kSub ? _mm256_fnmadd_pd(av[r], bb, acc[r][q])
                         : _mm256_fmadd_pd(av[r], bb, acc[r][q]);
      }
    }
    a += lda;
    b += kBt ? ldb : 1;
  }
  for (int r = 0; r < R; ++r) {
    for (int q = 0; q < NB; ++q) {
      if (r + 1 == R) {
        Store4<kEdge>(c + 4 * r + q * g.ldc, mask, acc[r][q]);
      } else {
        Store4<false>(c + 4 * r + q * g.ldc, mask, acc[r][q]);
      }
    }
  }
}

template <int R, bool kSub, bool kBt, bool kEdge>
__attribute__((target("avx2,fma"), always_inline)) inline void BlocksOf(
    const GemmArgs& g, int i, int j, int nb, __m256i mask) {
  switch (nb) {
    case 4:
      Block<R, 4, kSub, kBt, kEdge>(g, i, j, mask);
      break;
    case 3:
      Block<R, 3, kSub, kBt, kEdge>(g, i, j, mask);
      break;
    case 2:
      Block<R, 2, kSub, kBt, kEdge>(g, i, j, mask);
      break;
    default:
      Block<R, 1, kSub, kBt, kEdge>(g, i, j, mask);
  }
}

template <int R, bool kSub, bool kBt>
__attribute__((target("avx2,fma"), always_inline)) inline void Blocks(
    const GemmArgs& g, int i, int j, int nb, bool edge, __m256i mask) {
  if (edge) {
    BlocksOf<R, kSub, kBt, true>(g, i, j, nb, mask);
  } else {
    BlocksOf<R, kSub, kBt, false>(g, i, j, nb, mask);
  }
}

// Column blocks of up to 4, row blocks of 8 (two registers) and a last
// one of 4 when at most 4 rows are left.
template <bool kSub, bool kBt>
__attribute__((target("avx2,fma"))) void GemmAvx2T(const GemmArgs& g) {
  const __m256i full = _mm256_set1_epi64x(-1);
  const int rem = g.m % 4;  // the edge register's rows
  const __m256i edge =
      rem == 0 ? full
               : _mm256_setr_epi64x(-1, rem > 1 ? -1 : 0, rem > 2 ? -1 : 0, 0);
  for (int j = 0; j < g.n; j += 4) {
    const int nb = g.n - j < 4 ? g.n - j : 4;
    int i = g.lower ? (j / 4) * 4 : 0;
    for (; i + 4 < g.m; i += 8) {
      Blocks<2, kSub, kBt>(g, i, j, nb, i + 8 > g.m, edge);
    }
    if (i < g.m) Blocks<1, kSub, kBt>(g, i, j, nb, i + 4 > g.m, edge);
  }
}

// The mask of the first `rows` (1 .. 4) of a register.
__attribute__((target("avx2,fma"))) inline __m256i RowMask(int rows) {
  return _mm256_setr_epi64x(-1, rows > 1 ? -1 : 0, rows > 2 ? -1 : 0,
                            rows > 3 ? -1 : 0);
}

}  // namespace

__attribute__((target("avx2,fma"))) bool CholeskyPanelAvx2(
    int m, int n, int off, const double* in, int lda, double* out, int ldo) {
  const int full_rows = m / 4 * 4;
  const __m256i edge = RowMask(m - full_rows > 0 ? m - full_rows : 4);
  for (int j = 0; j < n; ++j) {
    const double* lj = out + off + j;  // row j of L: lj[l * ldo]
    double* oj = out + j * ldo;
    const double* ij = in + j * lda;
    // Column j less the earlier columns times L(j, l), rows in registers
    // of 4, l in order.
    for (int i = 0; i < full_rows; i += 4) {
      __m256d acc = _mm256_loadu_pd(ij + i);
      for (int l = 0; l < j; ++l) {
        acc = _mm256_fnmadd_pd(_mm256_loadu_pd(out + i + l * ldo),
                               _mm256_set1_pd(lj[l * ldo]), acc);
      }
      _mm256_storeu_pd(oj + i, acc);
    }
    if (full_rows < m) {
      __m256d acc = _mm256_maskload_pd(ij + full_rows, edge);
      for (int l = 0; l < j; ++l) {
        acc = _mm256_fnmadd_pd(
            _mm256_maskload_pd(out + full_rows + l * ldo, edge),
            _mm256_set1_pd(lj[l * ldo]), acc);
      }
      _mm256_maskstore_pd(oj + full_rows, edge, acc);
    }
    const double d = oj[off + j];
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    const double ljj = std::sqrt(d);
    const __m256d inv = _mm256_set1_pd(1.0 / ljj);
    for (int i = 0; i < full_rows; i += 4) {
      _mm256_storeu_pd(oj + i, _mm256_mul_pd(_mm256_loadu_pd(oj + i), inv));
    }
    if (full_rows < m) {
      _mm256_maskstore_pd(
          oj + full_rows, edge,
          _mm256_mul_pd(_mm256_maskload_pd(oj + full_rows, edge), inv));
    }
    oj[off + j] = ljj;
  }
  return true;
}

__attribute__((target("avx2,fma"))) void MirrorLowerAvx2(int n,
                                                         const double* in,
                                                         int ldi, double* out,
                                                         int ldo) {
  const std::ptrdiff_t li = ldi, lo = ldo;
  const int nb = n / 4 * 4;  // rows and columns in whole 4 x 4 blocks
  for (int jb = 0; jb < nb; jb += 4) {
    // The diagonal block, element by element.
    for (int j = jb; j < jb + 4; ++j) {
      for (int i = j; i < jb + 4; ++i) {
        const double v = in[i + j * li];
        out[i + j * lo] = v;
        out[j + i * lo] = v;
      }
    }
    // Whole blocks below it: 4 columns of 4 rows, and their transpose.
    for (int ib = jb + 4; ib < nb; ib += 4) {
      __m256d c[4];
      for (int q = 0; q < 4; ++q) {
        c[q] = _mm256_loadu_pd(in + ib + (jb + q) * li);
        _mm256_storeu_pd(out + ib + (jb + q) * lo, c[q]);
      }
      const __m256d t0 = _mm256_unpacklo_pd(c[0], c[1]);
      const __m256d t1 = _mm256_unpackhi_pd(c[0], c[1]);
      const __m256d t2 = _mm256_unpacklo_pd(c[2], c[3]);
      const __m256d t3 = _mm256_unpackhi_pd(c[2], c[3]);
      _mm256_storeu_pd(out + jb + ib * lo,
                       _mm256_permute2f128_pd(t0, t2, 0x20));
      _mm256_storeu_pd(out + jb + (ib + 1) * lo,
                       _mm256_permute2f128_pd(t1, t3, 0x20));
      _mm256_storeu_pd(out + jb + (ib + 2) * lo,
                       _mm256_permute2f128_pd(t0, t2, 0x31));
      _mm256_storeu_pd(out + jb + (ib + 3) * lo,
                       _mm256_permute2f128_pd(t1, t3, 0x31));
    }
    // The rows past the whole blocks.
    for (int j = jb; j < jb + 4; ++j) {
      for (int i = nb; i < n; ++i) {
        const double v = in[i + j * li];
        out[i + j * lo] = v;
        out[j + i * lo] = v;
      }
    }
  }
  // The last columns' lower triangle.
  for (int j = nb; j < n; ++j) {
    for (int i = j; i < n; ++i) {
      const double v = in[i + j * li];
      out[i + j * lo] = v;
      out[j + i * lo] = v;
    }
  }
}

__attribute__((target("avx2,fma"))) void GemmAvx2(const GemmArgs& g) {
  if (g.subtract) {
    g.b_transposed ? GemmAvx2T<true, true>(g) : GemmAvx2T<true, false>(g);
  } else {
    g.b_transposed ? GemmAvx2T<false, true>(g) : GemmAvx2T<false, false>(g);
  }
}
#else
// Never chosen off x86-64.
void GemmAvx2(const GemmArgs&) {}
void MirrorLowerAvx2(int, const double*, int, double*, int) {}
bool CholeskyPanelAvx2(int, int, int, const double*, int, double*, int) {
  return false;
}
#endif

}  // namespace riccati
}  // namespace ortholab
