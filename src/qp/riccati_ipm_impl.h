// The Riccati interior-point solver's workspace and the declarations of its
// parts, each in its own file (the seams of hpipm's OCP QP IPM):
//   riccati_structure.cc  structure detection, compressed copies, rows,
//                         base Hessians
//   sparse_matrix.cc      the compressed stage matrices (sparse_matrix.h)
//   riccati_factor.cc     the Riccati factorisation and its vector solves
//   ipm_core.cc           barrier weights, residuals, predictor and
//                         corrector targets, step length, variable update,
//                         infeasibility certificate, the returned solution
//   riccati_ipm.cc        the iteration loop and the cold and warm starts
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
// Newton-system coordinates: with F the substitution (u_i = a_i - x_j), the
// LQ problem is written in (x, a) where a = u - F x; eliminated inputs are
// then removed by a Schur complement on their (diagonal) Hessian.
#pragma once

#include <Eigen/Dense>
#include <limits>
#include <utility>
#include <vector>

#include "qp/ipm_options.h"
#include "qp/ocp_qp.h"
#include "qp/riccati_ipm.h"
#include "qp/sparse_matrix.h"

namespace ortholab {
namespace riccati {

constexpr double kInf = std::numeric_limits<double>::infinity();

enum RowKind { kBoxX = 0, kBoxU = 1, kGeneral = 2 };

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

}  // namespace riccati

using riccati::kBoxU;
using riccati::kBoxX;
using riccati::kGeneral;
using riccati::kInf;
using riccati::Row;
using riccati::SparseMatrix;

class RiccatiIpmSolver::Impl {
 public:
  Impl(const QpSolverOptions& options, const IpmOptions& ipm)
      : opt_(options), ipm_(ipm) {}

  void Solve(const OcpQp& qp, OcpQpSolution* out);
  void Reset() {
    have_prev_ = false;
    hessian_cached_ = rows_cached_ = base_cached_ = false;
  }
  const Structure& structure() const { return structure_; }
  void set_fixed_kernels(bool enabled) { fixed_kernels_ = enabled; }
  void set_exact_residuals(bool enabled) { exact_residuals_ = enabled; }

 private:
  // With constraints false, only what is read every solve (x0, b, q, r,
  // the slacks' z) is checked: the rest was checked when it was cached.
  bool InputFinite(const OcpQp& qp, bool constraints) const;
  // Compressed copies of Q, R, S (unless hessian_cached_), then A, B (a
  // stage equal to the previous one shares its copy); false when an entry
  // is not finite.
  bool BuildSparse(const OcpQp& qp);
  // Drops what the solver derived from parts of qp that qp.changed, its
  // shape or its structure say are out of date.
  void InvalidateCaches(const OcpQp& qp);
  int AddSparse(const std::vector<Eigen::MatrixXd>& m, int k, bool* finite,
                int extra_rows = 0, int extra_cols = 0,
                const double* tail = nullptr);
  // The soft constraints as the solver sees them: slack j is input
  // nu_in_ + j, its row coefficients are soft_coef_ (ng x ns), its linear
  // weights the tail of r1_[k].
  void BuildSoft(const OcpQp& qp);
  // Entries of R, D and r over the inputs and slacks.
  double RAt(const OcpQp& qp, int k, int i, int j) const {
    if (i < nu_in_ && j < nu_in_) return qp.R[k](i, j);
    return i == j && i >= nu_in_ ? soft_Z_[i - nu_in_] : 0.0;
  }
  double DAt(const OcpQp& qp, int k, int row, int i) const {
    return i < nu_in_ ? qp.D[k](row, i) : soft_coef_(row, i - nu_in_);
  }
  const Eigen::VectorXd& R1(const OcpQp& qp, int k) const {
    return ns_ > 0 ? r1_[k] : qp.r[k];
  }
  // qp with its slacks packed into the inputs (qp itself without soft
  // constraints), for the rarely run dense passes (cold start,
  // infeasibility certificate).
  const OcpQp& Packed(const OcpQp& qp);
  double Objective() const;
  void DetectStructure(const OcpQp& qp);
  // True when it (re)allocated, which clears the base Hessians.
  bool Allocate();
  // False when a row is infeasible on its own (lo > up, constant rows).
  bool BuildRows(const OcpQp& qp);
  void BuildBaseHessians(const OcpQp& qp);
  void ColdStart(const OcpQp& qp);
  // The previous answer shifted by one stage, with the close or the
  // conservative floors of ipm_ (see IpmOptions).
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
  // Mehrotra's centering: the corrector's complementarity targets rcl_,
  // rcu_ from the predictor step (of length alpha_aff) in dtl_ .. dlu_;
  // false when there is no inequality (no corrector).
  bool SetCorrectorTargets(double alpha_aff);
  // Gradient, backward and forward passes for the complementarity targets
  // (rc_l, rc_u), then the row steps: the longest step to the boundary.
  // with_pi: also the step of pi (only a step that is taken needs it).
  double NewtonStep(const std::vector<double>& rc_l,
                    const std::vector<double>& rc_u, bool with_pi);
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
  void ForwardT(bool with_pi);
  // The forward pass: dx_, du_ and, with_pi, the step of pi.
  void Forward(bool with_pi = true);
  // The forward pass, then the slack and multiplier steps of each row and,
  // in the same pass, the longest step to the boundary (uncapped).
  double ForwardAndRowSteps(const std::vector<double>& rc_l,
                            const std::vector<double>& rc_u, bool with_pi);
  // The exact active-set polish (QpSolverOptions::polish,
  // riccati_polish.cc) of a converged iterate with exact residuals; the
  // iterate is kept when the polished point fails its checks at `tol`.
  void Polish(double tol);
  // The gradient of the Newton system from rho_ (one value per row, as
  // ComputeGradient computes it from complementarity targets).
  void GradientFromRho();
  bool CertifiedInfeasible(const OcpQp& qp);
  void FillSolution(const OcpQp& qp, OcpQpSolution* sol) const;

  QpSolverOptions opt_;
  IpmOptions ipm_;
  Structure structure_;
  bool fixed_kernels_ = true;
  bool exact_residuals_ = false;
  int kernel_ = 0;  // an id of riccati_kernels.h

  // nu_: inputs and slacks (nu_in_ + ns_), the solver's input vector.
  int N_ = 0, nx_ = 0, nu_ = 0, ng_ = 0, nur_ = 0, nel_ = 0, nw_ = 0;
  int nu_in_ = 0, ns_ = 0;
  std::vector<double> soft_Z_;
  Eigen::MatrixXd soft_coef_;
  std::vector<Eigen::VectorXd> r1_;  // N: [r_k; z] when there are slacks
  OcpQp packed_;
  bool packed_valid_ = false;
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
  std::vector<Eigen::VectorXd> gu_, gw_, hv_;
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

  // Polish (riccati_polish.cc): per row the side held and its target.
  std::vector<signed char> polish_side_;
  std::vector<double> polish_target_;

  bool have_prev_ = false;
  OcpQpSolution prev_;

  // What is kept from one solve to the next while qp.changed allows it
  // (OcpQpChanges): the compressed Q, R, S (the first hess_pool_ entries of
  // pool_) and sigma_; the rows and whether they were feasible; the base
  // Hessians. Each is valid for the shape and structure saved with it.
  bool hessian_cached_ = false, rows_cached_ = false, base_cached_ = false;
  bool rows_feasible_ = false;
  int hess_pool_ = 0;
  int cache_N_ = -1, cache_nx_ = -1, cache_nu_ = -1, cache_ns_ = -1,
      cache_ng_ = -1;
  std::vector<int> cache_elim_, cache_kept_;
  std::vector<std::pair<int, int>> cache_subs_;
};

}  // namespace ortholab
