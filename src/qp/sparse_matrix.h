// A compressed copy of one stage matrix for the Riccati solver's residuals,
// stationarity checks and objective, which touch only its non-zeros (stage
// matrices of an MPC are mostly zero). Every product sums each row or
// column from 0.0 in index order, so its bits do not depend on the layout
// taken.
#pragma once

#include <Eigen/Dense>
#include <vector>

namespace ortholab {
namespace riccati {

// sum_{e in [b, end)} val[e] x[idx[e]], in order from 0.0.
inline double SparseDot(const int* idx, const double* val, int b, int end,
                        const double* x) {
  double s = 0.0;
  for (int e = b; e < end; ++e) s += val[e] * x[idx[e]];
  return s;
}

// The same for a row or column with at most one entry: idx[i] (-1: none).
inline double SingleDot(const int* idx, const double* val, int i,
                        const double* x) {
  double s = 0.0;
  if (idx[i] >= 0) s += val[i] * x[idx[i]];
  return s;
}

// acc[i] = sum_j m[i + j nr] x[j] (i < nr, j < nc), each from 0.0 in j
// order with a rounded product and a rounded sum per term (no fused
// multiply-add), in vector registers over blocks of rows (sparse_matrix.cc).
// False when an acc[i] is NaN.
bool DenseProduct(const double* m, int nr, int nc, const double* x,
                  double* acc);

// Compressed by columns and by rows, by single entries where every row
// (column) has at most one, and dense over the non-zeros' bounding box
// where that box is at least half full.
struct SparseMatrix {
  int rows = 0, cols = 0;
  // Compressed columns (for M' x) and compressed rows (for M x): both
  // accumulate in a register, never through a stored y.
  std::vector<int> col_ptr, row_idx, row_ptr, col_idx;
  std::vector<double> cval, rval;

  // M = [m 0; 0 diag(tail)] with extra_rows more rows and extra_cols more
  // columns than m; tail (extra_cols entries, may be null) is the diagonal
  // of the added block. False when an entry is not finite.
  bool Assign(const Eigen::MatrixXd& m, int extra_rows = 0, int extra_cols = 0,
              const double* tail = nullptr);
  // At most one entry in every row (every column): the products take the
  // entry straight from one_r* (one_c*; index -1: empty), in the same
  // arithmetic as the general loops (a sum from 0.0, then added), so the
  // bits are the same.
  bool one_per_row = false, one_per_col = false;
  std::vector<int> one_ridx, one_cidx;
  std::vector<double> one_rval, one_cval;
  // The bounding box of the non-zeros (rows box_r0 .. box_r0 + box_nr - 1,
  // columns box_c0 .. box_c0 + box_nc - 1), column-major in box_col and
  // transposed in box_row, when it is at least half full and at most
  // kMaxBox on a side (a general matrix only). Its products add the zero
  // entries' terms too: with a finite x each is a signed zero added to a
  // sum that is never -0.0 (the sum starts at +0.0, and an exact zero sum
  // rounds to +0.0), so the bits are the compressed loops'. A NaN (from
  // 0 * inf) makes the product fall back to the compressed loops.
  static constexpr int kMaxBox = 64;
  bool dense = false;
  int box_r0 = 0, box_nr = 0, box_c0 = 0, box_nc = 0;
  std::vector<double> box_col, box_row;

  // y += M x.
  void MulAdd(const Eigen::VectorXd& x, Eigen::VectorXd* y) const {
    if (one_per_row) {
      for (int i = 0; i < rows; ++i) {
        (*y)(i) += SingleDot(one_ridx.data(), one_rval.data(), i, x.data());
      }
      return;
    }
    if (dense && BoxAdd(box_col.data(), box_nr, box_nc, x.data() + box_c0,
                        box_r0, y->data(), rows)) {
      return;
    }
    for (int i = 0; i < rows; ++i) {
      (*y)(i) += SparseDot(col_idx.data(), rval.data(), row_ptr[i],
                           row_ptr[i + 1], x.data());
    }
  }
  // y += M' x.
  void MulTAdd(const Eigen::VectorXd& x, Eigen::VectorXd* y) const {
    if (one_per_col) {
      for (int j = 0; j < cols; ++j) {
        (*y)(j) += SingleDot(one_cidx.data(), one_cval.data(), j, x.data());
      }
      return;
    }
    if (dense && BoxAdd(box_row.data(), box_nc, box_nr, x.data() + box_r0,
                        box_c0, y->data(), cols)) {
      return;
    }
    for (int j = 0; j < cols; ++j) {
      (*y)(j) += SparseDot(row_idx.data(), cval.data(), col_ptr[j],
                           col_ptr[j + 1], x.data());
    }
  }
  // y' M x.
  double Bilinear(const Eigen::VectorXd& y, const Eigen::VectorXd& x) const {
    double f = 0.0;
    if (one_per_col) {
      for (int j = 0; j < cols; ++j) {
        f += SingleDot(one_cidx.data(), one_cval.data(), j, y.data()) * x(j);
      }
      return f;
    }
    for (int j = 0; j < cols; ++j) {
      const double s = SparseDot(row_idx.data(), cval.data(), col_ptr[j],
                                 col_ptr[j + 1], y.data());
      f += s * x(j);
    }
    return f;
  }

 private:
  // y[i] += (the box product)[i - y0] for the box's n outputs from y0, and
  // += 0.0 (the compressed loops' empty sums) for the other of the n_y;
  // false (y untouched) when the box product has a NaN.
  static bool BoxAdd(const double* m, int n, int depth, const double* x, int y0,
                     double* y, int n_y) {
    double acc[kMaxBox];
    if (!DenseProduct(m, n, depth, x, acc)) return false;
    for (int i = 0; i < y0; ++i) y[i] += 0.0;
    for (int i = 0; i < n; ++i) y[y0 + i] += acc[i];
    for (int i = y0 + n; i < n_y; ++i) y[i] += 0.0;
    return true;
  }
  std::vector<int> scratch;
};

}  // namespace riccati
}  // namespace ortholab
