// The Riccati solver's compressed stage matrices (src/qp/sparse_matrix.h).
#include "qp/sparse_matrix.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>

namespace ortholab {
namespace {

// The compressed products against the plain loop they stand for (per row,
// a sum from 0.0 over the non-zeros in column order, then added), bit for
// bit: a matrix with at most one entry per row and column (the MPC's Q, R
// and S) takes the single-entry path, a general one the compressed loops.
// Signed zeros in x and y and an empty row and column are where a
// shortcut would round differently.
void ExpectProductsBitwise(const Eigen::MatrixXd& m, bool one_per_row,
                           bool one_per_col) {
  riccati::SparseMatrix sp;
  ASSERT_TRUE(sp.Assign(m));
  EXPECT_EQ(sp.one_per_row, one_per_row);
  EXPECT_EQ(sp.one_per_col, one_per_col);
  const int r = static_cast<int>(m.rows()), c = static_cast<int>(m.cols());
  Eigen::VectorXd xc(c), xr(r), y0r(r), y0c(c);
  for (int j = 0; j < c; ++j) xc(j) = j % 3 == 0 ? -0.0 : 0.3 * j - 1.1;
  for (int i = 0; i < r; ++i) xr(i) = i % 2 == 0 ? -0.0 : 1.7 - 0.2 * i;
  for (int i = 0; i < r; ++i) y0r(i) = i % 2 == 0 ? -0.0 : 0.1 * i;
  for (int j = 0; j < c; ++j) y0c(j) = j % 2 == 1 ? -0.0 : -0.4 * j;
  auto bits = [](double v) {
    uint64_t b;
    std::memcpy(&b, &v, sizeof b);
    return b;
  };
  Eigen::VectorXd y = y0r;
  sp.MulAdd(xc, &y);
  for (int i = 0; i < r; ++i) {
    double s = 0.0;
    for (int j = 0; j < c; ++j) {
      if (m(i, j) != 0.0) s += m(i, j) * xc(j);
    }
    EXPECT_EQ(bits(y(i)), bits(y0r(i) + s)) << "M x, row " << i;
  }
  y = y0c;
  sp.MulTAdd(xr, &y);
  double f_ref = 0.0;
  for (int j = 0; j < c; ++j) {
    double s = 0.0;
    for (int i = 0; i < r; ++i) {
      if (m(i, j) != 0.0) s += m(i, j) * xr(i);
    }
    EXPECT_EQ(bits(y(j)), bits(y0c(j) + s)) << "M' x, column " << j;
    f_ref += s * xc(j);
  }
  EXPECT_EQ(bits(sp.Bilinear(xr, xc)), bits(f_ref));
}

TEST(SparseMatrixTest, ProductsMatchThePlainLoopBitForBit) {
  // One entry per row and column, one row and one column empty, a
  // negative entry.
  Eigen::MatrixXd single = Eigen::MatrixXd::Zero(5, 4);
  single(0, 2) = 2.5;
  single(1, 0) = -3.0;
  single(3, 1) = 0.7;
  single(4, 3) = 1e-9;
  ExpectProductsBitwise(single, true, true);
  // One entry per column only, and a dense block.
  Eigen::MatrixXd per_col = single;
  per_col(2, 2) = 0.0;
  per_col(2, 0) = 4.0;
  per_col(1, 0) = 0.0;
  per_col(0, 1) = 0.5;
  per_col(3, 1) = 0.0;
  ExpectProductsBitwise(per_col, false, true);
  Eigen::MatrixXd general = Eigen::MatrixXd::Zero(6, 6);
  general.topLeftCorner(4, 4) << 1.0, -0.5, 0.25, 0.0, 0.1, 1.0, -0.3, 0.2, 0.0,
      0.4, 1.0, -0.6, 0.9, 0.0, 0.05, 1.0;
  general(4, 4) = general(5, 5) = 1.0;
  ExpectProductsBitwise(general, false, false);
}

}  // namespace
}  // namespace ortholab
