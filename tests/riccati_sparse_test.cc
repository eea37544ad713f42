// The compressed stage matrices of the Riccati solver (riccati_ipm_impl.h,
// riccati_structure.cc): products over a dense box against the compressed
// loops.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "qp/riccati_ipm_impl.h"

namespace ortholab {
namespace {

// y += M x and y += M' x through the compressed loops, written out: each
// sum over the non-zeros in ascending index order.
void NaiveMulAdd(const Eigen::MatrixXd& m, const Eigen::VectorXd& x,
                 Eigen::VectorXd* y) {
  for (int i = 0; i < m.rows(); ++i) {
    double s = 0.0;
    for (int j = 0; j < m.cols(); ++j) {
      if (m(i, j) != 0.0) s += m(i, j) * x(j);
    }
    (*y)(i) += s;
  }
}

void NaiveMulTAdd(const Eigen::MatrixXd& m, const Eigen::VectorXd& x,
                  Eigen::VectorXd* y) {
  for (int j = 0; j < m.cols(); ++j) {
    double s = 0.0;
    for (int i = 0; i < m.rows(); ++i) {
      if (m(i, j) != 0.0) s += m(i, j) * x(i);
    }
    (*y)(j) += s;
  }
}

// A matrix whose non-zeros fill a box dense enough for the dense path
// gives bit for bit the compressed loops' products, with -0.0 entries in y
// outside the box handled as they are (+0 added), and sparse ones keep the
// compressed path.
TEST(SparseMatrixTest, DenseBoxProductsMatchTheCompressedLoopsBitForBit) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::uniform_int_distribution<int> keep(0, 9);
  struct Case {
    int rows, cols, r0, nr, c0, nc, density;  // density: non-zeros in 10
  };
  for (const Case& c :
       {Case{21, 21, 0, 14, 0, 21, 9}, Case{21, 7, 0, 21, 0, 7, 7},
        Case{9, 12, 3, 5, 2, 8, 6}, Case{10, 10, 0, 10, 0, 10, 1}}) {
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(c.rows, c.cols);
    for (int j = c.c0; j < c.c0 + c.nc; ++j) {
      for (int i = c.r0; i < c.r0 + c.nr; ++i) {
        if (keep(rng) < c.density) m(i, j) = u(rng);
      }
    }
    riccati::SparseMatrix sm;
    ASSERT_TRUE(sm.Assign(m));
    EXPECT_EQ(sm.dense(), c.density >= 5) << c.rows << "x" << c.cols;
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::VectorXd xc(c.cols), xr(c.rows), y0(c.rows), t0(c.cols);
      for (int j = 0; j < c.cols; ++j) xc(j) = u(rng);
      for (int i = 0; i < c.rows; ++i) xr(i) = u(rng);
      for (int i = 0; i < c.rows; ++i) y0(i) = i % 3 == 0 ? -0.0 : u(rng);
      for (int j = 0; j < c.cols; ++j) t0(j) = j % 3 == 0 ? -0.0 : u(rng);
      Eigen::VectorXd y = y0, y_ref = y0, t = t0, t_ref = t0;
      sm.MulAdd(xc, &y);
      NaiveMulAdd(m, xc, &y_ref);
      sm.MulTAdd(xr, &t);
      NaiveMulTAdd(m, xr, &t_ref);
      for (int i = 0; i < c.rows; ++i) {
        EXPECT_EQ(std::signbit(y(i)), std::signbit(y_ref(i)));
        EXPECT_EQ(y(i), y_ref(i)) << "row " << i;
      }
      for (int j = 0; j < c.cols; ++j) {
        EXPECT_EQ(std::signbit(t(j)), std::signbit(t_ref(j)));
        EXPECT_EQ(t(j), t_ref(j)) << "column " << j;
      }
    }
  }
}

}  // namespace
}  // namespace ortholab
