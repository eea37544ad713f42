// The Riccati factorisation of the Newton system and its vector solves
// (riccati_ipm_impl.h): per stage, the Hessian in (x, a_kept) is assembled,
// the backward sweep factors it into P_k and [S'; L], the backward vector
// pass gives p_k, and the forward pass the step of (x, u, pi).
#include <cmath>
#include <cstring>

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
  const int nw = nw_, nx = nx_;
  const double* h0 = H0_[h0_[k]].data();
  if (k == N_) {
    Eigen::Map<Eigen::MatrixXd>(hd, nw, nw) = H0_[h0_[k]];
  } else {
    // Only what the sweep reads: the lower triangles of the x and the a
    // blocks and the x rows of the a columns (the S~ rows below the x block
    // and the upper triangles are never read, and the terms added to them
    // below are harmless).
    for (int j = 0; j < nx; ++j) {
      std::memcpy(hd + j * nw + j, h0 + j * nw + j, sizeof(double) * (nx - j));
    }
    for (int j = nx; j < nw; ++j) {
      std::memcpy(hd + j * nw, h0 + j * nw, sizeof(double) * nx);
      std::memcpy(hd + j * nw + j, h0 + j * nw + j, sizeof(double) * (nw - j));
    }
  }
  if (k < N_) hv_[k] = hv0_[k];
  for (int e = row_begin_[k]; e < row_begin_[k + 1]; ++e) {
    const Row& row = rows_[e];
    const double w = w_[e];
    if (row.elim_slot >= 0) {
      hv_[k](row.elim_slot) += w;
      continue;
    }
    for (int a = row.rz_begin; a < row.rz_end; ++a) {
      const double wa = w * rz_val_[a];
      for (int b = row.rz_begin; b < row.rz_end; ++b) {
        hd[rz_idx_[a] + rz_idx_[b] * nw] += wa * rz_val_[b];
      }
    }
  }
  if (k < N_) {
    for (int s = 0; s < nel_; ++s) {
      const double inv = 1.0 / hv_[k](s);
      for (int a = sv_ptr_[k][s]; a < sv_ptr_[k][s + 1]; ++a) {
        const double va = inv * sv_val_[k][a];
        for (int b = sv_ptr_[k][s]; b < sv_ptr_[k][s + 1]; ++b) {
          hd[sv_idx_[k][a] + sv_idx_[k][b] * nw] -= va * sv_val_[k][b];
        }
      }
    }
  }
}

bool RiccatiIpmSolver::Impl::FactorAll() {
  // Backward Riccati sweep, each stage's Hessian assembled just before its
  // step (only its factor columns are kept), by the kernel chosen for the
  // problem's dimensions (riccati_kernels.h).
  AssembleStage(N_, hk_.data());
  P_[N_] = hk_.topLeftCorner(nx_, nx_);
  return riccati::WithKernel(kernel_, [this](auto s) {
    using S = decltype(s);
    return this->template Sweep<S::kNx, S::kNu, S::kNr, S::kNc>();
  });
}

// One template for the fixed-size kernels and the dynamic one (Eigen's
// Dynamic sizes): fixed sizes use coefficient-based (lazy) products, which
// beat the blocked GEMM at these sizes; dynamic sizes keep the GEMM.
// S' = L^{-1} (S + B' P A) is kept transposed in the top-right block of Hr
// (x rows, contiguous columns) for the vector passes.
template <int NX, int NU, int NR, int NC>
bool RiccatiIpmSolver::Impl::Sweep() {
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
  const int nx = nx_, nu = nur_, nr = nr_, nc = nc_, nw = nw_;
  MatUX btp(nu, nx);
  MatXU pb(nx, nu), stc(nx, nu);
  MatRC ac(nr, nc), pa(nr, nc);
  MatCR act(nc, nr);
  double* hd = hk_.data();
  for (int k = N_ - 1; k >= 0; --k) {
    AssembleStage(k, hd);
    const Eigen::Map<const MatXX> p(P_[k + 1].data(), nx, nx);
    const Eigen::Map<const MatXU> br(Br_[ab_[k]].data(), nx, nu);
    Eigen::Map<MatUU, 0, Stride> rb(hd + nx * nw + nx, nu, nu, Stride(nw));
    Eigen::Map<MatXU, 0, Stride> st(hd + nx * nw, nx, nu, Stride(nw));
    // P_{k+1} rdyn_k: the same in the predictor and the corrector pass.
    Eigen::Map<VecX>(prd_[k].data(), nx).noalias() =
        p * Eigen::Map<const VecX>(rdyn_[k].data(), nx);
    if (nr > 0) {
      ac = At_[ab_[k]].template block<NR, NC>(r0_, c0_, nr, nc);
      act = ac.transpose();
    }
    if constexpr (kFixed) {
      // Products in the orientations that vectorise best at these sizes
      // (measured): B'P as dot products, then its transpose P B.
      if (id0_ >= 0) {
        // B = [B1; I] (rows of A's block; identity rows, A zero there):
        // B'P = B1' P[box rows] + P[identity rows], P symmetric.
        const auto b1 = br.template middleRows<NR>(r0_, nr);
        btp.noalias() =
            b1.transpose().lazyProduct(p.template middleRows<NR>(r0_, nr));
        btp += p.template middleRows<NU>(id0_, nu);
        pb = btp.transpose();
        rb.noalias() +=
            b1.transpose().lazyProduct(pb.template middleRows<NR>(r0_, nr));
        rb += pb.template middleRows<NU>(id0_, nu);
      } else {
        btp.noalias() = br.transpose().lazyProduct(p);
        pb = btp.transpose();
        rb.noalias() += br.transpose().lazyProduct(pb);
      }
      if (nr > 0) {
        Eigen::Map<MatCC, 0, Stride> hc(hd + c0_ * nw + c0_, nc, nc,
                                        Stride(nw));
        st.template middleRows<NC>(c0_, nc).noalias() +=
            act.lazyProduct(pb.template middleRows<NR>(r0_, nr));
        if (k > 0) {
          pa.noalias() =
              p.template block<NR, NR>(r0_, r0_, nr, nr).lazyProduct(ac);
          // Only the lower triangle: P_k is mirrored from it below.
          hc.template triangularView<Eigen::Lower>() += act.lazyProduct(pa);
        }
      }
    } else {
      pb.noalias() = p * br;
      rb.noalias() += br.transpose() * pb;
      if (nr > 0) {
        Eigen::Map<MatCC, 0, Stride> hc(hd + c0_ * nw + c0_, nc, nc,
                                        Stride(nw));
        st.middleRows(c0_, nc).noalias() += act * pb.middleRows(r0_, nr);
        if (k > 0) {
          pa.noalias() = p.block(r0_, r0_, nr, nr) * ac;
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
      Eigen::Map<MatXX> pk(P_[k].data(), nx, nx);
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
    Lk_[k] = hk_.rightCols(nu);
  }
  return true;
}

void RiccatiIpmSolver::Impl::ComputeGradient(const std::vector<double>& rc_l,
                                             const std::vector<double>& rc_u) {
  for (size_t e = 0; e < rows_.size(); ++e) {
    const Row& row = rows_[e];
    double rho = 0.0;
    if (row.has_lo) rho += (rc_l[e] + ll_[e] * rpl_[e]) / tl_[e];
    if (row.has_up) rho -= (rc_u[e] + lu_[e] * rpu_[e]) / tu_[e];
    rho_[e] = rho;
  }
  GradientFromRho();
}

void RiccatiIpmSolver::Impl::GradientFromRho() {
  // The x part is gathered in gw_ itself (the rows' x indices are gw_'s);
  // the rows of stage 0 touch only its inputs.
  for (int k = 0; k <= N_; ++k) {
    if (k >= 1) {
      gw_[k].head(nx_) = rx_[k];
    } else {
      gw_[k].head(nx_).setZero();  // x_0 is fixed
    }
    if (k < N_) gu_[k] = ru_[k];
  }
  for (size_t e = 0; e < rows_.size(); ++e) {
    const Row& row = rows_[e];
    const int k = row.stage;
    RowScatter(row, rho_[e], &gw_[k], k < N_ ? &gu_[k] : &tmpu_);
  }
  for (int k = 0; k <= N_; ++k) {
    Eigen::VectorXd& g = gw_[k];
    if (k == N_) continue;
    for (const auto& [i, j] : subs_) g(j) -= gu_[k](i);
    for (int r = 0; r < nur_; ++r) g(nx_ + r) = gu_[k](kept_[r]);
    for (int s = 0; s < nel_; ++s) {
      const double c = gu_[k](elim_[s]) / hv_[k](s);
      for (int a = sv_ptr_[k][s]; a < sv_ptr_[k][s + 1]; ++a) {
        g(sv_idx_[k][a]) -= c * sv_val_[k][a];
      }
    }
  }
}

void RiccatiIpmSolver::Impl::SolveVector() {
  riccati::WithKernel(kernel_, [this](auto s) {
    using S = decltype(s);
    this->template SolveVectorT<S::kNx, S::kNu, S::kNr, S::kNc>();
  });
}

template <int NX, int NU, int NR, int NC>
void RiccatiIpmSolver::Impl::SolveVectorT() {
  using MatXU = Eigen::Matrix<double, NX, NU>;
  using MatUU = Eigen::Matrix<double, NU, NU>;
  using VecX = Eigen::Matrix<double, NX, 1>;
  using VecU = Eigen::Matrix<double, NU, 1>;
  using Stride = Eigen::OuterStride<>;
  const int nx = nx_, nu = nur_, nr = nr_, nc = nc_, nw = nw_;
  p_[N_] = gw_[N_].head(nx_);
  VecX pb(nx);
  for (int k = N_ - 1; k >= 0; --k) {
    const double* hd = Lk_[k].data();
    const Eigen::Map<const MatUU, 0, Stride> rb(hd + nx, nu, nu, Stride(nw));
    const Eigen::Map<const MatXU, 0, Stride> st(hd, nx, nu, Stride(nw));
    const Eigen::Map<const MatXU> br(Br_[ab_[k]].data(), nx, nu);
    const double* g = gw_[k].data();
    pb = Eigen::Map<const VecX>(p_[k + 1].data(), nx) +
         Eigen::Map<const VecX>(prd_[k].data(), nx);
    Eigen::Map<VecU> rh(rht_[k].data(), nu);
    rh = Eigen::Map<const VecU>(g + nx, nu);
    rh.noalias() += br.transpose() * pb;
    // rh <- L^{-1} rh.
    for (int i = 0; i < nu; ++i) {
      double v = rh(i);
      for (int l = 0; l < i; ++l) v -= rb(i, l) * rh(l);
      rh(i) = v / rb(i, i);
    }
    if (k > 0) {
      Eigen::Map<VecX> pk(p_[k].data(), nx);
      pk = Eigen::Map<const VecX>(g, nx);
      if (nr > 0) {
        pk.template segment<NC>(c0_, nc).noalias() +=
            At_[ab_[k]].template block<NR, NC>(r0_, c0_, nr, nc).transpose() *
            pb.template segment<NR>(r0_, nr);
      }
      pk.noalias() -= st * rh;
    }
  }
}

void RiccatiIpmSolver::Impl::Forward(bool with_pi) {
  riccati::WithKernel(kernel_, [this, with_pi](auto shape) {
    ForwardT<decltype(shape)::kNx, decltype(shape)::kNu, decltype(shape)::kNr,
             decltype(shape)::kNc>(with_pi);
  });
}

template <int NX, int NU, int NR, int NC>
void RiccatiIpmSolver::Impl::ForwardT(bool with_pi) {
  using MatXX = Eigen::Matrix<double, NX, NX>;
  using MatXU = Eigen::Matrix<double, NX, NU>;
  using MatUU = Eigen::Matrix<double, NU, NU>;
  using VecX = Eigen::Matrix<double, NX, 1>;
  using VecU = Eigen::Matrix<double, NU, 1>;
  using Stride = Eigen::OuterStride<>;
  const int nx = nx_, nu = nur_, nr = nr_, nc = nc_, nw = nw_;
  dx_[0].setZero();
  for (int k = 0; k < N_; ++k) {
    const double* hd = Lk_[k].data();
    const Eigen::Map<const MatUU, 0, Stride> rb(hd + nx, nu, nu, Stride(nw));
    const Eigen::Map<const MatXU, 0, Stride> st(hd, nx, nu, Stride(nw));
    const Eigen::Map<const MatXU> br(Br_[ab_[k]].data(), nx, nu);
    const Eigen::Map<const VecX> dxk(dx_[k].data(), nx);
    Eigen::Map<VecU> a(da_[k].data(), nu);
    a = Eigen::Map<const VecU>(rht_[k].data(), nu);
    a.noalias() += st.transpose() * dxk;
    // a <- -L^{-T} a.
    for (int i = nu - 1; i >= 0; --i) {
      double v = a(i);
      for (int l = i + 1; l < nu; ++l) v -= rb(l, i) * a(l);
      a(i) = v / rb(i, i);
    }
    a = -a;
    Eigen::Map<VecX> dn(dx_[k + 1].data(), nx);
    dn = Eigen::Map<const VecX>(rdyn_[k].data(), nx);
    dn.noalias() += br * a;
    if (nr > 0) {
      dn.template segment<NR>(r0_, nr).noalias() +=
          At_[ab_[k]].template block<NR, NC>(r0_, c0_, nr, nc) *
          dxk.template segment<NC>(c0_, nc);
    }
    if (with_pi) {
      Eigen::Map<VecX> pin(pin_[k].data(), nx);
      pin = Eigen::Map<const VecX>(p_[k + 1].data(), nx);
      pin.noalias() += Eigen::Map<const MatXX>(P_[k + 1].data(), nx, nx) * dn;
    }
    // Back to the original inputs.
    Eigen::VectorXd& du = du_[k];
    for (int r = 0; r < nur_; ++r) du(kept_[r]) = a(r);
    for (int s = 0; s < nel_; ++s) {
      double v = gu_[k](elim_[s]);
      for (int e = sv_ptr_[k][s]; e < sv_ptr_[k][s + 1]; ++e) {
        v += sv_val_[k][e] * dx_[k](sv_idx_[k][e]);
      }
      du(elim_[s]) = -v / hv_[k](s);
    }
    for (const auto& [i, j] : subs_) du(i) -= dx_[k](j);
  }
}

}  // namespace ortholab
