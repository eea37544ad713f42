// The Riccati interior-point solver's class (its state is grouped in
// riccati_state.h) and the declarations of its parts, each in its own file (the
// seams of hpipm's OCP QP IPM):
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

#include "qp/riccati_ipm.h"
#include "qp/riccati_state.h"

namespace ortholab {

using riccati::kBoxU;
using riccati::kBoxX;
using riccati::kGeneral;
using riccati::kInf;
using riccati::Row;
using riccati::SparseMatrix;

class RiccatiIpmSolver::Impl {
 public:
  Impl(const QpSolverOptions& options, const IpmOptions& ipm)
      : opt_{options, ipm} {
    opt_.isa = ActiveKernelIsa();
  }

  void Solve(const OcpQp& qp, OcpQpSolution* out);
  void Reset() {
    have_prev_ = have_exact_ = prev_is_exact_ = false;
    polish_.last.clear();
    polish_.prefer_last = false;
    cache_.hessian = cache_.rows = cache_.base = false;
  }
  const Structure& structure() const { return structure_; }
  void set_fixed_kernels(bool enabled) { opt_.fixed_kernels = enabled; }
  void set_exact_residuals(bool enabled) { opt_.exact_residuals = enabled; }
  void set_reuse_rounds(bool enabled) { opt_.reuse_rounds = enabled; }
  void set_local_rounds(bool enabled) { opt_.local_rounds = enabled; }
  void set_extend_runs(bool enabled) { opt_.extend_runs = enabled; }
  void set_sign_tolerance(bool enabled) { opt_.sign_tolerance = enabled; }
  void set_try_last_set(bool enabled) { opt_.try_last_set = enabled; }
  void set_kernel_isa(KernelIsa isa) { opt_.isa = isa; }
  KernelIsa kernel_isa() const { return opt_.isa; }
  // RiccatiIpmSolver::FactorLastSolve.
  bool FactorLastSolve() { return alloc_.N > 0 && FactorAll(); }

 private:
  // With constraints false, only what is read every solve (x0, b, q, r,
  // the slacks' z) is checked: the rest was checked when it was cached.
  bool InputFinite(const OcpQp& qp, bool constraints) const;
  // Compressed copies of Q, R, S (unless cache_.hessian), then A, B (a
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
  // dim_.nu_in + j, its row coefficients are soft_.coef (ng x ns), its linear
  // weights the tail of soft_.r1[k].
  void BuildSoft(const OcpQp& qp);
  // Entries of R, D and r over the inputs and slacks.
  double RAt(const OcpQp& qp, int k, int i, int j) const {
    if (i < dim_.nu_in && j < dim_.nu_in) return qp.R[k](i, j);
    return i == j && i >= dim_.nu_in ? soft_.Z[i - dim_.nu_in] : 0.0;
  }
  double DAt(const OcpQp& qp, int k, int row, int i) const {
    return i < dim_.nu_in ? qp.D[k](row, i) : soft_.coef(row, i - dim_.nu_in);
  }
  const Eigen::VectorXd& R1(const OcpQp& qp, int k) const {
    return dim_.ns > 0 ? soft_.r1[k] : qp.r[k];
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
  // The previous answer p shifted by one stage, with the close or the
  // conservative floors of opt_.ipm (see IpmOptions); with seed_sides, the
  // sides whose shifted multiplier is positive become the polish's held
  // sides (polish_.side) before the floors apply.
  void WarmStart(const OcpQp& qp, bool close, const OcpQpSolution& p,
                 bool seed_sides = false);
  // polish_.side from it_.lam_lo, it_.lam_up: a side with a positive
  // multiplier is held (the lower one when both are).
  void SeedPolishSides();
  // Slacks from the row values, raised to floor_t; multipliers raised to
  // floor_lam (keep_lam) or set to it. With cap_comp > 0 a slack's floor
  // is lowered to cap_comp / lam, so that no pair starts with a larger
  // product.
  void InitSlacks(double floor_t, double floor_lam, bool keep_lam,
                  double cap_comp = 0.0);
  double RowValue(const Row& row) const {
    return RowDot(row, it_.x[row.stage],
                  row.stage < dim_.N ? it_.u[row.stage] : tmp_.u);
  }
  // a'(x, u) of a row; box rows (one unit coefficient) without the loop.
  double RowDot(const Row& row, const Eigen::VectorXd& x,
                const Eigen::VectorXd& u) const {
    if (row.kind == kBoxX) return x(row.index);
    if (row.kind == kBoxU) return u(row.index);
    // The x coefficients, then the u ones (no branch per coefficient).
    double y = 0.0;
    for (int e = row.oz_begin; e < row.oz_mid; ++e) {
      y += ineq_.z_val[e] * x(ineq_.z_idx[e]);
    }
    for (int e = row.oz_mid; e < row.oz_end; ++e) {
      y += ineq_.z_val[e] * u(ineq_.z_idx[e] - dim_.nx);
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
        (*gx)(ineq_.z_idx[j]) += v * ineq_.z_val[j];
      }
    }
    for (int j = row.oz_mid; j < row.oz_end; ++j) {
      (*gu)(ineq_.z_idx[j] - dim_.nx) += v * ineq_.z_val[j];
    }
  }
  // Residuals at the iterate; res_.stat and res_.rx, res_.ru are the full
  // stationarity (with the pi terms).
  void ComputeResiduals(const OcpQp& qp);
  // The step of length alpha; with scale, the residuals after it from the
  // current ones, in the same passes.
  void TakeStep(double alpha, bool scale);
  // Barrier weights and the predictor's complementarity targets.
  void ComputeWeights();
  // Mehrotra's centering: the corrector's complementarity targets vec_.rc_lo,
  // vec_.rc_up from the predictor step (of length alpha_aff) in step_.t_lo ..
  // step_.lam_up; false when there is no inequality (no corrector).
  bool SetCorrectorTargets(double alpha_aff);
  // Gradient, backward and forward passes for the complementarity targets
  // (rc_l, rc_u), then the row steps: the longest step to the boundary.
  // with_pi: also the step of pi (only a step that is taken needs it).
  double NewtonStep(const std::vector<double>& rc_l,
                    const std::vector<double>& rc_u, bool with_pi);
  void AssembleStage(int k, double* hd);
  // The backward sweep from stage `top` (dim_.N: all of it) down to 0;
  // with top < dim_.N the stages above it keep their factors (P, [S'; L],
  // the eliminated Hessians), which must be those of the same weights and
  // data: a stage's factor depends only on P_{k+1} and the stage's own
  // data and weights, so the result has the bits of a full sweep.
  bool FactorAll(int top);
  bool FactorAll() { return FactorAll(dim_.N); }
  template <int NX, int NU, int NR, int NC>
  bool Sweep(int top);
  // Sweep's fixed-size stages on the AVX2 + FMA path (riccati_factor.cc).
  bool SweepAvx2(int top, double* pb, double* pa);
  void ComputeGradient(const std::vector<double>& rc_l,
                       const std::vector<double>& rc_u);
  // The backward vector pass over stages top .. 0 (top >= N: all); the
  // stages above keep their vectors (vec_.p, vec_.rht), which are those
  // of the same factors and gradient.
  void SolveVector(int top);
  void SolveVector() { SolveVector(dim_.N); }
  template <int NX, int NU, int NR, int NC>
  void SolveVectorT(int top);
  template <int NX, int NU, int NR, int NC>
  void ForwardT(int begin, int end, bool with_pi);
  // The forward pass: step_.x, step_.u and, with_pi, the step of pi.
  void Forward(bool with_pi = true);
  // The forward pass's stages begin .. end - 1 (step_.u[k], step_.x[k + 1]),
  // from step_.x[begin] (zero when begin is 0); no step of pi. Stages
  // 0 .. k - 1 and then k .. N - 1 are Forward(false)'s bits.
  void ForwardStages(int begin, int end);
  // The step of pi from the forward pass's step_.x (as Forward(true)).
  void PiSteps();
  template <int NX>
  void PiStepsT();
  // The forward pass, then the slack and multiplier steps of each row and,
  // in the same pass, the longest step to the boundary (uncapped).
  double ForwardAndRowSteps(const std::vector<double>& rc_l,
                            const std::vector<double>& rc_u, bool with_pi);
  // The exact active-set polish (QpSolverOptions::polish,
  // riccati_polish.cc) of an iterate with exact residuals, from the sides
  // its barrier weights suggest or (seeded) from polish_.side as set; the
  // iterate is kept when the polished point fails its checks at `tol`.
  // True when the polished point was taken.
  bool Polish(double tol, bool seeded);
  // After a failed polish round: from polish_.grow and polish_.grown, the
  // sides further along each growing run of held sides, held in
  // polish_.side (RiccatiIpmSolver::set_extend_runs).
  void ExtendGrowingRuns();
  // The gradient of the Newton system from vec_.rho (one value per row, as
  // ComputeGradient computes it from complementarity targets), at stages
  // top .. 0 (top >= N: all); a stage's gradient reads only its rows.
  void GradientFromRho(int top);
  void GradientFromRho() { GradientFromRho(dim_.N); }
  bool CertifiedInfeasible(const OcpQp& qp);
  void FillSolution(OcpQpSolution* sol) const;

  riccati::Options opt_;
  Structure structure_;  // what the last solve found (statistics)
  riccati::Dims dim_;
  riccati::Dims alloc_ = riccati::kNoDims;  // the shape allocated for
  riccati::SoftData soft_;
  riccati::StageMatrices mat_;
  riccati::Reduction red_;
  riccati::Inequalities ineq_;
  riccati::Iterate it_;
  riccati::Iterate step_;  // the Newton step of it_
  riccati::Residuals res_;
  riccati::Factorisation fac_;
  riccati::VectorPass vec_;
  riccati::Scratch tmp_;
  riccati::PolishWork polish_;
  riccati::Caches cache_;
  const OcpQp* qp_ = nullptr;  // the QP being solved

  // The warm start: the last solve's answer (the IPM iterate before a
  // polish, or the exact answer of an active-set finish: prev_is_exact_).
  bool have_prev_ = false;
  bool prev_is_exact_ = false;
  OcpQpSolution prev_;
  // The last accepted polish's answer (when not prev_ itself), whose
  // active sides seed the next solve's active-set finish.
  bool have_exact_ = false;
  OcpQpSolution prev_exact_;
  // SweepAvx2's stage matrices, packed per distinct (A, B) at each sweep:
  // A's block transposed (nc x nr), then B's used rows transposed.
  std::vector<double> packed_;

  // --- resid: the active-set finish's start and residuals ---
  // The finish (WarmStart with seed_sides) reads no slack and no row
  // residual: its start floors the multipliers only (as InitSlacks with
  // keep_lam), and its residuals are res_.rdyn, res_.rx and res_.ru only,
  // without the multipliers' and pi's terms (its polish neither takes the
  // multipliers' out again nor adds its pi step to pi); res_'s maxima,
  // r_lo and r_up are left as they were. A failed finish restarts from
  // WarmStart and ComputeResiduals.
  void InitMultipliers(double floor_lam);
  void ComputeFinishResiduals(const OcpQp& qp);
  template <bool kFull>
  void ResidualsT(const OcpQp& qp);

  // setup (riccati_structure.cc): what the per-solve setup derives from
  // parts qp.changed declares unchanged. same_d_[k] (k < N): D[k] is
  // bitwise D[k-1], valid while cache_.rows is.
  std::vector<char> same_d_;

  // --- finish: the last exact answer kept in the solver's units ---
  // An accepted polish's iterate is swapped into exact_ (no solution
  // written for it, no copy) and the next warm start shifts it by
  // exact_.next_row, in the operations the round trip through a solution
  // (FillSolution, then WarmStart from it) would do, so the bits are the
  // same. Rows about to be rebuilt first write it out (prev_exact_).
  riccati::ExactAnswer exact_;
  // it_ into exact_ (the vectors swapped while their shapes agree).
  void StoreExact();
  // Before BuildRows replaces the rows exact_ is stored in.
  void KeepExactAcrossRows();
  void BuildNextRows();
  // exact_.f, exact_.g for the current sigma and sigma_then.
  void ShiftFactors(double sigma_then);
  // WarmStart from exact_ (consumed: its vectors are swapped into it_).
  void WarmStartFromExact(const OcpQp& qp, bool seed_sides);
  // WarmStart's floors after the shift.
  void WarmStartFloors(bool close, bool seed_sides);
  // The solution of iterate `it` solved with sigma and sizes d over the
  // current rows; FillSolution without the objective.
  void FillFrom(const riccati::Iterate& it, double sigma,
                const riccati::Dims& d, OcpQpSolution* sol) const;
};

}  // namespace ortholab
