#include "qp/sparse_matrix.h"

#include <algorithm>
#include <cmath>

#if defined(__x86_64__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace ortholab {
namespace riccati {
namespace {

// The scalar row (the last of an odd box; every row without SSE2).
inline void RowOne(const double* m, int nr, int nc, const double* x, int i,
                   double* acc) {
  double s = 0.0;
  for (int j = 0; j < nc; ++j) {
    const double p = m[i + static_cast<size_t>(j) * nr] * x[j];
    s += p;
  }
  acc[i] = s;
}

// R registers of two rows each (rows i .. i + 2 R - 1): every row's sum
// from 0.0 over j in order, a product then a sum per term, as RowOne.
template <int R>
inline void RowBlock(const double* m, int nr, int nc, const double* x, int i,
                     double* acc) {
#if defined(__SSE2__)
  __m128d a[R];
  for (int r = 0; r < R; ++r) a[r] = _mm_setzero_pd();
  for (int j = 0; j < nc; ++j) {
    const __m128d xj = _mm_set1_pd(x[j]);
    const double* c = m + i + static_cast<size_t>(j) * nr;
    for (int r = 0; r < R; ++r) {
      a[r] = _mm_add_pd(a[r], _mm_mul_pd(_mm_loadu_pd(c + 2 * r), xj));
    }
  }
  for (int r = 0; r < R; ++r) _mm_storeu_pd(acc + i + 2 * r, a[r]);
#else
  for (int r = 0; r < 2 * R; ++r) RowOne(m, nr, nc, x, i + r, acc);
#endif
}

#if defined(__x86_64__)
// The same with R 256-bit registers of four rows each: AVX without FMA,
// so every term is the same rounded product and rounded sum as SSE2's.
template <int R>
__attribute__((target("avx"), always_inline)) inline void RowBlockAvx(
    const double* m, int nr, int nc, const double* x, int i, double* acc) {
  __m256d a[R];
  for (int r = 0; r < R; ++r) a[r] = _mm256_setzero_pd();
  for (int j = 0; j < nc; ++j) {
    const __m256d xj = _mm256_set1_pd(x[j]);
    const double* c = m + i + static_cast<size_t>(j) * nr;
    for (int r = 0; r < R; ++r) {
      a[r] = _mm256_add_pd(a[r], _mm256_mul_pd(_mm256_loadu_pd(c + 4 * r), xj));
    }
  }
  for (int r = 0; r < R; ++r) _mm256_storeu_pd(acc + i + 4 * r, a[r]);
}

// The rows in blocks of 16, 8 and 4; returns the first row left (fewer
// than 4 remain).
__attribute__((target("avx"))) int DenseRowsAvx(const double* m, int nr, int nc,
                                                const double* x, double* acc) {
  int i = 0;
  for (; i + 16 <= nr; i += 16) RowBlockAvx<4>(m, nr, nc, x, i, acc);
  if (i + 8 <= nr) {
    RowBlockAvx<2>(m, nr, nc, x, i, acc);
    i += 8;
  }
  if (i + 4 <= nr) {
    RowBlockAvx<1>(m, nr, nc, x, i, acc);
    i += 4;
  }
  return i;
}

// Whether this CPU runs AVX (read once; the same bits either way).
bool HasAvx() {
  static const bool avx = __builtin_cpu_supports("avx");
  return avx;
}
#endif

}  // namespace

bool DenseProduct(const double* m, int nr, int nc, const double* x,
                  double* acc) {
  int i = 0;
#if defined(__x86_64__)
  if (HasAvx()) i = DenseRowsAvx(m, nr, nc, x, acc);
#endif
  for (; i + 8 <= nr; i += 8) RowBlock<4>(m, nr, nc, x, i, acc);
  if (i + 4 <= nr) {
    RowBlock<2>(m, nr, nc, x, i, acc);
    i += 4;
  }
  if (i + 2 <= nr) {
    RowBlock<1>(m, nr, nc, x, i, acc);
    i += 2;
  }
  if (i < nr) RowOne(m, nr, nc, x, i, acc);
  bool nan = false;
  for (int r = 0; r < nr; ++r) nan |= acc[r] != acc[r];
  return !nan;
}

bool SparseMatrix::Assign(const Eigen::MatrixXd& m, int extra_rows,
                          int extra_cols, const double* tail) {
  const int m_rows = static_cast<int>(m.rows());
  const int m_cols = static_cast<int>(m.cols());
  rows = m_rows + extra_rows;
  cols = m_cols + extra_cols;
  col_ptr.assign(1, 0);
  row_idx.clear();
  cval.clear();
  bool finite = true;
  for (int j = 0; j < m_cols; ++j) {
    const double* c = m.data() + static_cast<size_t>(j) * m_rows;
    for (int i = 0; i < m_rows; ++i) {
      const double v = c[i];
      finite = finite && std::isfinite(v);
      if (v != 0.0) {
        row_idx.push_back(i);
        cval.push_back(v);
      }
    }
    col_ptr.push_back(static_cast<int>(row_idx.size()));
  }
  for (int j = 0; j < extra_cols; ++j) {
    const double v = tail != nullptr ? tail[j] : 0.0;
    finite = finite && std::isfinite(v);
    if (v != 0.0) {
      row_idx.push_back(m_rows + j);
      cval.push_back(v);
    }
    col_ptr.push_back(static_cast<int>(row_idx.size()));
  }
  // Rows from the columns (counting sort; column order kept per row).
  row_ptr.assign(rows + 1, 0);
  for (int i : row_idx) ++row_ptr[i + 1];
  for (int i = 0; i < rows; ++i) row_ptr[i + 1] += row_ptr[i];
  col_idx.resize(row_idx.size());
  rval.resize(row_idx.size());
  std::vector<int>& next = scratch;
  next.assign(row_ptr.begin(), row_ptr.end() - 1);
  for (int j = 0; j < cols; ++j) {
    for (int e = col_ptr[j]; e < col_ptr[j + 1]; ++e) {
      const int slot = next[row_idx[e]]++;
      col_idx[slot] = j;
      rval[slot] = cval[e];
    }
  }
  // The single-entry layouts (see one_per_row), from either compression.
  auto single = [](int n, const std::vector<int>& ptr,
                   const std::vector<int>& idx, const std::vector<double>& val,
                   std::vector<int>* one_idx, std::vector<double>* one_val) {
    one_idx->assign(n, -1);
    one_val->assign(n, 0.0);
    for (int i = 0; i < n; ++i) {
      const int count = ptr[i + 1] - ptr[i];
      if (count > 1) return false;
      if (count == 1) {
        (*one_idx)[i] = idx[ptr[i]];
        (*one_val)[i] = val[ptr[i]];
      }
    }
    return true;
  };
  one_per_row = single(rows, row_ptr, col_idx, rval, &one_ridx, &one_rval);
  one_per_col = single(cols, col_ptr, row_idx, cval, &one_cidx, &one_cval);
  // The dense box (see `dense`).
  dense = false;
  if (!one_per_row && !one_per_col && !row_idx.empty()) {
    int r0 = rows, r1 = -1, c0 = cols, c1 = -1;
    for (int j = 0; j < cols; ++j) {
      for (int e = col_ptr[j]; e < col_ptr[j + 1]; ++e) {
        r0 = std::min(r0, row_idx[e]);
        r1 = std::max(r1, row_idx[e]);
        c0 = std::min(c0, j);
        c1 = std::max(c1, j);
      }
    }
    const int nr = r1 - r0 + 1, nc = c1 - c0 + 1;
    if (nr <= kMaxBox && nc <= kMaxBox &&
        2 * row_idx.size() >= static_cast<size_t>(nr) * nc) {
      dense = true;
      box_r0 = r0;
      box_nr = nr;
      box_c0 = c0;
      box_nc = nc;
      box_col.assign(static_cast<size_t>(nr) * nc, 0.0);
      box_row.assign(static_cast<size_t>(nr) * nc, 0.0);
      for (int j = 0; j < cols; ++j) {
        for (int e = col_ptr[j]; e < col_ptr[j + 1]; ++e) {
          const int i = row_idx[e] - r0, c = j - c0;
          box_col[i + static_cast<size_t>(c) * nr] = cval[e];
          box_row[c + static_cast<size_t>(i) * nc] = cval[e];
        }
      }
    }
  }
  return finite;
}

}  // namespace riccati
}  // namespace ortholab
