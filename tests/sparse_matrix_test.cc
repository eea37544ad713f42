// The Riccati solver's compressed stage matrices (src/qp/sparse_matrix.h).
#include "qp/sparse_matrix.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <limits>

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

// The MPC's A and B (a dense block over the states and the previous
// torque, an identity below it) take the dense box; their products are
// the compressed loops' bits, signed zeros included, at a box height with
// every register block (8, 4, 2 and 1 rows: 15) and a box that does not
// start at row or column 0.
TEST(SparseMatrixTest, DenseBoxProductsMatchThePlainLoopBitForBit) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(15, 13);
  for (int i = 0; i < 10; ++i) {
    for (int j = 0; j < 13; ++j) {
      a(i, j) = (i + j) % 4 == 0 ? 0.0 : 0.1 * (i + 1) - 0.07 * j;
    }
  }
  for (int i = 10; i < 15; ++i) a(i, i - 2) = 1.0;
  riccati::SparseMatrix sp;
  ASSERT_TRUE(sp.Assign(a));
  EXPECT_TRUE(sp.dense);
  ExpectProductsBitwise(a, false, false);
  // A box from row 1 and column 2 to the last row and column but one.
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(7, 6);
  b.block(1, 2, 5, 3) << 1.0, -2.0, 0.5, 0.0, 3.0, -0.25, 4.0, 0.0, 1.5, -1.0,
      2.0, 0.75, 0.0, -3.5, 1.0;
  ASSERT_TRUE(sp.Assign(b));
  EXPECT_TRUE(sp.dense);
  EXPECT_EQ(sp.box_r0, 1);
  EXPECT_EQ(sp.box_c0, 2);
  ExpectProductsBitwise(b, false, false);
  // A matrix less than half full keeps the compressed loops.
  Eigen::MatrixXd thin = Eigen::MatrixXd::Zero(8, 8);
  thin(0, 0) = thin(0, 7) = thin(7, 0) = thin(7, 7) = thin(3, 3) = 1.0;
  ASSERT_TRUE(sp.Assign(thin));
  EXPECT_FALSE(sp.dense);
}

// An infinite x entry times a zero of the box is NaN where the compressed
// loops skip the zero: the dense box falls back to them, so rows without
// an entry in that column stay finite.
TEST(SparseMatrixTest, DenseBoxFallsBackOnNonFiniteInput) {
  Eigen::MatrixXd m(3, 3);
  m << 1.0, 2.0, 0.0, 3.0, 4.0, 5.0, 0.0, 6.0, 7.0;
  riccati::SparseMatrix sp;
  ASSERT_TRUE(sp.Assign(m));
  ASSERT_TRUE(sp.dense);
  Eigen::VectorXd x(3);
  x << 1.0, 1.0, std::numeric_limits<double>::infinity();
  Eigen::VectorXd y = Eigen::VectorXd::Zero(3);
  sp.MulAdd(x, &y);
  EXPECT_EQ(y(0), 3.0);
  EXPECT_EQ(y(1), std::numeric_limits<double>::infinity());
  Eigen::VectorXd xt(3);
  xt << std::numeric_limits<double>::infinity(), 1.0, 1.0;
  Eigen::VectorXd yt = Eigen::VectorXd::Zero(3);
  sp.MulTAdd(xt, &yt);
  EXPECT_EQ(yt(2), 12.0);
  EXPECT_EQ(yt(0), std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace ortholab
