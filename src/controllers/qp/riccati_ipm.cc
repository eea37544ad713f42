// Mehrotra predictor-corrector interior-point method on OcpQp, Newton steps
// by a Riccati recursion (see riccati_ipm.h for the structure it exploits).
//
// Inequalities are rows lo <= a'z <= up over the stage vector z = [x; u].
// Each finite side has a slack t >= 0 and a multiplier lam >= 0:
//   lower: a'z - lo - t_l = 0,   upper: up - a'z - t_u = 0.
// Eliminating the slack and multiplier steps from the Newton system leaves
// an equality-constrained LQ problem whose Hessian is H + sum w a a' with
// w = lam_l / t_l + lam_u / t_u; the Riccati sweep solves it. Its gradient
// is the full stationarity residual, so its dynamics multiplier is the step
// of pi.
//
// Residuals are recomputed only at the start and to confirm convergence:
// after a step of length alpha along the exact Newton direction, the
// linear ones (dynamics, stationarity, the slacks' rows) are (1 - alpha)
// times the old ones; only complementarity is recomputed.
//
// Newton-system coordinates: with F the substitution (u_i = a_i - x_j), the
// LQ problem is written in (x, a) where a = u - F x; eliminated inputs are
// then removed by a Schur complement on their (diagonal) Hessian.
#include "controllers/qp/riccati_ipm.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include "core/error.h"

namespace ortholab {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Fraction of the distance to the boundary one step may cover.
constexpr double kStepToBoundary = 0.995;
// Scaled multipliers beyond this trigger the infeasibility certificate
// check; a feasible, scaled problem keeps them orders of magnitude lower.
constexpr double kLargeMultiplier = 1e7;
// Warm starts (see Solve): the close start's floors, and when it gives up.
constexpr double kCloseSlackFloor = 1e-2;
constexpr double kCloseMultiplierFloor = 1e-10;
constexpr double kCloseComplementarity = 1e-10;
constexpr double kCloseMinStep = 0.1;
constexpr int kCloseMaxIterations = 10;
// The conservative start's floors.
constexpr double kSlackFloor = 1e-1;
constexpr double kMultiplierFloor = 1e-3;
// After the close start gave up for lack of iterations, complementarity
// is driven this much below the tolerance, so the next close start begins
// from a deeper point.
constexpr double kDeepComplementarity = 1e-2;

enum RowKind { kBoxX = 0, kBoxU = 1, kGeneral = 2 };

// Newton-system kernels: dynamic sizes, or fixed sizes for the MPC shapes
// (nx, kept inputs, rows and columns of A's block) of 2 and 7 joints.
enum Kernel { kKernelDynamic = 0, kKernel2 = 1, kKernel7 = 2 };

template <int NX, int NU, int NR, int NC>
struct KernelShape {
  static constexpr int kNx = NX, kNu = NU, kNr = NR, kNc = NC;
  static bool Matches(int nx, int nu, int nr, int nc) {
    return nx == NX && nu == NU && nr == NR && nc == NC;
  }
};
using Shape2 = KernelShape<6, 2, 4, 4>;
using Shape7 = KernelShape<21, 7, 14, 14>;
using ShapeDynamic =
    KernelShape<Eigen::Dynamic, Eigen::Dynamic, Eigen::Dynamic, Eigen::Dynamic>;

// Calls f(shape) with the sizes of kernel k: one switch for every kernel.
template <class F>
decltype(auto) WithKernel(Kernel k, F&& f) {
  switch (k) {
    case kKernel2:
      return f(Shape2{});
    case kKernel7:
      return f(Shape7{});
    default:
      return f(ShapeDynamic{});
  }
}

struct Row {
  int stage = 0;
  int kind = kBoxX;
  int index = 0;
  bool has_lo = false, has_up = false;
  double lo = 0.0, up = 0.0;     // scaled bounds on the scaled row value
  double scale = 1.0;            // row normalisation: scaled row = scale * row
  int elim_slot = -1;            // box on an eliminated input: its slot
  int oz_begin = 0, oz_end = 0;  // coefficients over z = [x; u]
  int oz_mid = 0;                // general rows: the first over u
  int rz_begin = 0, rz_end = 0;  // coefficients over w = [x; a_kept]
};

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

// A compressed-column copy of one stage matrix: the residuals, the
// stationarity check and the objective touch only its non-zeros (the MPC's
// 21 x 21 blocks hold 7 .. 300 of 441).
struct SparseMatrix {
  int rows = 0, cols = 0;
  // Compressed columns (for M' x) and compressed rows (for M x): both
  // accumulate in a register, never through a stored y.
  std::vector<int> col_ptr, row_idx, row_ptr, col_idx;
  std::vector<double> cval, rval;

  // False when an entry is not finite.
  bool Assign(const Eigen::MatrixXd& m) {
    rows = static_cast<int>(m.rows());
    cols = static_cast<int>(m.cols());
    col_ptr.assign(1, 0);
    row_idx.clear();
    cval.clear();
    bool finite = true;
    for (int j = 0; j < cols; ++j) {
      const double* c = m.data() + static_cast<size_t>(j) * rows;
      for (int i = 0; i < rows; ++i) {
        const double v = c[i];
        finite = finite && std::isfinite(v);
        if (v != 0.0) {
          row_idx.push_back(i);
          cval.push_back(v);
        }
      }
      col_ptr.push_back(static_cast<int>(row_idx.size()));
    }
    // Rows from the columns (counting sort; column order kept per row).
    row_ptr.assign(rows + 1, 0);
    for (int i : row_idx) ++row_ptr[i + 1];
    for (int i = 0; i < rows; ++i) row_ptr[i + 1] += row_ptr[i];
    col_idx.resize(row_idx.size());
    rval.resize(row_idx.size());
    std::vector<int>& next = scratch;
    next.assign(row_ptr.begin(), row_ptr.end() - 1);
    for (int j = 0; j < cols; ++j) {
      for (int e = col_ptr[j]; e < col_ptr[j + 1]; ++e) {
        const int slot = next[row_idx[e]]++;
        col_idx[slot] = j;
        rval[slot] = cval[e];
      }
    }
    return finite;
  }
  // y += M x.
  void MulAdd(const Eigen::VectorXd& x, Eigen::VectorXd* y) const {
    for (int i = 0; i < rows; ++i) {
      double s = 0.0;
      for (int e = row_ptr[i]; e < row_ptr[i + 1]; ++e) {
        s += rval[e] * x(col_idx[e]);
      }
      (*y)(i) += s;
    }
  }
  // y += M' x.
  void MulTAdd(const Eigen::VectorXd& x, Eigen::VectorXd* y) const {
    for (int j = 0; j < cols; ++j) {
      double s = 0.0;
      for (int e = col_ptr[j]; e < col_ptr[j + 1]; ++e) {
        s += cval[e] * x(row_idx[e]);
      }
      (*y)(j) += s;
    }
  }
  // y' M x.
  double Bilinear(const Eigen::VectorXd& y, const Eigen::VectorXd& x) const {
    double f = 0.0;
    for (int j = 0; j < cols; ++j) {
      double s = 0.0;
      for (int e = col_ptr[j]; e < col_ptr[j + 1]; ++e) {
        s += cval[e] * y(row_idx[e]);
      }
      f += s * x(j);
    }
    return f;
  }

 private:
  std::vector<int> scratch;
};

// Bitwise (memcmp vectorises; -0.0 against 0.0 only loses a sharing).
bool SameMatrix(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 ||
          std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0);
}

}  // namespace

class RiccatiIpmSolver::Impl {
 public:
  explicit Impl(const QpSolverOptions& options) : opt_(options) {}

  void Solve(const OcpQp& qp, OcpQpSolution* out);
  void Reset() { have_prev_ = false; }
  const Structure& structure() const { return structure_; }
  void set_fixed_kernels(bool enabled) { fixed_kernels_ = enabled; }
  void set_exact_residuals(bool enabled) { exact_residuals_ = enabled; }

 private:
  bool InputFinite(const OcpQp& qp) const;
  // Compressed copies of A, B, Q, R, S (a stage equal to the previous one
  // shares its copy); false when an entry is not finite.
  bool BuildSparse(const OcpQp& qp);
  int AddSparse(const std::vector<Eigen::MatrixXd>& m, int k, bool* finite);
  double Objective() const;
  void DetectStructure(const OcpQp& qp);
  void Allocate();
  // False when a row is infeasible on its own (lo > up, constant rows).
  bool BuildRows(const OcpQp& qp);
  void BuildBaseHessians(const OcpQp& qp);
  void ColdStart(const OcpQp& qp);
  // The previous answer shifted by one stage. Close: slacks raised to
  // min(kCloseSlackFloor, kCloseComplementarity / lam) and multipliers to
  // kCloseMultiplierFloor; otherwise to kSlackFloor, kMultiplierFloor.
  void WarmStart(const OcpQp& qp, bool close);
  // Slacks from the row values, raised to floor_t; multipliers raised to
  // floor_lam (keep_lam) or set to it. With cap_comp > 0 a slack's floor
  // is lowered to cap_comp / lam, so that no pair starts with a larger
  // product.
  void InitSlacks(double floor_t, double floor_lam, bool keep_lam,
                  double cap_comp = 0.0);
  double RowValue(const Row& row) const {
    return RowDot(row, x_[row.stage], row.stage < N_ ? u_[row.stage] : tmpu_);
  }
  // a'(x, u) of a row; box rows (one unit coefficient) without the loop.
  double RowDot(const Row& row, const Eigen::VectorXd& x,
                const Eigen::VectorXd& u) const {
    if (row.kind == kBoxX) return x(row.index);
    if (row.kind == kBoxU) return u(row.index);
    // The x coefficients, then the u ones (no branch per coefficient).
    double y = 0.0;
    for (int e = row.oz_begin; e < row.oz_mid; ++e) {
      y += oz_val_[e] * x(oz_idx_[e]);
    }
    for (int e = row.oz_mid; e < row.oz_end; ++e) {
      y += oz_val_[e] * u(oz_idx_[e] - nx_);
    }
    return y;
  }
  // (gx_k, gu_k) += v a (the x part only for k >= 1).
  void RowScatter(const Row& row, double v, Eigen::VectorXd* gx,
                  Eigen::VectorXd* gu) const {
    const int k = row.stage;
    if (row.kind == kBoxX) {
      (*gx)(row.index) += v;  // k >= 1 for state boxes
      return;
    }
    if (row.kind == kBoxU) {
      (*gu)(row.index) += v;
      return;
    }
    if (k >= 1) {
      for (int j = row.oz_begin; j < row.oz_mid; ++j) {
        (*gx)(oz_idx_[j]) += v * oz_val_[j];
      }
    }
    for (int j = row.oz_mid; j < row.oz_end; ++j) {
      (*gu)(oz_idx_[j] - nx_) += v * oz_val_[j];
    }
  }
  // Residuals at the iterate; res_stat_ and rx_, ru_ are the full
  // stationarity (with the pi terms).
  void ComputeResiduals(const OcpQp& qp);
  // The step of length alpha; with scale, the residuals after it from the
  // current ones, in the same passes.
  void TakeStep(double alpha, bool scale);
  // Barrier weights and the predictor's complementarity targets.
  void ComputeWeights();
  void AssembleStage(int k, double* hd);
  bool FactorAll();
  template <int NX, int NU, int NR, int NC>
  bool Sweep();
  void ComputeGradient(const std::vector<double>& rc_l,
                       const std::vector<double>& rc_u);
  void SolveVector();
  template <int NX, int NU, int NR, int NC>
  void SolveVectorT();
  template <int NX, int NU, int NR, int NC>
  void ForwardT();
  // The forward pass, then the slack and multiplier steps of each row and,
  // in the same pass, the longest step to the boundary (uncapped).
  double ForwardAndRowSteps(const std::vector<double>& rc_l,
                            const std::vector<double>& rc_u);
  bool CertifiedInfeasible(const OcpQp& qp);
  void FillSolution(const OcpQp& qp, OcpQpSolution* sol) const;

  QpSolverOptions opt_;
  Structure structure_;
  bool fixed_kernels_ = true;
  bool exact_residuals_ = false;
  Kernel kernel_ = kKernelDynamic;

  int N_ = 0, nx_ = 0, nu_ = 0, ng_ = 0, nur_ = 0, nel_ = 0, nw_ = 0;
  double sigma_ = 1.0;  // objective scale
  std::vector<int> kept_, elim_, kept_pos_, elim_slot_, subs_state_;
  std::vector<std::pair<int, int>> subs_;  // (input i, state j)
  std::vector<int> input_of_state_;        // j -> i, or -1
  int r0_ = 0, nr_ = 0, c0_ = 0, nc_ = 0;  // non-zero block of At
  // First of B's nur identity rows (-1: none or unused), see above.
  int id0_ = -1;
  // Allocated shape, to skip reallocation.
  int alloc_N_ = -1, alloc_nx_ = -1, alloc_nu_ = -1, alloc_nur_ = -1,
      alloc_nel_ = -1, alloc_nr_ = -1, alloc_nc_ = -1;

  // Per distinct (A, B) pair; ab_[k] indexes stage k's.
  std::vector<Eigen::MatrixXd> At_, Br_;
  std::vector<int> ab_;
  // Scaled base Hessians, nw x nw, per distinct stage cost; h0_[k]
  // indexes stage k's (N+1 entries).
  std::vector<Eigen::MatrixXd> H0_;
  std::vector<int> h0_;
  std::vector<Eigen::VectorXd> hv0_;  // N, eliminated R diagonal
  // Eliminated inputs' S rows (scaled), sparse: per stage, slot s owns
  // entries sv_ptr_[k][s] .. sv_ptr_[k][s+1].
  std::vector<std::vector<int>> sv_ptr_, sv_idx_;
  std::vector<std::vector<double>> sv_val_;

  std::vector<Row> rows_;
  std::vector<int> row_begin_;  // N+2
  std::vector<int> oz_idx_, rz_idx_;
  std::vector<double> oz_val_, rz_val_;

  // Iterate (scaled).
  std::vector<Eigen::VectorXd> x_, u_, pi_;
  std::vector<double> tl_, tu_, ll_, lu_;
  // Residuals.
  std::vector<Eigen::VectorXd> rx_, ru_, rdyn_;
  std::vector<double> rpl_, rpu_, w_, rho_;
  double res_stat_ = 0, res_eq_ = 0, res_ineq_ = 0, mu_ = 0, comp_max_ = 0;
  double lam_max_ = 0;  // the largest multiplier, with the residuals
  int n_sides_ = 0;
  bool res_scaled_ = false;  // residuals scaled by TakeStep, not exact
  // Newton system.
  std::vector<Eigen::VectorXd> gx_, gu_, gw_, hv_;
  std::vector<Eigen::MatrixXd> Lk_, P_;  // Lk_: nw x nur, [S'; L] per stage
  Eigen::MatrixXd hk_;                   // the stage Hessian being factored
  std::vector<Eigen::VectorXd> p_, rht_, prd_;  // prd_: P_{k+1} rdyn_k
  // Step.
  std::vector<Eigen::VectorXd> dx_, du_, da_, pin_;  // pin_: step of pi
  std::vector<double> dtl_, dtu_, dll_, dlu_;
  std::vector<double> rcl_, rcu_;
  // Work.
  Eigen::VectorXd tmpx_, tmpu_;
  Eigen::MatrixXd qt_, st_;  // BuildBaseHessians' work

  std::vector<SparseMatrix> pool_;
  int pool_used_ = 0;
  // Per stage: index into pool_ of A, B, Q, R, S (R, S, A, B: k < N).
  std::vector<int> sa_, sb_, sq_, sr_, ss_;
  std::vector<char> skip_bd_, skip_ab_;  // DetectStructure's work
  const OcpQp* qp_ = nullptr;

  bool have_prev_ = false;
  OcpQpSolution prev_;
};

bool RiccatiIpmSolver::Impl::InputFinite(const OcpQp& qp) const {
  if (!qp.x0.allFinite()) return false;
  for (int k = 0; k <= qp.N; ++k) {
    if (!qp.q[k].allFinite() || !qp.C[k].allFinite() ||
        !FiniteOrInf(qp.lg[k]) || !FiniteOrInf(qp.ug[k]) ||
        !FiniteOrInf(qp.lbx[k]) || !FiniteOrInf(qp.ubx[k])) {
      return false;
    }
    if (k < qp.N &&
        (!qp.b[k].allFinite() || !qp.r[k].allFinite() || !qp.D[k].allFinite() ||
         !FiniteOrInf(qp.lbu[k]) || !FiniteOrInf(qp.ubu[k]))) {
      return false;
    }
  }
  return true;
}

int RiccatiIpmSolver::Impl::AddSparse(const std::vector<Eigen::MatrixXd>& m,
                                      int k, bool* finite) {
  if (k > 0 && SameMatrix(m[k], m[k - 1])) return pool_used_ - 1;
  if (pool_used_ == static_cast<int>(pool_.size())) pool_.emplace_back();
  *finite = pool_[pool_used_].Assign(m[k]) && *finite;
  return pool_used_++;
}

bool RiccatiIpmSolver::Impl::BuildSparse(const OcpQp& qp) {
  // Matrices in the order that lets a repeated one share the copy made
  // just before it.
  pool_used_ = 0;
  bool finite = true;
  sa_.assign(N_, 0);
  sb_.assign(N_, 0);
  sq_.assign(N_ + 1, 0);
  sr_.assign(N_, 0);
  ss_.assign(N_, 0);
  for (int k = 0; k < N_; ++k) sa_[k] = AddSparse(qp.A, k, &finite);
  for (int k = 0; k < N_; ++k) sb_[k] = AddSparse(qp.B, k, &finite);
  for (int k = 0; k <= N_; ++k) sq_[k] = AddSparse(qp.Q, k, &finite);
  for (int k = 0; k < N_; ++k) sr_[k] = AddSparse(qp.R, k, &finite);
  for (int k = 0; k < N_; ++k) ss_[k] = AddSparse(qp.S, k, &finite);
  return finite;
}

double RiccatiIpmSolver::Impl::Objective() const {
  const OcpQp& qp = *qp_;
  double f = 0.0;
  for (int k = 0; k <= N_; ++k) {
    f += 0.5 * pool_[sq_[k]].Bilinear(x_[k], x_[k]) + qp.q[k].dot(x_[k]);
    if (k < N_) {
      f += pool_[ss_[k]].Bilinear(u_[k], x_[k]) +
           0.5 * pool_[sr_[k]].Bilinear(u_[k], u_[k]) + qp.r[k].dot(u_[k]);
    }
  }
  return f;
}

void RiccatiIpmSolver::Impl::DetectStructure(const OcpQp& qp) {
  const int N = qp.N, nx = qp.nx, nu = qp.nu;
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
    for (int k = 0; k < N && ok; ++k) {
      if (skip_bd[k]) continue;
      ok = IsZeroColumn(qp.B[k], i) && qp.R[k](i, i) > 0.0 &&
           (qp.ng == 0 || IsZeroColumn(qp.D[k], i));
      for (int j = 0; j < nu && ok; ++j) {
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
  // State columns equal to a kept input's column in every stage.
  subs_.clear();
  subs_state_.assign(nu, -1);
  for (int j = 0; j < nx; ++j) {
    for (int i : kept_) {
      if (subs_state_[i] >= 0) continue;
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
    for (int r = 0; r < nur_; ++r) br.col(r) = qp.B[k].col(kept_[r]);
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
  kernel_ = kKernelDynamic;
  if (fixed_kernels_) {
    if (Shape2::Matches(nx, nur_, nr_, nc_)) kernel_ = kKernel2;
    if (Shape7::Matches(nx, nur_, nr_, nc_)) kernel_ = kKernel7;
  }
  structure_.fixed_kernel_nx = kernel_ == kKernelDynamic ? 0 : nx;
  // The identity rows only pay at 7 joints (measured: no gain at 2).
  if (kernel_ != kKernel7) id0_ = -1;
  structure_.identity_b_rows = id0_ >= 0 ? nur_ : 0;
}

void RiccatiIpmSolver::Impl::Allocate() {
  if (alloc_N_ == N_ && alloc_nx_ == nx_ && alloc_nu_ == nu_ &&
      alloc_nur_ == nur_ && alloc_nel_ == nel_ && alloc_nr_ == nr_ &&
      alloc_nc_ == nc_) {
    return;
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
  vecs(&gx_, n1, nx_);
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
          const double d = qp.D[k](index, i);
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
      for (int i = 0; i < nu_; ++i) {
        add(k, kBoxU, i, qp.lbu[k](i), qp.ubu[k](i), 1.0);
      }
    }
    for (int i = 0; i < ng_; ++i) {
      const double lo = qp.lg[k](i), up = qp.ug[k](i);
      if (std::isinf(lo) && std::isinf(up)) continue;
      // Variable part: x (k >= 1) and u (k < N); x_0 is data.
      double norm = 0.0;
      if (k >= 1) norm = qp.C[k].row(i).cwiseAbs().maxCoeff();
      if (k < N_ && nu_ > 0) {
        norm = std::max(norm, qp.D[k].row(i).cwiseAbs().maxCoeff());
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
  st.resize(nu_, nx_);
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
      h.row(nx_ + r).head(nx_) = sigma_ * st.row(kept_[r]);
      for (int c = 0; c < nur_; ++c) {
        h(nx_ + r, nx_ + c) = sigma_ * qp.R[k](kept_[r], kept_[c]);
      }
    }
    h.topRightCorner(nx_, nur_) = h.bottomLeftCorner(nur_, nx_).transpose();
    sv_ptr_[k].assign(1, 0);
    sv_idx_[k].clear();
    sv_val_[k].clear();
    for (int s = 0; s < nel_; ++s) {
      const int v = elim_[s];
      hv0_[k](s) = sigma_ * qp.R[k](v, v);
      for (int j = 0; j < nx_; ++j) {
        if (qp.S[k](v, j) != 0.0) {
          sv_idx_[k].push_back(j);
          sv_val_[k].push_back(sigma_ * qp.S[k](v, j));
        }
      }
      sv_ptr_[k].push_back(static_cast<int>(sv_idx_[k].size()));
    }
  }
}

void RiccatiIpmSolver::Impl::InitSlacks(double floor_t, double floor_lam,
                                        bool keep_lam, double cap_comp) {
  auto slack_floor = [&](double lam) {
    return cap_comp > 0.0 ? std::min(floor_t, cap_comp / lam) : floor_t;
  };
  for (size_t e = 0; e < rows_.size(); ++e) {
    const Row& row = rows_[e];
    const double y = RowValue(row);
    if (row.has_lo) {
      ll_[e] = keep_lam ? std::max(ll_[e], floor_lam) : floor_lam;
      tl_[e] = std::max(y - row.lo, slack_floor(ll_[e]));
    } else {
      tl_[e] = ll_[e] = 0.0;
    }
    if (row.has_up) {
      lu_[e] = keep_lam ? std::max(lu_[e], floor_lam) : floor_lam;
      tu_[e] = std::max(row.up - y, slack_floor(lu_[e]));
    } else {
      tu_[e] = lu_[e] = 0.0;
    }
  }
}

void RiccatiIpmSolver::Impl::ColdStart(const OcpQp& qp) {
  // A dynamically feasible trajectory from the input closest to zero.
  x_[0] = qp.x0;
  for (int k = 0; k < N_; ++k) {
    for (int i = 0; i < nu_; ++i) {
      u_[k](i) = std::min(std::max(0.0, qp.lbu[k](i)), qp.ubu[k](i));
    }
    x_[k + 1].noalias() = qp.A[k] * x_[k];
    x_[k + 1].noalias() += qp.B[k] * u_[k];
    x_[k + 1] += qp.b[k];
    pi_[k].setZero();
  }
  // Duals start near sqrt of the largest scaled gradient.
  double gmax = 0.0;
  for (int k = 0; k <= N_; ++k) {
    tmpx_.noalias() = qp.Q[k] * x_[k];
    tmpx_ += qp.q[k];
    if (k < N_) {
      tmpx_.noalias() += qp.S[k].transpose() * u_[k];
      tmpu_.noalias() = qp.R[k] * u_[k];
      tmpu_.noalias() += qp.S[k] * x_[k];
      tmpu_ += qp.r[k];
      if (nu_ > 0) gmax = std::max(gmax, tmpu_.cwiseAbs().maxCoeff());
    }
    if (k >= 1) gmax = std::max(gmax, tmpx_.cwiseAbs().maxCoeff());
  }
  const double lam0 = std::min(1e4, std::max(1.0, std::sqrt(sigma_ * gmax)));
  InitSlacks(1.0, lam0, false);
}

void RiccatiIpmSolver::Impl::WarmStart(const OcpQp& qp, bool close) {
  // The previous problem moved by one stage: shift, repeat the last input
  // and propagate the last state through the last stage's dynamics.
  // Repeating the last state instead left a dynamics residual at the tail
  // (in the MPC a whole torque increment, 1 N m, in the torque history),
  // which the close start then spent iterations on: mean iterations over
  // paper B's MPC runs fell by 0.1-1.2 with the propagation (drag 3.5 ->
  // 2.3).
  const OcpQpSolution& p = prev_;
  x_[0] = qp.x0;
  for (int k = 1; k < N_; ++k) x_[k] = p.x[k + 1];
  for (int k = 0; k < N_; ++k) {
    u_[k] = p.u[std::min(k + 1, N_ - 1)];
    pi_[k] = sigma_ * p.pi[std::min(k + 1, N_ - 1)];
  }
  Eigen::VectorXd& tail = x_[N_];
  tail = qp.b[N_ - 1];
  pool_[sa_[N_ - 1]].MulAdd(x_[N_ - 1], &tail);
  pool_[sb_[N_ - 1]].MulAdd(u_[N_ - 1], &tail);
  for (size_t e = 0; e < rows_.size(); ++e) {
    const Row& row = rows_[e];
    const double f = sigma_ / row.scale;
    int ks = std::min(row.stage + 1, N_);
    const std::vector<Eigen::VectorXd>* lo = &p.lam_lg;
    const std::vector<Eigen::VectorXd>* up = &p.lam_ug;
    if (row.kind == kBoxX) {
      lo = &p.lam_lbx;
      up = &p.lam_ubx;
    } else if (row.kind == kBoxU) {
      lo = &p.lam_lbu;
      up = &p.lam_ubu;
      ks = std::min(row.stage + 1, N_ - 1);
    }
    ll_[e] = f * (*lo)[ks](row.index);
    lu_[e] = f * (*up)[ks](row.index);
  }
  if (close) {
    InitSlacks(kCloseSlackFloor, kCloseMultiplierFloor, true,
               kCloseComplementarity);
  } else {
    // Measured on shifted MPC problems (m = 2, 7): slack floor 0.1 and
    // multiplier floor 1e-3 save 1-2 of 12-13 iterations over a cold
    // start; equal floors of 1e-2 .. 1e-4 save 0-1.
    InitSlacks(kSlackFloor, kMultiplierFloor, true);
  }
}

void RiccatiIpmSolver::Impl::ComputeResiduals(const OcpQp& qp) {
  res_stat_ = res_eq_ = res_ineq_ = 0.0;
  for (int k = 0; k <= N_; ++k) {
    const Eigen::VectorXd& x = x_[k];
    if (k < N_) {
      Eigen::VectorXd& d = rdyn_[k];
      d = qp.b[k] - x_[k + 1];
      pool_[sa_[k]].MulAdd(x, &d);
      pool_[sb_[k]].MulAdd(u_[k], &d);
      res_eq_ = std::max(res_eq_, d.cwiseAbs().maxCoeff());
      Eigen::VectorXd& ru = ru_[k];
      ru = qp.r[k];
      pool_[sr_[k]].MulAdd(u_[k], &ru);
      pool_[ss_[k]].MulAdd(x, &ru);
      ru *= sigma_;
    }
    if (k >= 1) {
      Eigen::VectorXd& rx = rx_[k];
      rx = qp.q[k];
      pool_[sq_[k]].MulAdd(x, &rx);
      if (k < N_) pool_[ss_[k]].MulTAdd(u_[k], &rx);
      rx *= sigma_;
    }
  }
  double comp = 0.0, lam_max = 0.0;
  comp_max_ = 0.0;
  for (size_t e = 0; e < rows_.size(); ++e) {
    const Row& row = rows_[e];
    const double y = RowValue(row);
    double net = 0.0;
    lam_max = std::max({lam_max, ll_[e], lu_[e]});
    if (row.has_lo) {
      rpl_[e] = y - row.lo - tl_[e];
      res_ineq_ = std::max(res_ineq_, std::abs(rpl_[e]));
      comp += ll_[e] * tl_[e];
      comp_max_ = std::max(comp_max_, ll_[e] * tl_[e]);
      net -= ll_[e];
    }
    if (row.has_up) {
      rpu_[e] = row.up - y - tu_[e];
      res_ineq_ = std::max(res_ineq_, std::abs(rpu_[e]));
      comp += lu_[e] * tu_[e];
      comp_max_ = std::max(comp_max_, lu_[e] * tu_[e]);
      net += lu_[e];
    }
    const int k = row.stage;
    RowScatter(row, net, &rx_[k], k < N_ ? &ru_[k] : &tmpu_);
  }
  lam_max_ = lam_max;
  mu_ = n_sides_ > 0 ? comp / n_sides_ : 0.0;
  // Full stationarity (with the pi terms): the Newton step's dynamics
  // multiplier is then the step of pi.
  for (int k = 0; k <= N_; ++k) {
    if (k < N_ && nu_ > 0) {
      pool_[sb_[k]].MulTAdd(pi_[k], &ru_[k]);
      res_stat_ = std::max(res_stat_, ru_[k].cwiseAbs().maxCoeff());
    }
    if (k >= 1) {
      rx_[k] -= pi_[k - 1];
      if (k < N_) pool_[sa_[k]].MulTAdd(pi_[k], &rx_[k]);
      res_stat_ = std::max(res_stat_, rx_[k].cwiseAbs().maxCoeff());
    }
  }
  res_scaled_ = false;
}

void RiccatiIpmSolver::Impl::TakeStep(double alpha, bool scale) {
  // With scale: a step of length alpha along an exact Newton direction
  // leaves (1 - alpha) of every linear residual (dynamics, stationarity, the
  // slacks' rows); the maxima scale with them (rounding is monotone).
  const double f = 1.0 - alpha;
  for (int k = 0; k < N_; ++k) {
    x_[k + 1] += alpha * dx_[k + 1];
    u_[k] += alpha * du_[k];
    pi_[k] += alpha * pin_[k];
    if (scale) {
      rdyn_[k] *= f;
      ru_[k] *= f;
      rx_[k + 1] *= f;
    }
  }
  // Complementarity is not linear: recomputed (with scale).
  double comp = 0.0, comp_max = 0.0, lam_max = 0.0;
  for (size_t e = 0; e < rows_.size(); ++e) {
    if (rows_[e].has_lo) {
      tl_[e] += alpha * dtl_[e];
      ll_[e] += alpha * dll_[e];
    }
    if (rows_[e].has_up) {
      tu_[e] += alpha * dtu_[e];
      lu_[e] += alpha * dlu_[e];
    }
    if (!scale) continue;
    rpl_[e] *= f;
    rpu_[e] *= f;
    const double cl = ll_[e] * tl_[e], cu = lu_[e] * tu_[e];
    comp += cl + cu;  // zero for a missing side
    comp_max = std::max({comp_max, cl, cu});
    lam_max = std::max({lam_max, ll_[e], lu_[e]});
  }
  if (!scale) return;
  res_stat_ *= f;
  res_eq_ *= f;
  res_ineq_ *= f;
  comp_max_ = comp_max;
  lam_max_ = lam_max;
  mu_ = n_sides_ > 0 ? comp / n_sides_ : 0.0;
  res_scaled_ = true;
}

void RiccatiIpmSolver::Impl::ComputeWeights() {
  for (size_t e = 0; e < rows_.size(); ++e) {
    double w = 0.0;
    if (rows_[e].has_lo) w += ll_[e] / tl_[e];
    if (rows_[e].has_up) w += lu_[e] / tu_[e];
    w_[e] = w;
    rcl_[e] = ll_[e] * tl_[e];
    rcu_[e] = lu_[e] * tu_[e];
  }
}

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
  // step (only its factor columns are kept): fixed-size kernels for the MPC
  // shapes (2 and 7 joints), the dynamic-size one otherwise.
  AssembleStage(N_, hk_.data());
  P_[N_] = hk_.topLeftCorner(nx_, nx_);
  return WithKernel(kernel_, [this](auto s) {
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
  for (int k = 0; k <= N_; ++k) {
    if (k >= 1) gx_[k] = rx_[k];
    if (k < N_) gu_[k] = ru_[k];
  }
  for (size_t e = 0; e < rows_.size(); ++e) {
    const Row& row = rows_[e];
    double rho = 0.0;
    if (row.has_lo) rho += (rc_l[e] + ll_[e] * rpl_[e]) / tl_[e];
    if (row.has_up) rho -= (rc_u[e] + lu_[e] * rpu_[e]) / tu_[e];
    rho_[e] = rho;
    const int k = row.stage;
    RowScatter(row, rho, &gx_[k], k < N_ ? &gu_[k] : &tmpu_);
  }
  for (int k = 0; k <= N_; ++k) {
    Eigen::VectorXd& g = gw_[k];
    if (k >= 1) {
      g.head(nx_) = gx_[k];
    } else {
      g.head(nx_).setZero();  // x_0 is fixed
    }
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
  WithKernel(kernel_, [this](auto s) {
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

double RiccatiIpmSolver::Impl::ForwardAndRowSteps(
    const std::vector<double>& rc_l, const std::vector<double>& rc_u) {
  WithKernel(kernel_, [this](auto s) {
    using S = decltype(s);
    this->template ForwardT<S::kNx, S::kNu, S::kNr, S::kNc>();
  });
  double alpha = kInf;  // uncapped, so that tau * alpha may still reach 1
  auto limit = [&alpha](double v, double dv) {
    if (dv < 0.0) alpha = std::min(alpha, -v / dv);
  };
  for (size_t e = 0; e < rows_.size(); ++e) {
    const Row& row = rows_[e];
    const int k = row.stage;
    const double dy = RowDot(row, dx_[k], k < N_ ? du_[k] : tmpu_);
    if (row.has_lo) {
      const double dt = dy + rpl_[e];
      const double dl = -(rc_l[e] + ll_[e] * dt) / tl_[e];
      dtl_[e] = dt;
      dll_[e] = dl;
      limit(tl_[e], dt);
      limit(ll_[e], dl);
    }
    if (row.has_up) {
      const double dt = -dy + rpu_[e];
      const double dl = -(rc_u[e] + lu_[e] * dt) / tu_[e];
      dtu_[e] = dt;
      dlu_[e] = dl;
      limit(tu_[e], dt);
      limit(lu_[e], dl);
    }
  }
  return alpha;
}

template <int NX, int NU, int NR, int NC>
void RiccatiIpmSolver::Impl::ForwardT() {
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
    Eigen::Map<VecX> pin(pin_[k].data(), nx);
    pin = Eigen::Map<const VecX>(p_[k + 1].data(), nx);
    pin.noalias() += Eigen::Map<const MatXX>(P_[k + 1].data(), nx, nx) * dn;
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

// A Farkas certificate from the (normalised) multipliers: G'pi + J'(lu - ll)
// ~ 0 over the free variables while -pi'c + lu'(up - a0) - ll'(lo - a0) < 0
// proves that no point satisfies the constraints.
bool RiccatiIpmSolver::Impl::CertifiedInfeasible(const OcpQp& qp) {
  double nu = 0.0;
  for (size_t e = 0; e < rows_.size(); ++e) nu = std::max({nu, ll_[e], lu_[e]});
  if (!(nu > 0.0)) return false;
  double gap = 0.0;
  for (int k = 0; k < N_; ++k) {
    tmpx_ = qp.b[k];
    if (k == 0) tmpx_.noalias() += qp.A[0] * qp.x0;
    gap -= pi_[k].dot(tmpx_);
  }
  std::vector<Eigen::VectorXd> fx(N_ + 1, Eigen::VectorXd::Zero(nx_));
  std::vector<Eigen::VectorXd> fu(N_, Eigen::VectorXd::Zero(nu_));
  for (int k = 0; k <= N_; ++k) {
    if (k < N_) fu[k].noalias() = qp.B[k].transpose() * pi_[k];
    if (k >= 1) {
      fx[k] = -pi_[k - 1];
      if (k < N_) fx[k].noalias() += qp.A[k].transpose() * pi_[k];
    }
  }
  for (size_t e = 0; e < rows_.size(); ++e) {
    const Row& row = rows_[e];
    const int k = row.stage;
    const double net =
        (row.has_up ? lu_[e] : 0.0) - (row.has_lo ? ll_[e] : 0.0);
    double a0 = 0.0;
    for (int j = row.oz_begin; j < row.oz_end; ++j) {
      const int i = oz_idx_[j];
      if (i < nx_) {
        if (k == 0) {
          a0 += oz_val_[j] * qp.x0(i);
        } else {
          fx[k](i) += net * oz_val_[j];
        }
      } else {
        fu[k](i - nx_) += net * oz_val_[j];
      }
    }
    if (row.has_up) gap += lu_[e] * (row.up - a0);
    if (row.has_lo) gap -= ll_[e] * (row.lo - a0);
  }
  double res = 0.0;
  for (int k = 0; k <= N_; ++k) {
    if (k >= 1) res = std::max(res, fx[k].cwiseAbs().maxCoeff());
    if (k < N_ && nu_ > 0) res = std::max(res, fu[k].cwiseAbs().maxCoeff());
  }
  return res / nu < 1e-6 && gap / nu < -1e-6;
}

void RiccatiIpmSolver::Impl::FillSolution(const OcpQp& qp,
                                          OcpQpSolution* sol) const {
  const int N = qp.N;
  sol->x = x_;
  sol->u = u_;
  sol->pi.resize(N);
  for (int k = 0; k < N; ++k) sol->pi[k] = pi_[k] / sigma_;
  // Zeroed in place: no allocation when *sol already has these shapes.
  auto zeros = [N](std::vector<Eigen::VectorXd>* v, int n) {
    v->resize(N + 1);
    for (Eigen::VectorXd& e : *v) e.setZero(n);
  };
  zeros(&sol->lam_lbx, nx_);
  zeros(&sol->lam_ubx, nx_);
  zeros(&sol->lam_lbu, nu_);
  zeros(&sol->lam_ubu, nu_);
  zeros(&sol->lam_lg, ng_);
  zeros(&sol->lam_ug, ng_);
  for (size_t e = 0; e < rows_.size(); ++e) {
    const Row& row = rows_[e];
    const double f = row.scale / sigma_;
    std::vector<Eigen::VectorXd>* lo = &sol->lam_lg;
    std::vector<Eigen::VectorXd>* up = &sol->lam_ug;
    if (row.kind == kBoxX) {
      lo = &sol->lam_lbx;
      up = &sol->lam_ubx;
    } else if (row.kind == kBoxU) {
      lo = &sol->lam_lbu;
      up = &sol->lam_ubu;
    }
    if (row.has_lo) (*lo)[row.stage](row.index) = f * ll_[e];
    if (row.has_up) (*up)[row.stage](row.index) = f * lu_[e];
  }
  sol->objective = Objective();
}

void RiccatiIpmSolver::Impl::Solve(const OcpQp& qp, OcpQpSolution* out) {
  OcpQpSolution& sol = *out;
  N_ = qp.N;
  nx_ = qp.nx;
  nu_ = qp.nu;
  ng_ = qp.ng;
  structure_.warm_started = false;
  qp_ = &qp;
  if (!InputFinite(qp) || !BuildSparse(qp)) {
    sol = OcpQpSolution();
    sol.status = QpStatus::kNumericalError;
    have_prev_ = false;
    return;
  }
  // Objective scale: the largest state weight becomes 1 (the largest input
  // weight when no state is weighted). Not the largest input weight: a
  // soft constraint's slack penalty (1e12 in the MPC) would then shrink the
  // tracking terms so far that the tolerance no longer resolves them (the
  // closed loop chattered against an active output bound).
  double qmax = 0.0, rmax = 0.0;
  for (int k = 0; k <= N_; ++k) {
    if (nx_ > 0)
      qmax = std::max(qmax, qp.Q[k].diagonal().cwiseAbs().maxCoeff());
    if (k < N_ && nu_ > 0) {
      rmax = std::max(rmax, qp.R[k].diagonal().cwiseAbs().maxCoeff());
    }
  }
  const double hmax = qmax > 0.0 ? qmax : rmax;
  sigma_ = hmax > 0.0 ? 1.0 / hmax : 1.0;

  DetectStructure(qp);
  Allocate();
  const bool rows_ok = BuildRows(qp);
  BuildBaseHessians(qp);

  const bool warm = opt_.warm_start && have_prev_ &&
                    prev_.x.size() == static_cast<size_t>(N_ + 1) &&
                    prev_.x[0].size() == nx_ && prev_.u[0].size() == nu_ &&
                    prev_.lam_lg[0].size() == ng_;
  // Warm starts begin close to the previous answer: its inactive rows keep
  // their small multipliers (~1e-10 scaled in the MPC) instead of being
  // raised to 1e-3, which restarted the barrier far from the answer. Mean
  // iterations over paper B's MPC runs, conservative -> close: tracking
  // 4.0 -> 1.5 (2 joints) and 4.0 -> 1.8 (7 joints), drag 4.0 -> 2.3,
  // constraint 7.3 -> 7.0 (docs/PERFORMANCE.md). A problem that moved
  // further (a newly active bound) can stall from there: after a step
  // shorter than kCloseMinStep, or kCloseMaxIterations iterations, the
  // solve restarts from the same shifted point with the conservative
  // floors.
  bool close_warm = false, deep = false;
  if (warm) {
    close_warm = opt_.close_warm_start;
    WarmStart(qp, close_warm);
  } else {
    ColdStart(qp);
  }
  structure_.warm_started = warm;

  QpStatus status = QpStatus::kMaxIterations;
  int iter = 0;
  if (!rows_ok) status = QpStatus::kInfeasible;
  const double tol = opt_.tolerance;
  // The largest, not the mean, complementarity: one loose bound with a weak
  // cost (dtau: R = 0.02 against Q = 1e8) would otherwise keep a barrier
  // force that moves u_0 visibly.
  auto converged = [&] {
    return res_stat_ <= tol && res_eq_ <= tol && res_ineq_ <= tol &&
           comp_max_ <= (deep ? kDeepComplementarity * tol : tol);
  };
  auto restart_conservative = [&](bool go_deep) {
    WarmStart(qp, false);
    ComputeResiduals(qp);
    close_warm = false;
    deep = go_deep;
  };
  if (rows_ok) ComputeResiduals(qp);
  while (rows_ok) {
    // Scaled residuals that pass are confirmed by exact ones (which the
    // iteration continues from when they do not pass).
    if (res_scaled_ && converged()) ComputeResiduals(qp);
    if (!std::isfinite(res_stat_ + res_eq_ + res_ineq_ + mu_)) {
      status = QpStatus::kNumericalError;
      break;
    }
    if (converged()) {
      status = QpStatus::kSolved;
      break;
    }
    if (close_warm && iter >= kCloseMaxIterations) {
      restart_conservative(true);
      continue;
    }
    if (iter >= opt_.max_iterations ||
        (lam_max_ > kLargeMultiplier && res_ineq_ > tol)) {
      if (CertifiedInfeasible(qp)) {
        status = QpStatus::kInfeasible;
        break;
      }
      if (iter >= opt_.max_iterations) break;
    }
    // Predictor (affine scaling) step.
    ComputeWeights();
    if (!FactorAll()) {
      status = QpStatus::kNumericalError;
      break;
    }
    ComputeGradient(rcl_, rcu_);
    SolveVector();
    double max_step = ForwardAndRowSteps(rcl_, rcu_);
    const double alpha_aff = std::min(1.0, max_step);
    // Centering from the predicted complementarity, then the corrector
    // with the second-order term dlam_aff * dt_aff.
    double mu_aff = 0.0;
    for (size_t e = 0; e < rows_.size(); ++e) {
      if (rows_[e].has_lo) {
        mu_aff +=
            (ll_[e] + alpha_aff * dll_[e]) * (tl_[e] + alpha_aff * dtl_[e]);
      }
      if (rows_[e].has_up) {
        mu_aff +=
            (lu_[e] + alpha_aff * dlu_[e]) * (tu_[e] + alpha_aff * dtu_[e]);
      }
    }
    if (n_sides_ > 0) {
      mu_aff /= n_sides_;
      const double ratio = mu_ > 0.0 ? mu_aff / mu_ : 0.0;
      const double centering = std::min(1.0, ratio * ratio * ratio);
      for (size_t e = 0; e < rows_.size(); ++e) {
        rcl_[e] = ll_[e] * tl_[e] + dll_[e] * dtl_[e] - centering * mu_;
        rcu_[e] = lu_[e] * tu_[e] + dlu_[e] * dtu_[e] - centering * mu_;
      }
      ComputeGradient(rcl_, rcu_);
      SolveVector();
      max_step = ForwardAndRowSteps(rcl_, rcu_);
    }
    const double alpha = std::min(1.0, kStepToBoundary * max_step);
    if (close_warm && alpha < kCloseMinStep) {
      // The iteration counts (its factorisation was paid for).
      ++iter;
      restart_conservative(false);
      continue;
    }
    TakeStep(alpha, !exact_residuals_);
    ++iter;
    if (exact_residuals_) ComputeResiduals(qp);
  }
  FillSolution(qp, &sol);
  sol.status = status;
  sol.iterations = iter;
  if (status == QpStatus::kSolved) {
    prev_ = sol;
    have_prev_ = true;
  } else {
    have_prev_ = false;
  }
}

RiccatiIpmSolver::RiccatiIpmSolver(const QpSolverOptions& options) {
  if (options.max_iterations < 1) {
    throw std::invalid_argument(
        "RiccatiIpmSolver: max_iterations: expected >= 1, got " +
        std::to_string(options.max_iterations));
  }
  if (!(options.tolerance > 0.0) || !std::isfinite(options.tolerance)) {
    throw std::invalid_argument(
        "RiccatiIpmSolver: tolerance: expected a positive finite value, got " +
        std::to_string(options.tolerance));
  }
  impl_ = std::make_unique<Impl>(options);
}

RiccatiIpmSolver::~RiccatiIpmSolver() = default;

OcpQpSolution RiccatiIpmSolver::Solve(const OcpQp& qp) {
  OcpQpSolution sol;
  impl_->Solve(qp, &sol);
  return sol;
}

void RiccatiIpmSolver::SolveInto(const OcpQp& qp, OcpQpSolution* out) {
  impl_->Solve(qp, out);
}

void RiccatiIpmSolver::Reset() { impl_->Reset(); }

void RiccatiIpmSolver::set_fixed_kernels(bool enabled) {
  impl_->set_fixed_kernels(enabled);
}

void RiccatiIpmSolver::set_exact_residuals(bool enabled) {
  impl_->set_exact_residuals(enabled);
}

const RiccatiIpmSolver::Structure& RiccatiIpmSolver::last_structure() const {
  return impl_->structure();
}

}  // namespace ortholab
