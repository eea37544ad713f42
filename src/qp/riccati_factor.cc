// The Riccati factorisation of the Newton system and its vector solves
// (riccati_ipm_impl.h): per stage, the Hessian in (x, a_kept) is assembled,
// the backward sweep factors it into P_k and [S'; L], the backward vector
// pass gives p_k, and the forward pass the step of (x, u, pi).
#include <algorithm>
#include <cmath>
#include <cstring>

#include "qp/dense_kernels.h"
#include "qp/riccati_ipm_impl.h"
#include "qp/riccati_kernels.h"

namespace ortholab {
namespace {

// In-place lower Cholesky of a small SPD block; false when not positive.
template <typename Block>
bool CholeskyLower(Block&& m) {
  const int n = static_cast<int>(m.rows());
  for (int j = 0; j < n; ++j) {
    double d = m(j, j);
    for (int l = 0; l < j; ++l) d -= m(j, l) * m(j, l);
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    const double ljj = std::sqrt(d);
    m(j, j) = ljj;
    const double inv = 1.0 / ljj;
    for (int i = j + 1; i < n; ++i) {
      double s = m(i, j);
      for (int l = 0; l < j; ++l) s -= m(i, l) * m(j, l);
      m(i, j) = s * inv;
    }
  }
  return true;
}

}  // namespace

void RiccatiIpmSolver::Impl::AssembleStage(int k, double* hd) {
  // Stage Hessian in (x, a_kept): base + barrier + Schur complement of the
  // eliminated inputs, into the nw x nw column-major buffer hd.
  const int nw = dim_.nw;
  // The whole base Hessian in one copy (it has hd's layout): the sweep
  // reads only the lower triangles of the x and the a blocks and the x
  // rows of the a columns; the S~ rows below the x block and the upper
  // triangles are never read, and the terms added to them below are
  // harmless. One copy beats a copy per column of the parts read.
  std::memcpy(hd, red_.H0[red_.h0[k]].data(), sizeof(double) * nw * nw);
  if (k < dim_.N) fac_.hv[k] = red_.hv0[k];
  for (int e = ineq_.stage_begin[k]; e < ineq_.stage_begin[k + 1]; ++e) {
    const Row& row = ineq_.rows[e];
    const double w = fac_.w[e];
    if (row.elim_slot >= 0) {
      fac_.hv[k](row.elim_slot) += w;
      continue;
    }
    for (int a = row.rz_begin; a < row.rz_end; ++a) {
      const double wa = w * ineq_.w_val[a];
      for (int b = row.rz_begin; b < row.rz_end; ++b) {
        hd[ineq_.w_idx[a] + ineq_.w_idx[b] * nw] += wa * ineq_.w_val[b];
      }
    }
  }
  if (k < dim_.N) {
    for (int s = 0; s < dim_.nu_elim; ++s) {
      const double inv = 1.0 / fac_.hv[k](s);
      for (int a = red_.sv_ptr[k][s]; a < red_.sv_ptr[k][s + 1]; ++a) {
        const double va = inv * red_.sv_val[k][a];
        for (int b = red_.sv_ptr[k][s]; b < red_.sv_ptr[k][s + 1]; ++b) {
          hd[red_.sv_idx[k][a] + red_.sv_idx[k][b] * nw] -=
              va * red_.sv_val[k][b];
        }
      }
    }
  }
}

bool RiccatiIpmSolver::Impl::FactorAll(int top) {
  // Backward Riccati sweep, each stage's Hessian assembled just before its
  // step (only its factor columns are kept), by the kernel chosen for the
  // problem's dimensions (riccati_kernels.h).
  if (top >= dim_.N) {
    AssembleStage(dim_.N, fac_.hk.data());
    fac_.P[dim_.N] = fac_.hk.topLeftCorner(dim_.nx, dim_.nx);
    top = dim_.N - 1;
  }
  structure_.factored_stages_total += top + 1;
  return riccati::WithKernel(red_.kernel, [this, top](auto s) {
    using S = decltype(s);
    return this->template Sweep<S::kNx, S::kNu, S::kNr, S::kNc>(top);
  });
}

// One template for the fixed-size kernels and the dynamic one (Eigen's
// Dynamic sizes): fixed sizes use coefficient-based (lazy) products, which
// beat the blocked GEMM at these sizes; dynamic sizes keep the GEMM.
// S' = L^{-1} (S + B' P A) is kept transposed in the top-right block of Hr
// (x rows, contiguous columns) for the vector passes.
template <int NX, int NU, int NR, int NC>
bool RiccatiIpmSolver::Impl::Sweep(int top) {
  constexpr bool kFixed = NX != Eigen::Dynamic;
  using MatXX = Eigen::Matrix<double, NX, NX>;
  using MatUX = Eigen::Matrix<double, NU, NX>;
  using MatXU = Eigen::Matrix<double, NX, NU>;
  using MatUU = Eigen::Matrix<double, NU, NU>;
  using MatRC = Eigen::Matrix<double, NR, NC>;
  using MatCR = Eigen::Matrix<double, NC, NR>;
  using MatCC = Eigen::Matrix<double, NC, NC>;
  using VecX = Eigen::Matrix<double, NX, 1>;
  using Stride = Eigen::OuterStride<>;
  const int nx = dim_.nx, nu = dim_.nu_kept, nr = dim_.a_rows, nc = dim_.a_cols,
            nw = dim_.nw;
  MatUX btp(nu, nx);
  MatXU pb(nx, nu), stc(nx, nu);
  MatRC ac(nr, nc), pa(nr, nc);
  MatCR act(nc, nr);
  double* hd = fac_.hk.data();
  // The AVX2 + FMA kernels for the fixed sizes from kAvx2SweepFromSize on
  // (the dynamic kernel keeps Eigen's on either path).
  if constexpr (kFixed && NU >= riccati::kAvx2SweepFromSize) {
    if (nr > 0 && opt_.isa == KernelIsa::kAvx2Fma) {
      return SweepAvx2(top, pb.data(), pa.data());
    }
  }
  for (int k = top; k >= 0; --k) {
    AssembleStage(k, hd);
    const Eigen::Map<const MatXX> p(fac_.P[k + 1].data(), nx, nx);
    const Eigen::Map<const MatXU> br(red_.Br[red_.ab[k]].data(), nx, nu);
    Eigen::Map<MatUU, 0, Stride> rb(hd + nx * nw + nx, nu, nu, Stride(nw));
    Eigen::Map<MatXU, 0, Stride> st(hd + nx * nw, nx, nu, Stride(nw));
    // P_{k+1} rdyn_k: the same in the predictor and the corrector pass.
    Eigen::Map<VecX>(vec_.prd[k].data(), nx).noalias() =
        p * Eigen::Map<const VecX>(res_.rdyn[k].data(), nx);
    if (nr > 0) {
      ac = red_.At[red_.ab[k]].template block<NR, NC>(dim_.a_row0, dim_.a_col0,
                                                      nr, nc);
      act = ac.transpose();
    }
    if constexpr (kFixed) {
      // Products in the orientations that vectorise best at these sizes
      // (measured): B'P as dot products, then its transpose P B.
      if (dim_.id_row0 >= 0) {
        // B = [B1; I] (rows of A's block; identity rows, A zero there):
        // B'P = B1' P[box rows] + P[identity rows], P symmetric.
        const auto b1 = br.template middleRows<NR>(dim_.a_row0, nr);
        btp.noalias() = b1.transpose().lazyProduct(
            p.template middleRows<NR>(dim_.a_row0, nr));
        btp += p.template middleRows<NU>(dim_.id_row0, nu);
        pb = btp.transpose();
        rb.noalias() += b1.transpose().lazyProduct(
            pb.template middleRows<NR>(dim_.a_row0, nr));
        rb += pb.template middleRows<NU>(dim_.id_row0, nu);
      } else {
        btp.noalias() = br.transpose().lazyProduct(p);
        pb = btp.transpose();
        rb.noalias() += br.transpose().lazyProduct(pb);
      }
      if (nr > 0) {
        Eigen::Map<MatCC, 0, Stride> hc(hd + dim_.a_col0 * nw + dim_.a_col0, nc,
                                        nc, Stride(nw));
        st.template middleRows<NC>(dim_.a_col0, nc).noalias() +=
            act.lazyProduct(pb.template middleRows<NR>(dim_.a_row0, nr));
        if (k > 0) {
          pa.noalias() =
              p.template block<NR, NR>(dim_.a_row0, dim_.a_row0, nr, nr)
                  .lazyProduct(ac);
          // Only the lower triangle: P_k is mirrored from it below.
          hc.template triangularView<Eigen::Lower>() += act.lazyProduct(pa);
        }
      }
    } else {
      pb.noalias() = p * br;
      rb.noalias() += br.transpose() * pb;
      if (nr > 0) {
        Eigen::Map<MatCC, 0, Stride> hc(hd + dim_.a_col0 * nw + dim_.a_col0, nc,
                                        nc, Stride(nw));
        st.middleRows(dim_.a_col0, nc).noalias() +=
            act * pb.middleRows(dim_.a_row0, nr);
        if (k > 0) {
          pa.noalias() = p.block(dim_.a_row0, dim_.a_row0, nr, nr) * ac;
          hc.noalias() += act * pa;
        }
      }
    }
    if (!CholeskyLower(rb)) return false;
    // st <- st L^{-T}, column by column (contiguous).
    for (int i = 0; i < nu; ++i) {
      for (int l = 0; l < i; ++l) st.col(i) -= rb(i, l) * st.col(l);
      st.col(i) *= 1.0 / rb(i, i);
    }
    if (k > 0) {
      Eigen::Map<MatXX> pk(fac_.P[k].data(), nx, nx);
      pk = Eigen::Map<const MatXX, 0, Stride>(hd, nx, nx, Stride(nw));
      if constexpr (kFixed) {
        stc = st;  // contiguous: the product vectorises
        pk.template triangularView<Eigen::Lower>() -=
            stc.lazyProduct(stc.transpose());
      } else {
        pk.template selfadjointView<Eigen::Lower>().rankUpdate(st, -1.0);
      }
      // Exactly symmetric: the lower triangle mirrored.
      pk.template triangularView<Eigen::StrictlyUpper>() = pk.transpose();
    }
    // Keep [S'; L] (the last nur columns) for the vector passes.
    fac_.SL[k] = fac_.hk.rightCols(nu);
  }
  return true;
}

// The fixed-size sweep on the AVX2 + FMA path (dense_kernels.h): every
// product by the register-blocked kernels, on stage matrices packed once
// per sweep (A's block and B's used rows transposed, so that each product
// streams columns), the Cholesky of R~ fused with S~' L^{-T} and written
// straight into [S'; L], and P_k's update done in the stage buffer and
// mirrored on the way out. pb (nx x nu) and pa (nr x nc) are scratch.
bool RiccatiIpmSolver::Impl::SweepAvx2(int top, double* pb, double* pa) {
  const int nx = dim_.nx, nu = dim_.nu_kept, nr = dim_.a_rows, nc = dim_.a_cols,
            nw = dim_.nw, r0 = dim_.a_row0, c0 = dim_.a_col0,
            id0 = dim_.id_row0;
  if (top < 0) return true;
  // B's rows in B'P B: those of A's row box when the others are the
  // identity, else all.
  const int nbr = id0 >= 0 ? nr : nx, b0 = id0 >= 0 ? r0 : 0;
  const int pack = nc * nr + nu * nbr;
  const int n_ab = red_.ab[top] + 1;  // ab grows with k
  if (static_cast<int>(packed_.size()) < n_ab * pack) {
    packed_.resize(n_ab * pack);
  }
  for (int a = 0; a < n_ab; ++a) {
    double* act = packed_.data() + a * pack;
    double* bt = act + nc * nr;
    const Eigen::MatrixXd& at = red_.At[a];
    const Eigen::MatrixXd& br = red_.Br[a];
    for (int i = 0; i < nr; ++i) {
      for (int j = 0; j < nc; ++j) act[j + i * nc] = at(r0 + i, c0 + j);
    }
    for (int i = 0; i < nbr; ++i) {
      for (int j = 0; j < nu; ++j) bt[j + i * nu] = br(b0 + i, j);
    }
  }
  double* hd = fac_.hk.data();
  double* st = hd + nx * nw;  // [S~'; R~]: the stage's last nu columns
  for (int k = top; k >= 0; --k) {
    AssembleStage(k, hd);
    const double* p = fac_.P[k + 1].data();
    const double* br = red_.Br[red_.ab[k]].data();
    const double* act = packed_.data() + red_.ab[k] * pack;
    const double* bt = act + nc * nr;
    // P_{k+1} rdyn_k: the same in the predictor and the corrector pass.
    double* prd = vec_.prd[k].data();
    riccati::GemmAvx2({nx, 1, nx, p, nx, res_.rdyn[k].data(), nx, false, prd,
                       nx, false, false, true});
    // P B: with B = [B1; I], P[:, box] B1 + P[:, identity rows].
    if (id0 >= 0) {
      std::memcpy(pb, p + id0 * nx, sizeof(double) * nx * nu);
      riccati::GemmAvx2({nx, nu, nr, p + r0 * nx, nx, br + r0, nx, false, pb,
                         nx, false, false});
      // R~ += (P B)[identity rows] (the lower triangle is read).
      for (int j = 0; j < nu; ++j) {
        for (int i = j; i < nu; ++i)
          st[nx + i + j * nw] += pb[id0 + i + j * nx];
      }
    } else {
      riccati::GemmAvx2(
          {nx, nu, nx, p, nx, br, nx, false, pb, nx, false, false, true});
    }
    // R~ += B1' (P B)[box rows], S~'[A's columns] += A_c' (P B)[box rows].
    riccati::GemmAvx2(
        {nu, nu, nbr, bt, nu, pb + b0, nx, false, st + nx, nw, false, true});
    riccati::GemmAvx2(
        {nc, nu, nr, act, nc, pb + r0, nx, false, st + c0, nw, false, false});
    if (k > 0) {
      // The x block's lower triangle += A_c' P[box, box] A_c.
      riccati::GemmAvx2({nr, nc, nr, p + r0 * (nx + 1), nx,
                         red_.At[red_.ab[k]].data() + r0 + c0 * nx, nx, false,
                         pa, nr, false, false, true});
      riccati::GemmAvx2({nc, nc, nr, act, nc, pa, nr, false, hd + c0 * nw + c0,
                         nw, false, true});
    }
    // [S'; L] = [S~' L^{-T}; chol(R~)], into the stage's factor.
    double* sl = fac_.SL[k].data();
    if (!riccati::CholeskyPanelAvx2(nw, nu, nx, st, nw, sl, nw)) return false;
    if (k > 0) {
      // P_k = H_x - S' S (lower, in the stage buffer), then mirrored.
      riccati::GemmAvx2({nx, nx, nu, sl, nw, sl, nw, true, hd, nw, true, true});
      riccati::MirrorLowerAvx2(nx, hd, nw, fac_.P[k].data(), nx);
    }
  }
  return true;
}

bool RiccatiIpmSolver::FactorLastSolve() { return impl_->FactorLastSolve(); }

void RiccatiIpmSolver::Impl::ComputeGradient(const std::vector<double>& rc_l,
                                             const std::vector<double>& rc_u) {
  for (size_t e = 0; e < ineq_.rows.size(); ++e) {
    const Row& row = ineq_.rows[e];
    double rho = 0.0;
    if (row.has_lo)
      rho += (rc_l[e] + it_.lam_lo[e] * res_.r_lo[e]) / it_.t_lo[e];
    if (row.has_up)
      rho -= (rc_u[e] + it_.lam_up[e] * res_.r_up[e]) / it_.t_up[e];
    vec_.rho[e] = rho;
  }
  GradientFromRho();
}

void RiccatiIpmSolver::Impl::GradientFromRho(int top) {
  // The x part is gathered in vec_.gw itself (the rows' x indices are
  // vec_.gw's); the rows of stage 0 touch only its inputs.
  const int last = std::min(top, dim_.N);
  for (int k = 0; k <= last; ++k) {
    if (k >= 1) {
      vec_.gw[k].head(dim_.nx) = res_.rx[k];
    } else {
      vec_.gw[k].head(dim_.nx).setZero();  // x_0 is fixed
    }
    if (k < dim_.N) vec_.gu[k] = res_.ru[k];
  }
  const size_t rows_end = ineq_.stage_begin[last + 1];
  for (size_t e = 0; e < rows_end; ++e) {
    const Row& row = ineq_.rows[e];
    const int k = row.stage;
    RowScatter(row, vec_.rho[e], &vec_.gw[k],
               k < dim_.N ? &vec_.gu[k] : &tmp_.u);
  }
  for (int k = 0; k <= last; ++k) {
    Eigen::VectorXd& g = vec_.gw[k];
    if (k == dim_.N) continue;
    for (const auto& [i, j] : red_.subs) g(j) -= vec_.gu[k](i);
    for (int r = 0; r < dim_.nu_kept; ++r)
      g(dim_.nx + r) = vec_.gu[k](red_.kept[r]);
    for (int s = 0; s < dim_.nu_elim; ++s) {
      const double c = vec_.gu[k](red_.elim[s]) / fac_.hv[k](s);
      for (int a = red_.sv_ptr[k][s]; a < red_.sv_ptr[k][s + 1]; ++a) {
        g(red_.sv_idx[k][a]) -= c * red_.sv_val[k][a];
      }
    }
  }
}

namespace {

// Eigen sends a fixed-size matrix-vector product with both sizes >= 8
// (EIGEN_CACHEFRIENDLY_PRODUCT_THRESHOLD) to its dynamic-size gemv kernel;
// the two below do the same arithmetic inline at fixed sizes, so their bits
// are those of `dst.noalias() += m * v` and `dst.noalias() += m' * v`.
constexpr bool UsesGemv(int rows, int depth) { return rows >= 8 && depth >= 8; }

// dst += m v, m column-major: per row, the products summed from zero in
// column order, then added to dst (the column-major gemv's order).
template <int R, int C, typename M, typename V, typename D>
inline void AddGemv(const M& m, const V& v, D&& dst) {
  Eigen::Matrix<double, R, 1> acc = Eigen::Matrix<double, R, 1>::Zero();
  for (int j = 0; j < C; ++j) acc += m.col(j) * v(j);
  dst += acc;
}

// dst += m' v, m column-major (m' row-major): per entry i, column i of m
// times v summed in two lanes (even and odd j, each from zero, as a 2-double
// packet), the lanes added, an odd last term added, then added to dst (the
// row-major gemv's order with SSE2 packets).
template <int R, int C, typename M, typename V, typename D>
inline void AddGemvTransposed(const M& m, const V& v, D&& dst) {
  for (int i = 0; i < C; ++i) {
    double even = 0.0, odd = 0.0;
    int j = 0;
    for (; j + 2 <= R; j += 2) {
      even += m(j, i) * v(j);
      odd += m(j + 1, i) * v(j + 1);
    }
    double c = even + odd;
    for (; j < R; ++j) c += m(j, i) * v(j);
    dst(i) += c;
  }
}

}  // namespace

void RiccatiIpmSolver::Impl::SolveVector(int top) {
  ++structure_.backward_passes_total;
  structure_.backward_stages_total += std::min(top + 1, dim_.N);
  riccati::WithKernel(red_.kernel, [this, top](auto s) {
    using S = decltype(s);
    this->template SolveVectorT<S::kNx, S::kNu, S::kNr, S::kNc>(top);
  });
}

template <int NX, int NU, int NR, int NC>
void RiccatiIpmSolver::Impl::SolveVectorT(int top) {
  using MatXU = Eigen::Matrix<double, NX, NU>;
  using MatUU = Eigen::Matrix<double, NU, NU>;
  using VecX = Eigen::Matrix<double, NX, 1>;
  using VecU = Eigen::Matrix<double, NU, 1>;
  using Stride = Eigen::OuterStride<>;
  const int nx = dim_.nx, nu = dim_.nu_kept, nr = dim_.a_rows, nc = dim_.a_cols,
            nw = dim_.nw;
  if (top >= dim_.N) vec_.p[dim_.N] = vec_.gw[dim_.N].head(dim_.nx);
  VecX pb(nx);
  for (int k = std::min(top, dim_.N - 1); k >= 0; --k) {
    const double* hd = fac_.SL[k].data();
    const Eigen::Map<const MatUU, 0, Stride> rb(hd + nx, nu, nu, Stride(nw));
    const Eigen::Map<const MatXU, 0, Stride> st(hd, nx, nu, Stride(nw));
    const Eigen::Map<const MatXU> br(red_.Br[red_.ab[k]].data(), nx, nu);
    const double* g = vec_.gw[k].data();
    pb = Eigen::Map<const VecX>(vec_.p[k + 1].data(), nx) +
         Eigen::Map<const VecX>(vec_.prd[k].data(), nx);
    Eigen::Map<VecU> rh(vec_.rht[k].data(), nu);
    rh = Eigen::Map<const VecU>(g + nx, nu);
    rh.noalias() += br.transpose() * pb;
    // rh <- L^{-1} rh, by columns: each entry takes its terms in the
    // same order as the row-wise sum (the same bits), but the updates of
    // the entries below are independent (and L's columns contiguous), so
    // only the divisions chain.
    for (int l = 0; l < nu; ++l) {
      const double v = rh(l) / rb(l, l);
      rh(l) = v;
      for (int i = l + 1; i < nu; ++i) rh(i) -= rb(i, l) * v;
    }
    if (k > 0) {
      Eigen::Map<VecX> pk(vec_.p[k].data(), nx);
      pk = Eigen::Map<const VecX>(g, nx);
      if (nr > 0) {
        const auto at = red_.At[red_.ab[k]].template block<NR, NC>(
            dim_.a_row0, dim_.a_col0, nr, nc);
        if constexpr (NX != Eigen::Dynamic && UsesGemv(NC, NR)) {
          AddGemvTransposed<NR, NC>(at,
                                    pb.template segment<NR>(dim_.a_row0, nr),
                                    pk.template segment<NC>(dim_.a_col0, nc));
        } else {
          pk.template segment<NC>(dim_.a_col0, nc).noalias() +=
              at.transpose() * pb.template segment<NR>(dim_.a_row0, nr);
        }
      }
      pk.noalias() -= st * rh;
    }
  }
}

void RiccatiIpmSolver::Impl::Forward(bool with_pi) {
  ++structure_.forward_passes_total;
  structure_.forward_stages_total += dim_.N;
  structure_.pi_passes_total += with_pi;
  riccati::WithKernel(red_.kernel, [this, with_pi](auto shape) {
    ForwardT<decltype(shape)::kNx, decltype(shape)::kNu, decltype(shape)::kNr,
             decltype(shape)::kNc>(0, dim_.N, with_pi);
  });
}

void RiccatiIpmSolver::Impl::ForwardStages(int begin, int end) {
  if (begin == 0) ++structure_.forward_passes_total;
  structure_.forward_stages_total += end - begin;
  riccati::WithKernel(red_.kernel, [this, begin, end](auto shape) {
    ForwardT<decltype(shape)::kNx, decltype(shape)::kNu, decltype(shape)::kNr,
             decltype(shape)::kNc>(begin, end, false);
  });
}

template <int NX, int NU, int NR, int NC>
void RiccatiIpmSolver::Impl::ForwardT(int begin, int end, bool with_pi) {
  using MatXU = Eigen::Matrix<double, NX, NU>;
  using MatUU = Eigen::Matrix<double, NU, NU>;
  using VecX = Eigen::Matrix<double, NX, 1>;
  using VecU = Eigen::Matrix<double, NU, 1>;
  using Stride = Eigen::OuterStride<>;
  const int nx = dim_.nx, nu = dim_.nu_kept, nr = dim_.a_rows, nc = dim_.a_cols,
            nw = dim_.nw;
  if (begin == 0) step_.x[0].setZero();
  for (int k = begin; k < end; ++k) {
    const double* hd = fac_.SL[k].data();
    const Eigen::Map<const MatUU, 0, Stride> rb(hd + nx, nu, nu, Stride(nw));
    const Eigen::Map<const MatXU, 0, Stride> st(hd, nx, nu, Stride(nw));
    const Eigen::Map<const MatXU> br(red_.Br[red_.ab[k]].data(), nx, nu);
    const Eigen::Map<const VecX> dxk(step_.x[k].data(), nx);
    Eigen::Map<VecU> a(vec_.da[k].data(), nu);
    a = Eigen::Map<const VecU>(vec_.rht[k].data(), nu);
    a.noalias() += st.transpose() * dxk;
    // a <- -L^{-T} a.
    for (int i = nu - 1; i >= 0; --i) {
      double v = a(i);
      for (int l = i + 1; l < nu; ++l) v -= rb(l, i) * a(l);
      a(i) = v / rb(i, i);
    }
    a = -a;
    Eigen::Map<VecX> dn(step_.x[k + 1].data(), nx);
    dn = Eigen::Map<const VecX>(res_.rdyn[k].data(), nx);
    dn.noalias() += br * a;
    if (nr > 0) {
      const auto ak = red_.At[red_.ab[k]].template block<NR, NC>(
          dim_.a_row0, dim_.a_col0, nr, nc);
      if constexpr (NX != Eigen::Dynamic && UsesGemv(NR, NC)) {
        AddGemv<NR, NC>(ak, dxk.template segment<NC>(dim_.a_col0, nc),
                        dn.template segment<NR>(dim_.a_row0, nr));
      } else {
        dn.template segment<NR>(dim_.a_row0, nr).noalias() +=
            ak * dxk.template segment<NC>(dim_.a_col0, nc);
      }
    }
    // Back to the original inputs.
    Eigen::VectorXd& du = step_.u[k];
    for (int r = 0; r < dim_.nu_kept; ++r) du(red_.kept[r]) = a(r);
    for (int s = 0; s < dim_.nu_elim; ++s) {
      double v = vec_.gu[k](red_.elim[s]);
      for (int e = red_.sv_ptr[k][s]; e < red_.sv_ptr[k][s + 1]; ++e) {
        v += red_.sv_val[k][e] * step_.x[k](red_.sv_idx[k][e]);
      }
      du(red_.elim[s]) = -v / fac_.hv[k](s);
    }
    for (const auto& [i, j] : red_.subs) du(i) -= step_.x[k](j);
  }
  if (with_pi) PiStepsT<NX>();
}

void RiccatiIpmSolver::Impl::PiSteps() {
  ++structure_.pi_passes_total;
  riccati::WithKernel(red_.kernel,
                      [this](auto shape) { PiStepsT<decltype(shape)::kNx>(); });
}

template <int NX>
void RiccatiIpmSolver::Impl::PiStepsT() {
  using MatXX = Eigen::Matrix<double, NX, NX>;
  using VecX = Eigen::Matrix<double, NX, 1>;
  const int nx = dim_.nx;
  for (int k = 0; k < dim_.N; ++k) {
    Eigen::Map<VecX> pin(step_.pi[k].data(), nx);
    pin = Eigen::Map<const VecX>(vec_.p[k + 1].data(), nx);
    const Eigen::Map<const MatXX> p(fac_.P[k + 1].data(), nx, nx);
    const Eigen::Map<const VecX> dx(step_.x[k + 1].data(), nx);
    if constexpr (NX != Eigen::Dynamic && UsesGemv(NX, NX)) {
      AddGemv<NX, NX>(p, dx, pin);
    } else {
      pin.noalias() += p * dx;
    }
  }
}

}  // namespace ortholab
