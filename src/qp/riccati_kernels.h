// The sizes of the Riccati solver's Newton-system kernels. A kernel is
// identified by four dimensions of the reduced problem: nx, the kept
// inputs, and the rows and columns of the non-zero block of A. Fixed-size
// kernels (coefficient-based products with compile-time sizes) are compiled
// for the dimensions in FixedKernels; any other dimensions use the
// dynamic-size kernel, which gives the same answer up to rounding.
#pragma once

#include <Eigen/Core>
#include <tuple>
#include <utility>

namespace ortholab {
namespace riccati {

template <int NX, int NU, int NR, int NC, bool IdentityRows>
struct KernelShape {
  static constexpr int kNx = NX, kNu = NU, kNr = NR, kNc = NC;
  // Whether B's identity rows (see riccati_ipm.h) are skipped in B' P: it
  // pays only for the larger sizes.
  static constexpr bool kIdentityRows = IdentityRows;
  static bool Matches(int nx, int nu, int nr, int nc) {
    return nx == NX && nu == NU && nr == NR && nc == NC;
  }
};

using DynamicKernel = KernelShape<Eigen::Dynamic, Eigen::Dynamic,
                                  Eigen::Dynamic, Eigen::Dynamic, false>;

// The compiled fixed sizes (nx, nu, nr, nc, identity rows), each a few
// hundred kilobytes of code: add a row for another size worth it.
using FixedKernels = std::tuple<KernelShape<6, 2, 4, 4, false>,
                                KernelShape<21, 7, 14, 14, true>>;
constexpr int kFixedKernelCount = std::tuple_size_v<FixedKernels>;

// Kernel ids: 0 is the dynamic kernel, i + 1 the i-th row of FixedKernels.
template <int I = 0>
int FindKernel(int nx, int nu, int nr, int nc) {
  if constexpr (I == kFixedKernelCount) {
    return 0;
  } else {
    if (std::tuple_element_t<I, FixedKernels>::Matches(nx, nu, nr, nc)) {
      return I + 1;
    }
    return FindKernel<I + 1>(nx, nu, nr, nc);
  }
}

// Calls f(shape) with the KernelShape of kernel `id`.
template <int I = 0, class F>
decltype(auto) WithKernel(int id, F&& f) {
  if constexpr (I == kFixedKernelCount) {
    return f(DynamicKernel{});
  } else {
    if (id == I + 1) return f(std::tuple_element_t<I, FixedKernels>{});
    return WithKernel<I + 1>(id, std::forward<F>(f));
  }
}

inline bool KernelSkipsIdentityRows(int id) {
  return WithKernel(id, [](auto s) { return decltype(s)::kIdentityRows; });
}

}  // namespace riccati
}  // namespace ortholab
