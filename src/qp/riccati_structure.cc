// Structure detection and row building of the Riccati interior-point
// solver (riccati_ipm_impl.h): compressed copies of the stage matrices, the
// inputs it eliminates or substitutes, the non-zero block of A, the
// inequality rows and the scaled base Hessians.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "core/error.h"
#include "qp/riccati_ipm_impl.h"
#include "qp/riccati_kernels.h"

namespace ortholab {
namespace {

bool ColumnsEqual(const Eigen::MatrixXd& a, int ja, const Eigen::MatrixXd& b,
                  int jb) {
  for (int i = 0; i < a.rows(); ++i) {
    if (a(i, ja) != b(i, jb)) return false;
  }
  return true;
}

bool IsZeroColumn(const Eigen::MatrixXd& a, int j) {
  for (int i = 0; i < a.rows(); ++i) {
    if (a(i, j) != 0.0) return false;
  }
  return true;
}

bool FiniteOrInf(const Eigen::VectorXd& v) {
  for (int i = 0; i < v.size(); ++i) {
    if (std::isnan(v(i))) return false;
  }
  return true;
}

// Bitwise (memcmp vectorises; -0.0 against 0.0 only loses a sharing).
bool SameMatrix(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 ||
          std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0);
}

}  // namespace

bool RiccatiIpmSolver::Impl::InputFinite(const OcpQp& qp,
                                         bool constraints) const {
  if (!qp.x0.allFinite()) return false;
  for (int k = 0; k <= qp.N; ++k) {
    if (!qp.q[k].allFinite()) return false;
    if (k < qp.N && (!qp.b[k].allFinite() || !qp.r[k].allFinite())) {
      return false;
    }
    if (!constraints) continue;
    if (!qp.C[k].allFinite() || !FiniteOrInf(qp.lg[k]) ||
        !FiniteOrInf(qp.ug[k]) || !FiniteOrInf(qp.lbx[k]) ||
        !FiniteOrInf(qp.ubx[k])) {
      return false;
    }
    if (k < qp.N && (!qp.D[k].allFinite() || !FiniteOrInf(qp.lbu[k]) ||
                     !FiniteOrInf(qp.ubu[k]))) {
      return false;
    }
  }
  for (const OcpQpSoftConstraint& c : qp.soft) {
    if (!std::isfinite(c.z)) return false;
  }
  return true;
}

void RiccatiIpmSolver::Impl::BuildSoft(const OcpQp& qp) {
  soft_Z_.resize(ns_);
  if (ns_ == 0) return;
  soft_coef_.setZero(ng_, ns_);
  for (int j = 0; j < ns_; ++j) {
    const OcpQpSoftConstraint& c = qp.soft[j];
    soft_Z_[j] = c.Z;
    for (int row : c.lower_rows) soft_coef_(row, j) = 1.0;
    for (int row : c.upper_rows) soft_coef_(row, j) = -1.0;
  }
  r1_.resize(N_);
  for (int k = 0; k < N_; ++k) {
    r1_[k].resize(nu_);
    r1_[k].head(nu_in_) = qp.r[k];
    for (int j = 0; j < ns_; ++j) r1_[k](nu_in_ + j) = qp.soft[j].z;
  }
}

int RiccatiIpmSolver::Impl::AddSparse(const std::vector<Eigen::MatrixXd>& m,
                                      int k, bool* finite, int extra_rows,
                                      int extra_cols, const double* tail) {
  // The slacks' part is the same at every stage: m decides the sharing.
  if (k > 0 && SameMatrix(m[k], m[k - 1])) return pool_used_ - 1;
  if (pool_used_ == static_cast<int>(pool_.size())) pool_.emplace_back();
  *finite =
      pool_[pool_used_].Assign(m[k], extra_rows, extra_cols, tail) && *finite;
  return pool_used_++;
}

void RiccatiIpmSolver::Impl::InvalidateCaches(const OcpQp& qp) {
  if (cache_N_ != N_ || cache_nx_ != nx_ || cache_nu_ != nu_in_ ||
      cache_ns_ != ns_ || cache_ng_ != ng_) {
    hessian_cached_ = rows_cached_ = base_cached_ = false;
    cache_N_ = N_;
    cache_nx_ = nx_;
    cache_nu_ = nu_in_;
    cache_ns_ = ns_;
    cache_ng_ = ng_;
  }
  if (qp.changed.hessian) hessian_cached_ = base_cached_ = false;
  if (qp.changed.constraints) rows_cached_ = false;
}

bool RiccatiIpmSolver::Impl::BuildSparse(const OcpQp& qp) {
  // Matrices in the order that lets a repeated one share the copy made
  // just before it; the Hessian's first, so that they can stay while A
  // and B are replaced. B, R and S over the inputs and slacks: the slacks
  // enter only R's diagonal.
  const int ns = ns_;
  bool finite = true;
  if (!hessian_cached_) {
    pool_used_ = 0;
    const double* z2 = soft_Z_.data();
    sq_.assign(N_ + 1, 0);
    sr_.assign(N_, 0);
    ss_.assign(N_, 0);
    for (int k = 0; k <= N_; ++k) sq_[k] = AddSparse(qp.Q, k, &finite);
    for (int k = 0; k < N_; ++k) {
      sr_[k] = AddSparse(qp.R, k, &finite, ns, ns, z2);
    }
    for (int k = 0; k < N_; ++k) ss_[k] = AddSparse(qp.S, k, &finite, ns, 0);
    if (!finite) return false;
    hess_pool_ = pool_used_;
    hessian_cached_ = true;
  }
  pool_used_ = hess_pool_;
  sa_.assign(N_, 0);
  sb_.assign(N_, 0);
  for (int k = 0; k < N_; ++k) sa_[k] = AddSparse(qp.A, k, &finite);
  for (int k = 0; k < N_; ++k) sb_[k] = AddSparse(qp.B, k, &finite, 0, ns);
  return finite;
}

void RiccatiIpmSolver::Impl::DetectStructure(const OcpQp& qp) {
  const int N = qp.N, nx = qp.nx, nu = nu_, nu_in = nu_in_;
  // Inputs that only enter the cost: removable by a diagonal Schur
  // complement.
  elim_.clear();
  kept_.clear();
  kept_pos_.assign(nu, -1);
  elim_slot_.assign(nu, -1);
  // A stage whose B, R (and D) are bitwise those of the stage before (the
  // shared compressed copies say so for B and R) gives the same answer.
  auto same_bd = [&](int k) {
    return k > 0 && sb_[k] == sb_[k - 1] && sr_[k] == sr_[k - 1] &&
           (qp.ng == 0 || SameMatrix(qp.D[k], qp.D[k - 1]));
  };
  auto same_ab = [&](int k) {
    return k > 0 && sa_[k] == sa_[k - 1] && sb_[k] == sb_[k - 1];
  };
  std::vector<char>& skip_bd = skip_bd_;
  std::vector<char>& skip_ab = skip_ab_;
  skip_bd.resize(N);
  skip_ab.resize(N);
  for (int k = 0; k < N; ++k) {
    skip_bd[k] = same_bd(k);
    skip_ab[k] = same_ab(k);
  }
  for (int i = 0; i < nu; ++i) {
    bool ok = true;
    if (i >= nu_in) {
      // A slack: eliminated when it relaxes no row (it is then zero).
      const OcpQpSoftConstraint& c = qp.soft[i - nu_in];
      ok = soft_Z_[i - nu_in] > 0.0 && c.lower_rows.empty() &&
           c.upper_rows.empty();
    }
    for (int k = 0; k < N && ok && i < nu_in; ++k) {
      if (skip_bd[k]) continue;
      ok = IsZeroColumn(qp.B[k], i) && qp.R[k](i, i) > 0.0 &&
           (qp.ng == 0 || IsZeroColumn(qp.D[k], i));
      for (int j = 0; j < nu_in && ok; ++j) {
        if (j != i && qp.R[k](i, j) != 0.0) ok = false;
      }
    }
    if (ok) {
      elim_slot_[i] = static_cast<int>(elim_.size());
      elim_.push_back(i);
    } else {
      kept_pos_[i] = static_cast<int>(kept_.size());
      kept_.push_back(i);
    }
  }
  // State columns equal to a kept input's column in every stage (never a
  // slack's: its B column is zero).
  subs_.clear();
  subs_state_.assign(nu, -1);
  for (int j = 0; j < nx; ++j) {
    for (int i : kept_) {
      if (i >= nu_in || subs_state_[i] >= 0) continue;
      bool ok = true, nonzero = false;
      for (int k = 0; k < N && ok; ++k) {
        if (skip_ab[k]) continue;
        ok = ColumnsEqual(qp.A[k], j, qp.B[k], i);
        nonzero = nonzero || !IsZeroColumn(qp.A[k], j);
      }
      if (ok && nonzero) {
        subs_.emplace_back(i, j);
        subs_state_[i] = j;
        break;
      }
    }
  }
  input_of_state_.assign(nx, -1);
  for (const auto& [i, j] : subs_) input_of_state_[j] = i;
  nur_ = static_cast<int>(kept_.size());
  nel_ = static_cast<int>(elim_.size());
  nw_ = nx + nur_;

  // One reduced copy per distinct (A, B): the MPC's are the same at every
  // stage, which keeps the sweep's working set in cache.
  ab_.assign(N, 0);
  int n_ab = 0;
  int rmin = nx, rmax = -1, cmin = nx, cmax = -1;
  for (int k = 0; k < N; ++k) {
    if (k > 0 && sa_[k] == sa_[k - 1] && sb_[k] == sb_[k - 1]) {
      ab_[k] = ab_[k - 1];
      continue;
    }
    ab_[k] = n_ab++;
    if (static_cast<int>(At_.size()) < n_ab) {
      At_.resize(n_ab);
      Br_.resize(n_ab);
    }
    Eigen::MatrixXd& at = At_[ab_[k]];
    Eigen::MatrixXd& br = Br_[ab_[k]];
    at = qp.A[k];
    for (const auto& [i, j] : subs_) at.col(j).setZero();
    br.resize(nx, nur_);
    for (int r = 0; r < nur_; ++r) {
      if (kept_[r] < nu_in) {
        br.col(r) = qp.B[k].col(kept_[r]);
      } else {
        br.col(r).setZero();
      }
    }
    for (int c = 0; c < nx; ++c) {
      for (int r = 0; r < nx; ++r) {
        if (at(r, c) != 0.0) {
          rmin = std::min(rmin, r);
          rmax = std::max(rmax, r);
          cmin = std::min(cmin, c);
          cmax = std::max(cmax, c);
        }
      }
    }
  }
  if (rmax < 0) {  // A == 0 everywhere
    r0_ = c0_ = 0;
    nr_ = nc_ = 0;
  } else {
    r0_ = rmin;
    nr_ = rmax - rmin + 1;
    c0_ = cmin;
    nc_ = cmax - cmin + 1;
  }
  // Identity rows of B: with nx = nr + nur, the rows outside A's row box
  // (A is zero there) are one contiguous block; when that block of every
  // reduced B is the identity (x_tau' = a), B' P needs only B's other rows.
  id0_ = -1;
  if (nr_ > 0 && nur_ > 0 && nr_ + nur_ == nx) {
    const int i0 = r0_ == 0 ? nr_ : (r0_ == nur_ ? 0 : -1);
    bool ok = i0 >= 0;
    for (int a = 0; a < n_ab && ok; ++a) {
      for (int c = 0; c < nur_ && ok; ++c) {
        for (int r = 0; r < nur_ && ok; ++r) {
          ok = Br_[a](i0 + r, c) == (r == c ? 1.0 : 0.0);
        }
      }
    }
    if (ok) id0_ = i0;
  }
  structure_.eliminated_inputs = nel_;
  structure_.substituted_states = static_cast<int>(subs_.size());
  structure_.a_rows = nr_;
  structure_.a_cols = nc_;
  kernel_ = fixed_kernels_ ? riccati::FindKernel(nx, nur_, nr_, nc_) : 0;
  structure_.fixed_kernel_nx = kernel_ == 0 ? 0 : nx;
  if (!riccati::KernelSkipsIdentityRows(kernel_)) id0_ = -1;
  structure_.identity_b_rows = id0_ >= 0 ? nur_ : 0;
  // The rows and the base Hessians are written for one structure.
  if (elim_ != cache_elim_ || kept_ != cache_kept_ || subs_ != cache_subs_) {
    rows_cached_ = base_cached_ = false;
    cache_elim_ = elim_;
    cache_kept_ = kept_;
    cache_subs_ = subs_;
  }
}

bool RiccatiIpmSolver::Impl::Allocate() {
  if (alloc_N_ == N_ && alloc_nx_ == nx_ && alloc_nu_ == nu_ &&
      alloc_nur_ == nur_ && alloc_nel_ == nel_ && alloc_nr_ == nr_ &&
      alloc_nc_ == nc_) {
    return false;
  }
  const int n1 = N_ + 1;
  auto vecs = [](std::vector<Eigen::VectorXd>* v, int count, int size) {
    v->assign(count, Eigen::VectorXd::Zero(size));
  };
  auto mats = [](std::vector<Eigen::MatrixXd>* v, int count, int rows,
                 int cols) {
    v->assign(count, Eigen::MatrixXd::Zero(rows, cols));
  };
  mats(&H0_, n1, nw_, nw_);
  mats(&Lk_, n1, nw_, nur_);
  hk_ = Eigen::MatrixXd::Zero(nw_, nw_);
  mats(&P_, n1, nx_, nx_);
  vecs(&hv0_, N_, nel_);
  vecs(&hv_, N_, nel_);
  vecs(&x_, n1, nx_);
  vecs(&u_, N_, nu_);
  vecs(&pi_, N_, nx_);
  vecs(&rx_, n1, nx_);
  vecs(&ru_, N_, nu_);
  vecs(&rdyn_, N_, nx_);
  vecs(&gu_, N_, nu_);
  vecs(&gw_, n1, nw_);
  vecs(&p_, n1, nx_);
  vecs(&prd_, N_, nx_);
  vecs(&rht_, N_, nur_);
  vecs(&dx_, n1, nx_);
  vecs(&du_, N_, nu_);
  vecs(&da_, N_, nur_);
  vecs(&pin_, N_, nx_);
  sv_ptr_.assign(N_, {});
  sv_idx_.assign(N_, {});
  sv_val_.assign(N_, {});
  tmpx_.resize(nx_);
  tmpu_.resize(nu_);
  alloc_N_ = N_;
  alloc_nx_ = nx_;
  alloc_nu_ = nu_;
  alloc_nur_ = nur_;
  alloc_nel_ = nel_;
  alloc_nr_ = nr_;
  alloc_nc_ = nc_;
  return true;
}

bool RiccatiIpmSolver::Impl::BuildRows(const OcpQp& qp) {
  rows_.clear();
  oz_idx_.clear();
  oz_val_.clear();
  rz_idx_.clear();
  rz_val_.clear();
  row_begin_.assign(N_ + 2, 0);
  bool feasible = true;
  // Adds a row given its original coefficients (already scaled) and
  // constant part; returns false when a constant row is violated.
  auto add = [&](int k, int kind, int index, double lo, double up,
                 double scale) {
    if (std::isinf(lo) && std::isinf(up)) return;
    if (lo > up || lo == kInf || up == -kInf) {
      feasible = false;
      return;
    }
    Row row;
    row.stage = k;
    row.kind = kind;
    row.index = index;
    row.scale = scale;
    row.has_lo = !std::isinf(lo);
    row.has_up = !std::isinf(up);
    row.lo = row.has_lo ? scale * lo : 0.0;
    row.up = row.has_up ? scale * up : 0.0;
    row.oz_begin = static_cast<int>(oz_idx_.size());
    row.rz_begin = static_cast<int>(rz_idx_.size());
    if (kind == kBoxX) {
      oz_idx_.push_back(index);
      oz_val_.push_back(1.0);
      rz_idx_.push_back(index);
      rz_val_.push_back(1.0);
    } else if (kind == kBoxU) {
      oz_idx_.push_back(nx_ + index);
      oz_val_.push_back(1.0);
      if (elim_slot_[index] >= 0) {
        row.elim_slot = elim_slot_[index];
      } else {
        rz_idx_.push_back(nx_ + kept_pos_[index]);
        rz_val_.push_back(1.0);
        if (subs_state_[index] >= 0) {
          rz_idx_.push_back(subs_state_[index]);
          rz_val_.push_back(-1.0);
        }
      }
    } else {
      const Eigen::MatrixXd& cm = qp.C[k];
      for (int j = 0; j < nx_; ++j) {
        const double c = cm(index, j);
        double cj = c;
        if (k < N_ && input_of_state_[j] >= 0) {
          cj -= qp.D[k](index, input_of_state_[j]);
        }
        if (c != 0.0) {
          oz_idx_.push_back(j);
          oz_val_.push_back(scale * c);
        }
        if (cj != 0.0) {
          rz_idx_.push_back(j);
          rz_val_.push_back(scale * cj);
        }
      }
      row.oz_mid = static_cast<int>(oz_idx_.size());
      if (k < N_) {
        for (int i = 0; i < nu_; ++i) {
          const double d = DAt(qp, k, index, i);
          if (d == 0.0) continue;
          oz_idx_.push_back(nx_ + i);
          oz_val_.push_back(scale * d);
          ORTHOLAB_CHECK(kept_pos_[i] >= 0, "eliminated input in D");
          rz_idx_.push_back(nx_ + kept_pos_[i]);
          rz_val_.push_back(scale * d);
        }
      }
    }
    row.oz_end = static_cast<int>(oz_idx_.size());
    row.rz_end = static_cast<int>(rz_idx_.size());
    rows_.push_back(row);
  };
  for (int k = 0; k <= N_; ++k) {
    row_begin_[k] = static_cast<int>(rows_.size());
    if (k >= 1) {
      for (int i = 0; i < nx_; ++i) {
        add(k, kBoxX, i, qp.lbx[k](i), qp.ubx[k](i), 1.0);
      }
    }
    if (k < N_) {
      for (int i = 0; i < nu_in_; ++i) {
        add(k, kBoxU, i, qp.lbu[k](i), qp.ubu[k](i), 1.0);
      }
      for (int i = nu_in_; i < nu_; ++i) add(k, kBoxU, i, 0.0, kInf, 1.0);
    }
    for (int i = 0; i < ng_; ++i) {
      const double lo = qp.lg[k](i), up = qp.ug[k](i);
      if (std::isinf(lo) && std::isinf(up)) continue;
      // Variable part: x (k >= 1) and u (k < N); x_0 is data.
      double norm = 0.0;
      if (k >= 1) norm = qp.C[k].row(i).cwiseAbs().maxCoeff();
      if (k < N_ && nu_ > 0) {
        double d = 0.0;
        if (nu_in_ > 0) d = qp.D[k].row(i).cwiseAbs().maxCoeff();
        if (ns_ > 0) d = std::max(d, soft_coef_.row(i).cwiseAbs().maxCoeff());
        norm = std::max(norm, d);
      }
      if (norm == 0.0) {
        // A constant row: check it once, it takes no part in the solve.
        const double value = k == 0 ? qp.C[0].row(i).dot(qp.x0) : 0.0;
        const double slack = 1e-12 * (1.0 + std::abs(value));
        if (value < lo - slack || value > up + slack) feasible = false;
        continue;
      }
      add(k, kGeneral, i, lo, up, 1.0 / norm);
    }
  }
  row_begin_[N_ + 1] = static_cast<int>(rows_.size());
  const size_t n = rows_.size();
  // Zeroed only when the row count changes: the entries of a missing side
  // are never read, every other one is written before it is read.
  for (auto* v : {&tl_, &tu_, &ll_, &lu_, &rpl_, &rpu_, &w_, &rho_, &dtl_,
                  &dtu_, &dll_, &dlu_, &rcl_, &rcu_}) {
    if (v->size() != n) v->assign(n, 0.0);
  }
  n_sides_ = 0;
  for (const Row& row : rows_) n_sides_ += row.has_lo + row.has_up;
  return feasible;
}

void RiccatiIpmSolver::Impl::BuildBaseHessians(const OcpQp& qp) {
  Eigen::MatrixXd& qt = qt_;
  Eigen::MatrixXd& st = st_;
  qt.resize(nx_, nx_);
  st.resize(nu_in_, nx_);
  h0_.assign(N_ + 1, 0);
  int n_h0 = 0;
  for (int k = 0; k <= N_; ++k) {
    if (k > 0 && k < N_ && sq_[k] == sq_[k - 1] && sr_[k] == sr_[k - 1] &&
        ss_[k] == ss_[k - 1]) {
      // The same Q, R, S as the stage before (the MPC's): share.
      h0_[k] = h0_[k - 1];
      hv0_[k] = hv0_[k - 1];
      sv_ptr_[k] = sv_ptr_[k - 1];
      sv_idx_[k] = sv_idx_[k - 1];
      sv_val_[k] = sv_val_[k - 1];
      continue;
    }
    h0_[k] = n_h0++;
    Eigen::MatrixXd& h = H0_[h0_[k]];
    h.setZero();
    if (k == N_) {
      h.topLeftCorner(nx_, nx_) = sigma_ * qp.Q[k];
      continue;
    }
    // S~ = S + R F, Q~ = Q + S' F + F' S~ with F(i, j) = -1.
    st = qp.S[k];
    for (const auto& [i, j] : subs_) st.col(j) -= qp.R[k].col(i);
    qt = qp.Q[k];
    for (const auto& [i, j] : subs_) qt.col(j) -= qp.S[k].row(i).transpose();
    for (const auto& [i, j] : subs_) qt.row(j) -= st.row(i);
    h.topLeftCorner(nx_, nx_) = sigma_ * qt;
    for (int r = 0; r < nur_; ++r) {
      // A slack's S~ row is zero (h is zeroed above).
      if (kept_[r] < nu_in_)
        h.row(nx_ + r).head(nx_) = sigma_ * st.row(kept_[r]);
      for (int c = 0; c < nur_; ++c) {
        h(nx_ + r, nx_ + c) = sigma_ * RAt(qp, k, kept_[r], kept_[c]);
      }
    }
    h.topRightCorner(nx_, nur_) = h.bottomLeftCorner(nur_, nx_).transpose();
    sv_ptr_[k].assign(1, 0);
    sv_idx_[k].clear();
    sv_val_[k].clear();
    for (int s = 0; s < nel_; ++s) {
      const int v = elim_[s];
      hv0_[k](s) = sigma_ * RAt(qp, k, v, v);
      for (int j = 0; j < nx_ && v < nu_in_; ++j) {
        if (qp.S[k](v, j) != 0.0) {
          sv_idx_[k].push_back(j);
          sv_val_[k].push_back(sigma_ * qp.S[k](v, j));
        }
      }
      sv_ptr_[k].push_back(static_cast<int>(sv_idx_[k].size()));
    }
  }
}

}  // namespace ortholab
