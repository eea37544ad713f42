// The sizes of the Riccati solver's Newton-system kernels. A kernel is
// identified by four dimensions of the reduced problem (riccati_state.h,
// Dims): nx, the kept inputs nu_kept, and the rows and columns of the
// non-zero block of A. Fixed-size kernels (coefficient-based products with
// compile-time sizes) are compiled for the sizes n = 1 .. kMaxFixedSize of
// one family of shapes, and looked up by size in a table; any other
// dimensions use the dynamic-size kernel, which gives the same answer up to
// rounding.
//
// The family is the reduced shape of any n-input system of second order
// whose inputs are rates (u = the change of a held input, the solver's
// substitution): A's block couples the 2n states of the n second-order
// pairs (nr = nc = 2n), and B's other rows, one held-input state per kept
// input, are the identity (nx = nr + nu_kept = 3n), the rows the sweep may
// skip (riccati_ipm.h). A table over all four dimensions would be
// kMaxFixedSize^4 kernels of 10-30 kB of code each; other shapes take the
// dynamic kernel.
#pragma once

#include <Eigen/Core>
#include <array>
#include <utility>

namespace ortholab {
namespace riccati {

template <int NX, int NU, int NR, int NC, bool IdentityRows>
struct KernelShape {
  static constexpr int kNx = NX, kNu = NU, kNr = NR, kNc = NC;
  // Whether B's identity rows (see riccati_ipm.h) are skipped in B' P.
  static constexpr bool kIdentityRows = IdentityRows;
};

using DynamicKernel = KernelShape<Eigen::Dynamic, Eigen::Dynamic,
                                  Eigen::Dynamic, Eigen::Dynamic, false>;

// The largest size with a fixed kernel.
constexpr int kMaxFixedSize = 8;
// Skipping B's identity rows costs at sizes 1 and 2 (the split products
// cost more than the rows they save) and pays at 7; between, the
// difference is within the noise of docs/PERFORMANCE.md "Solver structure".
constexpr int kIdentityRowsFromSize = 4;
// The AVX2 + FMA sweep (riccati_factor.cc, SweepAvx2) from this size on;
// below it the AVX2 path runs the portable sweep (the same bits): at size
// 2 its small products' calls cost more than Eigen's inlined fixed-size
// code (2-joint QP median 82.6 against 77.4 us, docs/PERFORMANCE.md
// "Performance III: kernels").
constexpr int kAvx2SweepFromSize = 4;

struct KernelDims {
  int nx, nu, nr, nc;
  constexpr bool operator==(const KernelDims& o) const {
    return nx == o.nx && nu == o.nu && nr == o.nr && nc == o.nc;
  }
};

// The family's dimensions at size n.
constexpr KernelDims FamilyDims(int n) { return {3 * n, n, 2 * n, 2 * n}; }

// The fixed kernel of size n (1 .. kMaxFixedSize).
template <int N>
using FixedKernel =
    KernelShape<FamilyDims(N).nx, FamilyDims(N).nu, FamilyDims(N).nr,
                FamilyDims(N).nc, (N >= kIdentityRowsFromSize)>;

// Kernel ids: 0 is the dynamic kernel, n the fixed kernel of size n; the
// table holds the dimensions of each id.
constexpr std::array<KernelDims, kMaxFixedSize + 1> kKernelTable = [] {
  std::array<KernelDims, kMaxFixedSize + 1> t{};
  t[0] = {-1, -1, -1, -1};
  for (int n = 1; n <= kMaxFixedSize; ++n) t[n] = FamilyDims(n);
  return t;
}();

// The kernel for these dimensions: the table's row of the same size (the
// size is nu_kept), if that row has the same dimensions.
constexpr int FindKernel(int nx, int nu, int nr, int nc) {
  const int n = nu;
  if (n < 1 || n > kMaxFixedSize) return 0;
  return kKernelTable[n] == KernelDims{nx, nu, nr, nc} ? n : 0;
}

// Calls f(shape) with the KernelShape of kernel `id`.
template <int I = 1, class F>
decltype(auto) WithKernel(int id, F&& f) {
  if constexpr (I > kMaxFixedSize) {
    return f(DynamicKernel{});
  } else {
    if (id == I) return f(FixedKernel<I>{});
    return WithKernel<I + 1>(id, std::forward<F>(f));
  }
}

inline bool KernelSkipsIdentityRows(int id) {
  return WithKernel(id, [](auto s) { return decltype(s)::kIdentityRows; });
}

}  // namespace riccati
}  // namespace ortholab
