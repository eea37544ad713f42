// The AVX2 + FMA products of the Riccati sweep (src/qp/dense_kernels.h)
// against plain loops, at the sweep's sizes (rows not a multiple of 4,
// column blocks of 1 .. 4), with B stored or transposed, adding or
// subtracting, the full block or its lower part.
#include "qp/dense_kernels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "qp/kernel_isa.h"

namespace ortholab {
namespace {

using riccati::GemmArgs;

TEST(DenseKernelsTest, GemmMatchesPlainLoops) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "no AVX2 with FMA";
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  struct Shape {
    int m, n, k;
  };
  for (const Shape& s : {Shape{21, 21, 7},
                         {14, 14, 14},
                         {14, 7, 14},
                         {6, 6, 2},
                         {4, 2, 4},
                         {1, 3, 5},
                         {5, 1, 1}}) {
    for (int variant = 0; variant < 8; ++variant) {
      const bool bt = variant & 1, sub = variant & 2, lower = variant & 4;
      if (lower && s.m != s.n) continue;
      const int lda = s.m + 3, ldb = (bt ? s.n : s.k) + 1, ldc = s.m + 2;
      std::vector<double> a(lda * s.k), b(ldb * (bt ? s.k : s.n)), c(ldc * s.n);
      for (double& v : a) v = u(rng);
      for (double& v : b) v = u(rng);
      for (double& v : c) v = u(rng);
      std::vector<double> ref = c;
      for (int j = 0; j < s.n; ++j) {
        for (int i = 0; i < s.m; ++i) {
          double sum = 0.0;
          for (int l = 0; l < s.k; ++l) {
            sum += a[i + l * lda] * (bt ? b[j + l * ldb] : b[l + j * ldb]);
          }
          ref[i + j * ldc] += sub ? -sum : sum;
        }
      }
      std::vector<double> out = c;
      riccati::GemmAvx2({s.m, s.n, s.k, a.data(), lda, b.data(), ldb, bt,
                         out.data(), ldc, sub, lower});
      for (int j = 0; j < s.n; ++j) {
        for (int i = 0; i < ldc; ++i) {
          const double got = out[i + j * ldc];
          if (i >= s.m) {
            // Past the edge (padding): never written.
            EXPECT_EQ(got, c[i + j * ldc]) << i << "," << j;
          } else if (!lower || i >= j) {
            EXPECT_NEAR(got, ref[i + j * ldc], 1e-13 * s.k)
                << s.m << "x" << s.n << "x" << s.k << " variant " << variant
                << " at " << i << "," << j;
          }
        }
      }
    }
  }
}

// Each element is C's value with k fused multiply-adds in the order of l
// (whatever the register blocking: blocks of 8 and of 4 rows), so the
// AVX2 path's bits depend only on the inputs: the same as std::fma in
// that order, at row counts around the blocks' edges.
TEST(DenseKernelsTest, GemmIsFusedMultiplyAddsInOrder) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "no AVX2 with FMA";
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int m : {1, 3, 4, 5, 7, 8, 9, 12, 13, 14, 21}) {
    for (int variant = 0; variant < 8; ++variant) {
      const bool bt = variant & 1, sub = variant & 2, lower = variant & 4;
      const int n = lower ? m : 6, k = 9;
      const int lda = m + 1, ldb = (bt ? n : k) + 2, ldc = m + 3;
      std::vector<double> a(lda * k), b(ldb * (bt ? k : n)), c(ldc * n);
      for (double& v : a) v = u(rng);
      for (double& v : b) v = u(rng);
      for (double& v : c) v = u(rng);
      std::vector<double> out = c;
      riccati::GemmAvx2({m, n, k, a.data(), lda, b.data(), ldb, bt, out.data(),
                         ldc, sub, lower});
      // With overwrite, the bits of C zeroed first (whatever C held).
      std::vector<double> zeroed(c.size(), 0.0), over = c;
      riccati::GemmAvx2({m, n, k, a.data(), lda, b.data(), ldb, bt,
                         zeroed.data(), ldc, sub, lower});
      riccati::GemmAvx2({m, n, k, a.data(), lda, b.data(), ldb, bt, over.data(),
                         ldc, sub, lower, true});
      for (int j = 0; j < n; ++j) {
        for (int i = lower ? j : 0; i < m; ++i) {
          EXPECT_EQ(over[i + j * ldc], zeroed[i + j * ldc])
              << "overwrite " << m << "x" << n << " variant " << variant;
        }
      }
      for (int j = 0; j < n; ++j) {
        for (int i = lower ? j : 0; i < m; ++i) {
          double acc = c[i + j * ldc];
          for (int l = 0; l < k; ++l) {
            const double bv = bt ? b[j + l * ldb] : b[l + j * ldb];
            acc = std::fma(sub ? -a[i + l * lda] : a[i + l * lda], bv, acc);
          }
          EXPECT_EQ(out[i + j * ldc], acc)
              << m << "x" << n << " variant " << variant << " at " << i << ","
              << j;
        }
      }
    }
  }
}

// The fused Cholesky with triangular solve: each column is the input's
// less the earlier output columns times L(j, l) by fused multiply-adds in
// the order of l, scaled by 1 / L(j, j) (the diagonal its square root), so
// std::fma in that order gives its bits; and the result is the Cholesky
// factor of the SPD block and X with X L' = the other rows. Panels of the
// sweep's shapes (rows 4 n, block last) and others (block first or in the
// middle, rows not a multiple of 4), in place and not.
TEST(DenseKernelsTest, CholeskyPanelIsTheFactorAndTheSolve) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "no AVX2 with FMA";
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  struct Panel {
    int m, n, off;
  };
  for (const Panel& s : {Panel{28, 7, 21},
                         {8, 2, 6},
                         {4, 1, 3},
                         {12, 3, 9},
                         {7, 3, 0},
                         {13, 5, 4},
                         {30, 8, 22}}) {
    for (const bool in_place : {false, true}) {
      const int lda = s.m + 2, ldo = in_place ? lda : s.m + 1;
      std::vector<double> in(lda * s.n);
      for (double& v : in) v = u(rng);
      // The block: M M' + n I.
      std::vector<double> mm(s.n * s.n);
      for (double& v : mm) v = u(rng);
      for (int j = 0; j < s.n; ++j) {
        for (int i = 0; i < s.n; ++i) {
          double v = i == j ? s.n : 0.0;
          for (int l = 0; l < s.n; ++l) v += mm[i + l * s.n] * mm[j + l * s.n];
          in[s.off + i + j * lda] = v;
        }
      }
      // Reference: the documented operations with std::fma.
      std::vector<double> ref(s.m * s.n);
      for (int j = 0; j < s.n; ++j) {
        for (int i = 0; i < s.m; ++i) {
          double acc = in[i + j * lda];
          for (int l = 0; l < j; ++l) {
            acc = std::fma(-ref[i + l * s.m], ref[s.off + j + l * s.m], acc);
          }
          ref[i + j * s.m] = acc;
        }
        const double ljj = std::sqrt(ref[s.off + j + j * s.m]);
        const double inv = 1.0 / ljj;
        for (int i = 0; i < s.m; ++i) ref[i + j * s.m] *= inv;
        ref[s.off + j + j * s.m] = ljj;
      }
      const std::vector<double> orig = in;
      std::vector<double> out_buf(ldo * s.n, -7.0);
      double* out = in_place ? in.data() : out_buf.data();
      ASSERT_TRUE(riccati::CholeskyPanelAvx2(s.m, s.n, s.off, in.data(), lda,
                                             out, ldo));
      auto is_upper = [&](int i, int j) { return i >= s.off && i < s.off + j; };
      for (int j = 0; j < s.n; ++j) {
        for (int i = 0; i < s.m; ++i) {
          if (is_upper(i, j)) continue;
          EXPECT_EQ(out[i + j * ldo], ref[i + j * s.m])
              << s.m << "x" << s.n << " at " << i << "," << j;
        }
        // Past the panel's rows: never written.
        for (int i = s.m; i < ldo; ++i) {
          EXPECT_EQ(out[i + j * ldo], in_place ? orig[i + j * lda] : -7.0);
        }
      }
      // L L' is the block and X L' the other rows (plain arithmetic).
      auto l_at = [&](int i, int j) {
        return i < j ? 0.0 : out[s.off + i + j * ldo];
      };
      for (int i = 0; i < s.m; ++i) {
        const bool block = i >= s.off && i < s.off + s.n;
        for (int j = 0; j < s.n; ++j) {
          if (block && i - s.off < j) continue;
          double v = 0.0;
          for (int l = 0; l <= j; ++l) {
            v += (block ? l_at(i - s.off, l) : out[i + l * ldo]) * l_at(j, l);
          }
          EXPECT_NEAR(v, orig[i + j * lda], 1e-12 * s.n)
              << s.m << "x" << s.n << " at " << i << "," << j;
        }
      }
    }
  }
  // A block that is not positive definite: false.
  std::vector<double> bad = {1.0, 2.0, 2.0, 1.0};
  EXPECT_FALSE(
      riccati::CholeskyPanelAvx2(2, 2, 0, bad.data(), 2, bad.data(), 2));
}

// The mirror of a lower triangle (P_k's on the AVX2 path): exactly the
// plain loops' copy, at sizes around the 4 x 4 blocks' edges, the strict
// upper triangle of the input never read and nothing past n written.
TEST(DenseKernelsTest, MirrorLowerCopiesTheLowerTriangle) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "no AVX2 with FMA";
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n : {1, 3, 4, 5, 8, 9, 12, 15, 21, 24}) {
    const int ldi = n + 7, ldo = n + 2;
    std::vector<double> in(ldi * n), out(ldo * n, -7.0);
    for (double& v : in) v = u(rng);
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < j; ++i) in[i + j * ldi] = std::nan("");
    }
    riccati::MirrorLowerAvx2(n, in.data(), ldi, out.data(), ldo);
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < ldo; ++i) {
        const double want = i >= n   ? -7.0
                            : i >= j ? in[i + j * ldi]
                                     : in[j + i * ldi];
        EXPECT_EQ(out[i + j * ldo], want)
            << "n=" << n << " at " << i << "," << j;
      }
    }
  }
}

}  // namespace
}  // namespace ortholab
