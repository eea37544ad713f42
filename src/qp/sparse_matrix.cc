#include "qp/sparse_matrix.h"

#include <cmath>

namespace ortholab {
namespace riccati {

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
  return finite;
}

}  // namespace riccati
}  // namespace ortholab
