// Structure detection and row building of the Riccati interior-point
// solver (riccati_ipm_impl.h): compressed copies of the stage matrices, the
// inputs it eliminates or substitutes, the non-zero block of A, the
// inequality rows and the scaled base Hessians.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "core/error.h"
#include "core/finite.h"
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

// Every entry of a dense vector or matrix finite (AllFinite on its bits).
template <typename Derived>
bool DenseFinite(const Eigen::PlainObjectBase<Derived>& m) {
  return AllFinite(m.data(), static_cast<size_t>(m.size()));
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

// Vectors of `count` zero vectors (matrices) of one size.
void Zeros(std::vector<Eigen::VectorXd>* v, int count, int size) {
  v->assign(count, Eigen::VectorXd::Zero(size));
}
void Zeros(std::vector<Eigen::MatrixXd>* v, int count, int rows, int cols) {
  v->assign(count, Eigen::MatrixXd::Zero(rows, cols));
}

}  // namespace

namespace riccati {

void Iterate::Resize(const Dims& d) {
  Zeros(&x, d.N + 1, d.nx);
  Zeros(&u, d.N, d.nu);
  Zeros(&pi, d.N, d.nx);
}

void Residuals::Resize(const Dims& d) {
  Zeros(&rx, d.N + 1, d.nx);
  Zeros(&ru, d.N, d.nu);
  Zeros(&rdyn, d.N, d.nx);
}

void Factorisation::Resize(const Dims& d) {
  Zeros(&hv, d.N, d.nu_elim);
  Zeros(&P, d.N + 1, d.nx, d.nx);
  Zeros(&SL, d.N + 1, d.nw, d.nu_kept);
  hk = Eigen::MatrixXd::Zero(d.nw, d.nw);
}

void VectorPass::Resize(const Dims& d) {
  Zeros(&gu, d.N, d.nu);
  Zeros(&gw, d.N + 1, d.nw);
  Zeros(&p, d.N + 1, d.nx);
  Zeros(&rht, d.N, d.nu_kept);
  Zeros(&prd, d.N, d.nx);
  Zeros(&da, d.N, d.nu_kept);
}

}  // namespace riccati

bool RiccatiIpmSolver::Impl::InputFinite(const OcpQp& qp,
                                         bool constraints) const {
  // The vectors read every solve (Eigen's allFinite tests entry by entry).
  if (!DenseFinite(qp.x0) || !DenseFinite(qp.q[qp.N])) return false;
  for (int k = 0; k < qp.N; ++k) {
    if (!DenseFinite(qp.q[k]) || !DenseFinite(qp.b[k]) || !DenseFinite(qp.r[k]))
      return false;
  }
  for (int k = 0; k <= qp.N && constraints; ++k) {
    if (!DenseFinite(qp.C[k]) || !FiniteOrInf(qp.lg[k]) ||
        !FiniteOrInf(qp.ug[k]) || !FiniteOrInf(qp.lbx[k]) ||
        !FiniteOrInf(qp.ubx[k])) {
      return false;
    }
    if (k < qp.N && (!DenseFinite(qp.D[k]) || !FiniteOrInf(qp.lbu[k]) ||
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
  soft_.Z.resize(dim_.ns);
  if (dim_.ns == 0) return;
  soft_.coef.setZero(dim_.ng, dim_.ns);
  for (int j = 0; j < dim_.ns; ++j) {
    const OcpQpSoftConstraint& c = qp.soft[j];
    soft_.Z[j] = c.Z;
    for (int row : c.lower_rows) soft_.coef(row, j) = 1.0;
    for (int row : c.upper_rows) soft_.coef(row, j) = -1.0;
  }
  soft_.r1.resize(dim_.N);
  for (int k = 0; k < dim_.N; ++k) {
    soft_.r1[k].resize(dim_.nu);
    soft_.r1[k].head(dim_.nu_in) = qp.r[k];
    for (int j = 0; j < dim_.ns; ++j)
      soft_.r1[k](dim_.nu_in + j) = qp.soft[j].z;
  }
}

int RiccatiIpmSolver::Impl::AddSparse(const std::vector<Eigen::MatrixXd>& m,
                                      int k, bool* finite, int extra_rows,
                                      int extra_cols, const double* tail) {
  // The slacks' part is the same at every stage: m decides the sharing.
  if (k > 0 && SameMatrix(m[k], m[k - 1])) return mat_.used - 1;
  if (mat_.used == static_cast<int>(mat_.pool.size())) mat_.pool.emplace_back();
  *finite = mat_.pool[mat_.used].Assign(m[k], extra_rows, extra_cols, tail) &&
            *finite;
  return mat_.used++;
}

void RiccatiIpmSolver::Impl::InvalidateCaches(const OcpQp& qp) {
  if (cache_.dim.N != dim_.N || cache_.dim.nx != dim_.nx ||
      cache_.dim.nu_in != dim_.nu_in || cache_.dim.ns != dim_.ns ||
      cache_.dim.ng != dim_.ng) {
    cache_.hessian = cache_.rows = cache_.base = false;
    cache_.dim = dim_;
  }
  if (qp.changed.hessian) cache_.hessian = cache_.base = false;
  if (qp.changed.constraints) cache_.rows = false;
}

bool RiccatiIpmSolver::Impl::BuildSparse(const OcpQp& qp) {
  // Matrices in the order that lets a repeated one share the copy made
  // just before it; the Hessian's first, so that they can stay while A
  // and B are replaced. B, R and S over the inputs and slacks: the slacks
  // enter only R's diagonal.
  const int ns = dim_.ns;
  bool finite = true;
  if (!cache_.hessian) {
    mat_.used = 0;
    const double* z2 = soft_.Z.data();
    mat_.q.assign(dim_.N + 1, 0);
    mat_.r.assign(dim_.N, 0);
    mat_.s.assign(dim_.N, 0);
    for (int k = 0; k <= dim_.N; ++k) mat_.q[k] = AddSparse(qp.Q, k, &finite);
    for (int k = 0; k < dim_.N; ++k) {
      mat_.r[k] = AddSparse(qp.R, k, &finite, ns, ns, z2);
    }
    for (int k = 0; k < dim_.N; ++k)
      mat_.s[k] = AddSparse(qp.S, k, &finite, ns, 0);
    if (!finite) return false;
    mat_.hessian_count = mat_.used;
    cache_.hessian = true;
  }
  mat_.used = mat_.hessian_count;
  mat_.a.assign(dim_.N, 0);
  mat_.b.assign(dim_.N, 0);
  // Declared equal at every stage: stage 0's copy is shared without
  // reading the others (what the comparisons would find).
  const bool same = qp.changed.same_dynamics;
  for (int k = 0; k < dim_.N; ++k) {
    mat_.a[k] = k > 0 && same ? mat_.a[k - 1] : AddSparse(qp.A, k, &finite);
  }
  for (int k = 0; k < dim_.N; ++k) {
    mat_.b[k] =
        k > 0 && same ? mat_.b[k - 1] : AddSparse(qp.B, k, &finite, 0, ns);
  }
  return finite;
}

void RiccatiIpmSolver::Impl::DetectStructure(const OcpQp& qp) {
  const int N = qp.N, nx = qp.nx, nu = dim_.nu, nu_in = dim_.nu_in;
  // Inputs that only enter the cost: removable by a diagonal Schur
  // complement.
  red_.elim.clear();
  red_.kept.clear();
  red_.kept_pos.assign(nu, -1);
  red_.elim_slot.assign(nu, -1);
  // A stage whose B, R (and D) are bitwise those of the stage before (the
  // shared compressed copies say so for B and R) gives the same answer.
  // D's comparisons are redone only when the constraints may have changed.
  if (!cache_.rows || static_cast<int>(same_d_.size()) != N) {
    same_d_.resize(N);
    for (int k = 0; k < N; ++k) {
      same_d_[k] = k > 0 && (qp.ng == 0 || SameMatrix(qp.D[k], qp.D[k - 1]));
    }
  }
  auto same_bd = [&](int k) {
    return same_d_[k] && mat_.b[k] == mat_.b[k - 1] &&
           mat_.r[k] == mat_.r[k - 1];
  };
  auto same_ab = [&](int k) {
    return k > 0 && mat_.a[k] == mat_.a[k - 1] && mat_.b[k] == mat_.b[k - 1];
  };
  std::vector<char>& skip_bd = tmp_.skip_bd;
  std::vector<char>& skip_ab = tmp_.skip_ab;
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
      ok = soft_.Z[i - nu_in] > 0.0 && c.lower_rows.empty() &&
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
      red_.elim_slot[i] = static_cast<int>(red_.elim.size());
      red_.elim.push_back(i);
    } else {
      red_.kept_pos[i] = static_cast<int>(red_.kept.size());
      red_.kept.push_back(i);
    }
  }
  // State columns equal to a kept input's column in every stage (never a
  // slack's: its B column is zero).
  red_.subs.clear();
  red_.subs_state.assign(nu, -1);
  for (int j = 0; j < nx; ++j) {
    for (int i : red_.kept) {
      if (i >= nu_in || red_.subs_state[i] >= 0) continue;
      bool ok = true, nonzero = false;
      for (int k = 0; k < N && ok; ++k) {
        if (skip_ab[k]) continue;
        ok = ColumnsEqual(qp.A[k], j, qp.B[k], i);
        nonzero = nonzero || !IsZeroColumn(qp.A[k], j);
      }
      if (ok && nonzero) {
        red_.subs.emplace_back(i, j);
        red_.subs_state[i] = j;
        break;
      }
    }
  }
  red_.input_of_state.assign(nx, -1);
  for (const auto& [i, j] : red_.subs) red_.input_of_state[j] = i;
  dim_.nu_kept = static_cast<int>(red_.kept.size());
  dim_.nu_elim = static_cast<int>(red_.elim.size());
  dim_.nw = nx + dim_.nu_kept;

  // One reduced copy per distinct (A, B): the MPC's are the same at every
  // stage, which keeps the sweep's working set in cache.
  red_.ab.assign(N, 0);
  int n_ab = 0;
  int rmin = nx, rmax = -1, cmin = nx, cmax = -1;
  for (int k = 0; k < N; ++k) {
    if (k > 0 && mat_.a[k] == mat_.a[k - 1] && mat_.b[k] == mat_.b[k - 1]) {
      red_.ab[k] = red_.ab[k - 1];
      continue;
    }
    red_.ab[k] = n_ab++;
    if (static_cast<int>(red_.At.size()) < n_ab) {
      red_.At.resize(n_ab);
      red_.Br.resize(n_ab);
    }
    Eigen::MatrixXd& at = red_.At[red_.ab[k]];
    Eigen::MatrixXd& br = red_.Br[red_.ab[k]];
    at = qp.A[k];
    for (const auto& [i, j] : red_.subs) at.col(j).setZero();
    br.resize(nx, dim_.nu_kept);
    for (int r = 0; r < dim_.nu_kept; ++r) {
      if (red_.kept[r] < nu_in) {
        br.col(r) = qp.B[k].col(red_.kept[r]);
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
    dim_.a_row0 = dim_.a_col0 = 0;
    dim_.a_rows = dim_.a_cols = 0;
  } else {
    dim_.a_row0 = rmin;
    dim_.a_rows = rmax - rmin + 1;
    dim_.a_col0 = cmin;
    dim_.a_cols = cmax - cmin + 1;
  }
  // Identity rows of B: with nx = nr + nur, the rows outside A's row box
  // (A is zero there) are one contiguous block; when that block of every
  // reduced B is the identity (x_tau' = a), B' P needs only B's other rows.
  dim_.id_row0 = -1;
  if (dim_.a_rows > 0 && dim_.nu_kept > 0 && dim_.a_rows + dim_.nu_kept == nx) {
    const int i0 =
        dim_.a_row0 == 0 ? dim_.a_rows : (dim_.a_row0 == dim_.nu_kept ? 0 : -1);
    bool ok = i0 >= 0;
    for (int a = 0; a < n_ab && ok; ++a) {
      for (int c = 0; c < dim_.nu_kept && ok; ++c) {
        for (int r = 0; r < dim_.nu_kept && ok; ++r) {
          ok = red_.Br[a](i0 + r, c) == (r == c ? 1.0 : 0.0);
        }
      }
    }
    if (ok) dim_.id_row0 = i0;
  }
  structure_.eliminated_inputs = dim_.nu_elim;
  structure_.substituted_states = static_cast<int>(red_.subs.size());
  structure_.a_rows = dim_.a_rows;
  structure_.a_cols = dim_.a_cols;
  red_.kernel =
      opt_.fixed_kernels
          ? riccati::FindKernel(nx, dim_.nu_kept, dim_.a_rows, dim_.a_cols)
          : 0;
  structure_.fixed_kernel_nx = red_.kernel == 0 ? 0 : nx;
  if (!riccati::KernelSkipsIdentityRows(red_.kernel)) dim_.id_row0 = -1;
  structure_.identity_b_rows = dim_.id_row0 >= 0 ? dim_.nu_kept : 0;
  // The rows and the base Hessians are written for one structure.
  if (red_.elim != cache_.elim || red_.kept != cache_.kept ||
      red_.subs != cache_.subs) {
    cache_.rows = cache_.base = false;
    cache_.elim = red_.elim;
    cache_.kept = red_.kept;
    cache_.subs = red_.subs;
  }
}

bool RiccatiIpmSolver::Impl::Allocate() {
  if (alloc_.N == dim_.N && alloc_.nx == dim_.nx && alloc_.nu == dim_.nu &&
      alloc_.nu_kept == dim_.nu_kept && alloc_.nu_elim == dim_.nu_elim &&
      alloc_.a_rows == dim_.a_rows && alloc_.a_cols == dim_.a_cols) {
    return false;
  }
  const riccati::Dims& d = dim_;
  red_.H0.assign(d.N + 1, Eigen::MatrixXd::Zero(d.nw, d.nw));
  red_.hv0.assign(d.N, Eigen::VectorXd::Zero(d.nu_elim));
  red_.sv_ptr.assign(d.N, {});
  red_.sv_idx.assign(d.N, {});
  red_.sv_val.assign(d.N, {});
  fac_.Resize(d);
  it_.Resize(d);
  res_.Resize(d);
  vec_.Resize(d);
  step_.Resize(d);
  tmp_.x.resize(d.nx);
  tmp_.u.resize(d.nu);
  alloc_ = d;
  return true;
}

bool RiccatiIpmSolver::Impl::BuildRows(const OcpQp& qp) {
  ineq_.rows.clear();
  ineq_.z_idx.clear();
  ineq_.z_val.clear();
  ineq_.w_idx.clear();
  ineq_.w_val.clear();
  ineq_.stage_begin.assign(dim_.N + 2, 0);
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
    row.oz_begin = static_cast<int>(ineq_.z_idx.size());
    row.rz_begin = static_cast<int>(ineq_.w_idx.size());
    if (kind == kBoxX) {
      ineq_.z_idx.push_back(index);
      ineq_.z_val.push_back(1.0);
      ineq_.w_idx.push_back(index);
      ineq_.w_val.push_back(1.0);
    } else if (kind == kBoxU) {
      ineq_.z_idx.push_back(dim_.nx + index);
      ineq_.z_val.push_back(1.0);
      if (red_.elim_slot[index] >= 0) {
        row.elim_slot = red_.elim_slot[index];
      } else {
        ineq_.w_idx.push_back(dim_.nx + red_.kept_pos[index]);
        ineq_.w_val.push_back(1.0);
        if (red_.subs_state[index] >= 0) {
          ineq_.w_idx.push_back(red_.subs_state[index]);
          ineq_.w_val.push_back(-1.0);
        }
      }
    } else {
      const Eigen::MatrixXd& cm = qp.C[k];
      for (int j = 0; j < dim_.nx; ++j) {
        const double c = cm(index, j);
        double cj = c;
        if (k < dim_.N && red_.input_of_state[j] >= 0) {
          cj -= qp.D[k](index, red_.input_of_state[j]);
        }
        if (c != 0.0) {
          ineq_.z_idx.push_back(j);
          ineq_.z_val.push_back(scale * c);
        }
        if (cj != 0.0) {
          ineq_.w_idx.push_back(j);
          ineq_.w_val.push_back(scale * cj);
        }
      }
      row.oz_mid = static_cast<int>(ineq_.z_idx.size());
      if (k < dim_.N) {
        for (int i = 0; i < dim_.nu; ++i) {
          const double d = DAt(qp, k, index, i);
          if (d == 0.0) continue;
          ineq_.z_idx.push_back(dim_.nx + i);
          ineq_.z_val.push_back(scale * d);
          ORTHOLAB_CHECK(red_.kept_pos[i] >= 0, "eliminated input in D");
          ineq_.w_idx.push_back(dim_.nx + red_.kept_pos[i]);
          ineq_.w_val.push_back(scale * d);
        }
      }
    }
    row.oz_end = static_cast<int>(ineq_.z_idx.size());
    row.rz_end = static_cast<int>(ineq_.w_idx.size());
    ineq_.rows.push_back(row);
  };
  for (int k = 0; k <= dim_.N; ++k) {
    ineq_.stage_begin[k] = static_cast<int>(ineq_.rows.size());
    if (k >= 1) {
      for (int i = 0; i < dim_.nx; ++i) {
        add(k, kBoxX, i, qp.lbx[k](i), qp.ubx[k](i), 1.0);
      }
    }
    if (k < dim_.N) {
      for (int i = 0; i < dim_.nu_in; ++i) {
        add(k, kBoxU, i, qp.lbu[k](i), qp.ubu[k](i), 1.0);
      }
      for (int i = dim_.nu_in; i < dim_.nu; ++i)
        add(k, kBoxU, i, 0.0, kInf, 1.0);
    }
    for (int i = 0; i < dim_.ng; ++i) {
      const double lo = qp.lg[k](i), up = qp.ug[k](i);
      if (std::isinf(lo) && std::isinf(up)) continue;
      // Variable part: x (k >= 1) and u (k < N); x_0 is data.
      double norm = 0.0;
      if (k >= 1) norm = qp.C[k].row(i).cwiseAbs().maxCoeff();
      if (k < dim_.N && dim_.nu > 0) {
        double d = 0.0;
        if (dim_.nu_in > 0) d = qp.D[k].row(i).cwiseAbs().maxCoeff();
        if (dim_.ns > 0)
          d = std::max(d, soft_.coef.row(i).cwiseAbs().maxCoeff());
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
  ineq_.stage_begin[dim_.N + 1] = static_cast<int>(ineq_.rows.size());
  const size_t n = ineq_.rows.size();
  // Zeroed only when the row count changes: the entries of a missing side
  // are never read, every other one is written before it is read.
  for (auto* v : {&it_.t_lo, &it_.t_up, &it_.lam_lo, &it_.lam_up, &res_.r_lo,
                  &res_.r_up, &fac_.w, &vec_.rho, &step_.t_lo, &step_.t_up,
                  &step_.lam_lo, &step_.lam_up, &vec_.rc_lo, &vec_.rc_up}) {
    if (v->size() != n) v->assign(n, 0.0);
  }
  ineq_.n_sides = 0;
  for (const Row& row : ineq_.rows) ineq_.n_sides += row.has_lo + row.has_up;
  return feasible;
}

void RiccatiIpmSolver::Impl::BuildBaseHessians(const OcpQp& qp) {
  Eigen::MatrixXd& qt = tmp_.qt;
  Eigen::MatrixXd& st = tmp_.st;
  qt.resize(dim_.nx, dim_.nx);
  st.resize(dim_.nu_in, dim_.nx);
  red_.h0.assign(dim_.N + 1, 0);
  int n_h0 = 0;
  for (int k = 0; k <= dim_.N; ++k) {
    if (k > 0 && k < dim_.N && mat_.q[k] == mat_.q[k - 1] &&
        mat_.r[k] == mat_.r[k - 1] && mat_.s[k] == mat_.s[k - 1]) {
      // The same Q, R, S as the stage before (the MPC's): share.
      red_.h0[k] = red_.h0[k - 1];
      red_.hv0[k] = red_.hv0[k - 1];
      red_.sv_ptr[k] = red_.sv_ptr[k - 1];
      red_.sv_idx[k] = red_.sv_idx[k - 1];
      red_.sv_val[k] = red_.sv_val[k - 1];
      continue;
    }
    red_.h0[k] = n_h0++;
    Eigen::MatrixXd& h = red_.H0[red_.h0[k]];
    h.setZero();
    if (k == dim_.N) {
      h.topLeftCorner(dim_.nx, dim_.nx) = mat_.sigma * qp.Q[k];
      continue;
    }
    // S~ = S + R F, Q~ = Q + S' F + F' S~ with F(i, j) = -1.
    st = qp.S[k];
    for (const auto& [i, j] : red_.subs) st.col(j) -= qp.R[k].col(i);
    qt = qp.Q[k];
    for (const auto& [i, j] : red_.subs)
      qt.col(j) -= qp.S[k].row(i).transpose();
    for (const auto& [i, j] : red_.subs) qt.row(j) -= st.row(i);
    h.topLeftCorner(dim_.nx, dim_.nx) = mat_.sigma * qt;
    for (int r = 0; r < dim_.nu_kept; ++r) {
      // A slack's S~ row is zero (h is zeroed above).
      if (red_.kept[r] < dim_.nu_in)
        h.row(dim_.nx + r).head(dim_.nx) = mat_.sigma * st.row(red_.kept[r]);
      for (int c = 0; c < dim_.nu_kept; ++c) {
        h(dim_.nx + r, dim_.nx + c) =
            mat_.sigma * RAt(qp, k, red_.kept[r], red_.kept[c]);
      }
    }
    h.topRightCorner(dim_.nx, dim_.nu_kept) =
        h.bottomLeftCorner(dim_.nu_kept, dim_.nx).transpose();
    red_.sv_ptr[k].assign(1, 0);
    red_.sv_idx[k].clear();
    red_.sv_val[k].clear();
    for (int s = 0; s < dim_.nu_elim; ++s) {
      const int v = red_.elim[s];
      red_.hv0[k](s) = mat_.sigma * RAt(qp, k, v, v);
      for (int j = 0; j < dim_.nx && v < dim_.nu_in; ++j) {
        if (qp.S[k](v, j) != 0.0) {
          red_.sv_idx[k].push_back(j);
          red_.sv_val[k].push_back(mat_.sigma * qp.S[k](v, j));
        }
      }
      red_.sv_ptr[k].push_back(static_cast<int>(red_.sv_idx[k].size()));
    }
  }
}

}  // namespace ortholab
