// The driver of the Riccati interior-point solver: the Mehrotra
// predictor-corrector iteration loop and the cold and warm starts. The
// parts it calls are declared in riccati_ipm_impl.h.
//
// Residuals are recomputed only at the start and to confirm convergence:
// after a step of length alpha along the exact Newton direction, the
// linear ones (dynamics, stationarity, the slacks' rows) are (1 - alpha)
// times the old ones; only complementarity is recomputed.
#include "qp/riccati_ipm.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "qp/riccati_ipm_impl.h"

namespace ortholab {
namespace {

// The largest state weight becomes 1 (the largest input weight when no
// state is weighted). Not the largest input weight: a soft constraint's
// large slack penalty would then shrink the other terms below what the
// tolerance resolves.
double ObjectiveScale(const OcpQp& qp) {
  const int N = qp.N;
  double qmax = 0.0, rmax = 0.0;
  for (int k = 0; k <= N; ++k) {
    if (qp.nx > 0)
      qmax = std::max(qmax, qp.Q[k].diagonal().cwiseAbs().maxCoeff());
    if (k < N && qp.nu > 0) {
      rmax = std::max(rmax, qp.R[k].diagonal().cwiseAbs().maxCoeff());
    }
  }
  for (const OcpQpSoftConstraint& c : qp.soft) {
    rmax = std::max(rmax, std::abs(c.Z));
  }
  const double hmax = qmax > 0.0 ? qmax : rmax;
  return hmax > 0.0 ? 1.0 / hmax : 1.0;
}

}  // namespace

const OcpQp& RiccatiIpmSolver::Impl::Packed(const OcpQp& qp) {
  if (dim_.ns == 0) return qp;
  if (!soft_.packed_valid) {
    soft_.packed = PackSoftConstraints(qp);
    soft_.packed_valid = true;
  }
  return soft_.packed;
}

void RiccatiIpmSolver::Impl::ColdStart(const OcpQp& problem) {
  const OcpQp& qp = Packed(problem);
  // A dynamically feasible trajectory from the input closest to zero.
  it_.x[0] = qp.x0;
  for (int k = 0; k < dim_.N; ++k) {
    for (int i = 0; i < dim_.nu; ++i) {
      it_.u[k](i) = std::min(std::max(0.0, qp.lbu[k](i)), qp.ubu[k](i));
    }
    it_.x[k + 1].noalias() = qp.A[k] * it_.x[k];
    it_.x[k + 1].noalias() += qp.B[k] * it_.u[k];
    it_.x[k + 1] += qp.b[k];
    it_.pi[k].setZero();
  }
  // Duals start near sqrt of the largest scaled gradient.
  double gmax = 0.0;
  for (int k = 0; k <= dim_.N; ++k) {
    tmp_.x.noalias() = qp.Q[k] * it_.x[k];
    tmp_.x += qp.q[k];
    if (k < dim_.N) {
      tmp_.x.noalias() += qp.S[k].transpose() * it_.u[k];
      tmp_.u.noalias() = qp.R[k] * it_.u[k];
      tmp_.u.noalias() += qp.S[k] * it_.x[k];
      tmp_.u += qp.r[k];
      if (dim_.nu > 0) gmax = std::max(gmax, tmp_.u.cwiseAbs().maxCoeff());
    }
    if (k >= 1) gmax = std::max(gmax, tmp_.x.cwiseAbs().maxCoeff());
  }
  const double lam0 =
      std::min(1e4, std::max(1.0, std::sqrt(mat_.sigma * gmax)));
  InitSlacks(1.0, lam0, false);
}

void RiccatiIpmSolver::Impl::WarmStart(const OcpQp& qp, bool close,
                                       const OcpQpSolution& p,
                                       bool seed_sides) {
  // The previous problem moved by one stage: shift, repeat the last input
  // and propagate the last state through the last stage's dynamics (so the
  // tail starts without a dynamics residual).
  it_.x[0] = qp.x0;
  for (int k = 1; k < dim_.N; ++k) it_.x[k] = p.x[k + 1];
  for (int k = 0; k < dim_.N; ++k) {
    const int next = std::min(k + 1, dim_.N - 1);
    it_.u[k].head(dim_.nu_in) = p.u[next];
    if (dim_.ns > 0) it_.u[k].tail(dim_.ns) = p.s[next];
    it_.pi[k] = mat_.sigma * p.pi[next];
  }
  Eigen::VectorXd& tail = it_.x[dim_.N];
  tail = qp.b[dim_.N - 1];
  mat_.A(dim_.N - 1).MulAdd(it_.x[dim_.N - 1], &tail);
  mat_.B(dim_.N - 1).MulAdd(it_.u[dim_.N - 1], &tail);
  for (size_t e = 0; e < ineq_.rows.size(); ++e) {
    const Row& row = ineq_.rows[e];
    // Box rows are not normalised: sigma / 1 is sigma, without the division.
    const double f = row.scale == 1.0 ? mat_.sigma : mat_.sigma / row.scale;
    int ks = std::min(row.stage + 1, dim_.N);
    const std::vector<Eigen::VectorXd>* lo = &p.lam_lg;
    const std::vector<Eigen::VectorXd>* up = &p.lam_ug;
    if (row.kind == kBoxX) {
      lo = &p.lam_lbx;
      up = &p.lam_ubx;
    } else if (row.kind == kBoxU) {
      ks = std::min(row.stage + 1, dim_.N - 1);
      if (row.index >= dim_.nu_in) {  // a slack's s >= 0
        it_.lam_lo[e] = f * p.lam_s[ks](row.index - dim_.nu_in);
        it_.lam_up[e] = 0.0;
        continue;
      }
      lo = &p.lam_lbu;
      up = &p.lam_ubu;
    }
    it_.lam_lo[e] = f * (*lo)[ks](row.index);
    it_.lam_up[e] = f * (*up)[ks](row.index);
  }
  WarmStartFloors(close, seed_sides);
}

void RiccatiIpmSolver::Impl::WarmStartFloors(bool close, bool seed_sides) {
  if (seed_sides) {
    // The active-set finish reads no slack (riccati_ipm_impl.h, resid).
    SeedPolishSides();
    InitMultipliers(opt_.ipm.multiplier_floor);
    return;
  }
  if (close) {
    InitSlacks(opt_.ipm.close_slack_floor, opt_.ipm.close_multiplier_floor,
               true, opt_.ipm.close_complementarity);
  } else {
    InitSlacks(opt_.ipm.slack_floor, opt_.ipm.multiplier_floor, true);
  }
}

void RiccatiIpmSolver::Impl::StoreExact() {
  riccati::Iterate& e = exact_.it;
  const bool same_shape =
      e.x.size() == it_.x.size() && e.u.size() == it_.u.size() &&
      e.pi.size() == it_.pi.size() && e.lam_lo.size() == it_.lam_lo.size() &&
      e.t_lo.size() == it_.t_lo.size() && !e.x.empty() && !e.u.empty() &&
      e.x[0].size() == it_.x[0].size() && e.u[0].size() == it_.u[0].size();
  if (same_shape) {
    // it_ keeps vectors of its own shapes; every start writes them.
    e.x.swap(it_.x);
    e.u.swap(it_.u);
    e.pi.swap(it_.pi);
    e.t_lo.swap(it_.t_lo);
    e.t_up.swap(it_.t_up);
    e.lam_lo.swap(it_.lam_lo);
    e.lam_up.swap(it_.lam_up);
  } else {
    e = it_;
  }
  exact_.sigma = mat_.sigma;
  exact_.dim = dim_;
  exact_.in_rows = true;
  have_exact_ = true;
}

void RiccatiIpmSolver::Impl::KeepExactAcrossRows() {
  exact_.next_valid = false;
  if (!have_exact_ || !exact_.in_rows) return;
  exact_.in_rows = false;
  const riccati::Dims& d = exact_.dim;
  if (riccati::SameProblemShape(d, dim_)) {
    FillFrom(exact_.it, exact_.sigma, d, &prev_exact_);
    return;
  }
  // Of another shape: no warm start reads it.
  have_exact_ = false;
  if (prev_is_exact_) have_prev_ = prev_is_exact_ = false;
}

void RiccatiIpmSolver::Impl::BuildNextRows() {
  // The rows of a stage are told apart by (kind, index): slot
  // stage * width + offset(kind) + index.
  const int N = dim_.N;
  const int width = dim_.nx + dim_.nu + dim_.ng;
  auto slot = [&](int stage, const Row& row) {
    const int offset = row.kind == kBoxX   ? 0
                       : row.kind == kBoxU ? dim_.nx
                                           : dim_.nx + dim_.nu;
    return stage * width + offset + row.index;
  };
  const size_t n = ineq_.rows.size();
  exact_.slot.assign(static_cast<size_t>(N + 1) * width, -1);
  for (size_t e = 0; e < n; ++e) {
    exact_.slot[slot(ineq_.rows[e].stage, ineq_.rows[e])] = static_cast<int>(e);
  }
  exact_.next_row.resize(n);
  exact_.flags.resize(n);
  for (size_t e = 0; e < n; ++e) {
    const Row& row = ineq_.rows[e];
    // As WarmStart's shift: inputs exist up to N - 1, states up to N.
    const int last = row.kind == kBoxU ? N - 1 : N;
    const int s = exact_.slot[slot(std::min(row.stage + 1, last), row)];
    exact_.next_row[e] = s;
    // As FillSolution writes the next row: a slack's lower side always.
    const bool slack = row.kind == kBoxU && row.index >= dim_.nu_in;
    unsigned char fl = (row.has_lo ? riccati::kShiftLo : 0) |
                       (row.has_up ? riccati::kShiftUp : 0) |
                       (slack ? riccati::kShiftSlack : 0);
    if (s >= 0 && (ineq_.rows[s].has_lo || slack)) fl |= riccati::kShiftFromLo;
    if (s >= 0 && ineq_.rows[s].has_up && !slack) fl |= riccati::kShiftFromUp;
    exact_.flags[e] = fl;
  }
  exact_.f_sigma = exact_.g_sigma = 0.0;
  exact_.next_valid = true;
}

void RiccatiIpmSolver::Impl::ShiftFactors(double sigma_then) {
  // FillSolution's factor of the next row (out) and WarmStart's of the row
  // (in), the same expressions.
  const size_t n = ineq_.rows.size();
  exact_.f.resize(n);
  exact_.g.resize(n);
  if (exact_.g_sigma != sigma_then) {
    const double unit_out = 1.0 / sigma_then;
    for (size_t e = 0; e < n; ++e) {
      const int s = exact_.next_row[e];
      const double scale = s >= 0 ? ineq_.rows[s].scale : 1.0;
      exact_.g[e] = scale == 1.0 ? unit_out : scale / sigma_then;
    }
    exact_.g_sigma = sigma_then;
  }
  if (exact_.f_sigma != mat_.sigma) {
    for (size_t e = 0; e < n; ++e) {
      const double scale = ineq_.rows[e].scale;
      exact_.f[e] = scale == 1.0 ? mat_.sigma : mat_.sigma / scale;
    }
    exact_.f_sigma = mat_.sigma;
  }
}

void RiccatiIpmSolver::Impl::WarmStartFromExact(const OcpQp& qp,
                                                bool seed_sides) {
  // WarmStart from the solution FillSolution would have written of
  // exact_.it (the same operations: x and u copied, pi / sigma_then *
  // sigma, each multiplier by its row's factor out and in), with the
  // vectors swapped instead of copied where the shift moves them whole.
  riccati::Iterate& p = exact_.it;
  const int N = dim_.N;
  const double sigma_then = exact_.sigma;
  if (!exact_.next_valid) BuildNextRows();
  it_.x[0] = qp.x0;
  for (int k = 1; k < N; ++k) it_.x[k].swap(p.x[k + 1]);
  for (int k = 0; k + 1 < N; ++k) {
    it_.u[k].swap(p.u[k + 1]);
    it_.pi[k].swap(p.pi[k + 1]);
    it_.pi[k] = mat_.sigma * (it_.pi[k] / sigma_then);
  }
  // The last stage repeats the last input (and multiplier).
  if (N >= 2) {
    it_.u[N - 1] = it_.u[N - 2];
    it_.pi[N - 1] = it_.pi[N - 2];
  } else {
    it_.u[0] = p.u[0];
    it_.pi[0] = mat_.sigma * (p.pi[0] / sigma_then);
  }
  Eigen::VectorXd& tail = it_.x[N];
  tail = qp.b[N - 1];
  mat_.A(N - 1).MulAdd(it_.x[N - 1], &tail);
  mat_.B(N - 1).MulAdd(it_.u[N - 1], &tail);
  ShiftFactors(sigma_then);
  const size_t n = ineq_.rows.size();
  const unsigned char* flags = exact_.flags.data();
  const int* next = exact_.next_row.data();
  const double* f = exact_.f.data();
  const double* g = exact_.g.data();
  const double* p_lo = p.lam_lo.data();
  const double* p_up = p.lam_up.data();
  double* lam_lo = it_.lam_lo.data();
  double* lam_up = it_.lam_up.data();
  exact_.in_rows = false;  // consumed
  have_exact_ = false;
  // The multipliers: 0 where the written solution has none.
  auto shifted = [&](size_t e, double* lo, double* up) {
    const unsigned char fl = flags[e];
    const int s = next[e];
    *lo = f[e] * ((fl & riccati::kShiftFromLo) ? g[e] * p_lo[s] : 0.0);
    *up = (fl & riccati::kShiftSlack)
              ? 0.0
              : f[e] * ((fl & riccati::kShiftFromUp) ? g[e] * p_up[s] : 0.0);
  };
  if (!seed_sides) {
    for (size_t e = 0; e < n; ++e) shifted(e, &lam_lo[e], &lam_up[e]);
    WarmStartFloors(false, false);
    return;
  }
  // The finish's start in the same pass: SeedPolishSides' held sides (a
  // side with a positive multiplier, the lower one when both are), then
  // InitMultipliers' floors.
  const double floor_lam = opt_.ipm.multiplier_floor;
  polish_.side.resize(n);
  signed char* side = polish_.side.data();
  for (size_t e = 0; e < n; ++e) {
    double lo, up;
    shifted(e, &lo, &up);
    const unsigned char fl = flags[e];
    const bool has_lo = fl & riccati::kShiftLo, has_up = fl & riccati::kShiftUp;
    const bool lower = has_lo && lo > 0.0;
    const bool upper = has_up && up > 0.0;
    side[e] = riccati::HeldSideOf(lower, upper, lo, up);
    lam_lo[e] = has_lo ? std::max(lo, floor_lam) : 0.0;
    lam_up[e] = has_up ? std::max(up, floor_lam) : 0.0;
  }
}

double RiccatiIpmSolver::Impl::NewtonStep(const std::vector<double>& rc_l,
                                          const std::vector<double>& rc_u,
                                          bool with_pi) {
  ComputeGradient(rc_l, rc_u);
  SolveVector();
  return ForwardAndRowSteps(rc_l, rc_u, with_pi);
}

void RiccatiIpmSolver::Impl::Solve(const OcpQp& qp, OcpQpSolution* out) {
  OcpQpSolution& sol = *out;
  dim_.N = qp.N;
  dim_.nx = qp.nx;
  dim_.nu_in = qp.nu;
  dim_.ns = qp.ns();
  dim_.nu = dim_.nu_in + dim_.ns;
  dim_.ng = qp.ng;
  structure_.warm_started = false;
  qp_ = &qp;
  soft_.packed_valid = false;
  InvalidateCaches(qp);
  BuildSoft(qp);
  if (!cache_.hessian) mat_.sigma = ObjectiveScale(qp);
  if (!InputFinite(qp, !cache_.rows) || !BuildSparse(qp)) {
    sol = OcpQpSolution();
    sol.status = QpStatus::kNumericalError;
    have_prev_ = have_exact_ = prev_is_exact_ = false;
    return;
  }
  DetectStructure(qp);
  if (Allocate()) cache_.base = false;
  if (!cache_.rows) {
    KeepExactAcrossRows();
    cache_.rows_feasible = BuildRows(qp);
    cache_.rows = true;
  }
  const bool rows_ok = cache_.rows_feasible;
  if (!cache_.base) {
    BuildBaseHessians(qp);
    cache_.base = true;
  }

  // The previous answer: the exact one (prev_is_exact_; in exact_ while
  // the rows it was solved with stand, else written out in prev_exact_) or
  // the IPM's iterate in prev_.
  auto shape_ok = [&](const OcpQpSolution& p) {
    return p.x.size() == static_cast<size_t>(dim_.N + 1) &&
           p.x[0].size() == dim_.nx && p.u[0].size() == dim_.nu_in &&
           p.lam_lg[0].size() == dim_.ng &&
           (dim_.ns == 0 ? p.s.empty()
                         : !p.s.empty() && p.s[0].size() == dim_.ns);
  };
  const bool stored_ok = riccati::SameProblemShape(exact_.dim, dim_);
  const bool warm = opt_.qp.warm_start && have_prev_ &&
                    (!prev_is_exact_  ? shape_ok(prev_)
                     : !have_exact_   ? false
                     : exact_.in_rows ? stored_ok
                                      : shape_ok(prev_exact_));
  // Warm starts begin close to the previous answer (its inactive rows keep
  // their small multipliers). A problem that moved further (a newly active
  // bound) can stall from there: after a step shorter than
  // opt_.ipm.close_min_step, or opt_.ipm.close_max_iterations iterations, the
  // solve restarts from the same shifted point with the conservative floors.
  const double tol = opt_.qp.tolerance;
  structure_.warm_started = warm;
  structure_.active_set_finish = false;
  structure_.polish_rounds = structure_.polish_factored_stages = 0;
  structure_.polish_local_rounds = 0;
  structure_.polish_extended_sides = 0;
  // The active-set finish: with the polish on and the last answer exact,
  // that answer's active sides shifted by a stage are held and the LQ
  // problem solved from the shifted point; when it passes the polish's
  // checks (feasible, multipliers >= 0 at tol) it is the new optimum and no
  // interior-point iteration runs. The active set of a closed loop changes
  // by a few sides from one step to the next, which the polish's
  // active-set rounds (up to 12 here) find.
  const bool finish = warm && rows_ok && opt_.qp.polish && have_exact_;
  if (finish) {
    if (exact_.in_rows) {
      WarmStartFromExact(qp, true);
    } else {
      WarmStart(qp, false, prev_exact_, true);
      have_exact_ = false;  // used
    }
    ComputeFinishResiduals(qp);
    if (Polish(tol, true)) {
      structure_.active_set_finish = true;
      FillSolution(&sol);
      sol.status = QpStatus::kSolved;
      sol.iterations = 0;
      StoreExact();
      prev_is_exact_ = true;
      return;
    }
  }
  // Otherwise the interior point, from the last IPM iterate when it is the
  // previous step's (an exact answer is a point the close start stalls
  // from: its held sides have no slack, its other sides no multiplier).
  bool close_warm = false, deep = false;
  if (warm) {
    close_warm = opt_.qp.close_warm_start && !prev_is_exact_;
    if (!prev_is_exact_) {
      WarmStart(qp, close_warm, prev_);
    } else if (finish) {
      // The finish started from this shift of the same answer and a
      // failed polish keeps the iterate: only the slacks and floors.
      WarmStartFloors(false, false);
    } else if (exact_.in_rows) {
      WarmStartFromExact(qp, false);
    } else {
      WarmStart(qp, false, prev_exact_);
    }
  } else {
    ColdStart(qp);
  }

  QpStatus status = QpStatus::kMaxIterations;
  int iter = 0;
  if (!rows_ok) status = QpStatus::kInfeasible;
  // The largest, not the mean, complementarity: a single loose bound with a
  // weak cost would otherwise keep a barrier force on the answer.
  auto converged = [&] {
    return res_.stat <= tol && res_.eq <= tol && res_.ineq <= tol &&
           res_.comp_max <= (deep ? opt_.ipm.deep_complementarity * tol : tol);
  };
  auto restart_conservative = [&](bool go_deep) {
    WarmStart(qp, false, prev_);
    ComputeResiduals(qp);
    close_warm = false;
    deep = go_deep;
  };
  if (rows_ok) ComputeResiduals(qp);
  while (rows_ok) {
    // Scaled residuals that pass are confirmed by exact ones (which the
    // iteration continues from when they do not pass).
    if (res_.scaled && converged()) ComputeResiduals(qp);
    if (!std::isfinite(res_.stat + res_.eq + res_.ineq + res_.mu)) {
      status = QpStatus::kNumericalError;
      break;
    }
    if (converged()) {
      status = QpStatus::kSolved;
      break;
    }
    if (close_warm && iter >= opt_.ipm.close_max_iterations) {
      restart_conservative(true);
      continue;
    }
    if (iter >= opt_.qp.max_iterations ||
        (res_.lam_max > opt_.ipm.large_multiplier && res_.ineq > tol)) {
      if (CertifiedInfeasible(qp)) {
        status = QpStatus::kInfeasible;
        break;
      }
      if (iter >= opt_.qp.max_iterations) break;
    }
    // Predictor (affine scaling) step, then the corrector. The predictor's
    // pi step is needed only when it is the step taken (no inequality, no
    // corrector).
    ComputeWeights();
    if (!FactorAll()) {
      status = QpStatus::kNumericalError;
      break;
    }
    double max_step = NewtonStep(vec_.rc_lo, vec_.rc_up, ineq_.n_sides == 0);
    if (SetCorrectorTargets(std::min(1.0, max_step))) {
      max_step = NewtonStep(vec_.rc_lo, vec_.rc_up, true);
    }
    const double alpha = std::min(1.0, opt_.ipm.step_to_boundary * max_step);
    if (close_warm && alpha < opt_.ipm.close_min_step) {
      // The iteration counts (its factorisation was paid for).
      ++iter;
      restart_conservative(false);
      continue;
    }
    TakeStep(alpha, !opt_.exact_residuals);
    ++iter;
    if (opt_.exact_residuals) ComputeResiduals(qp);
  }
  // The next solve warm starts from the iterate before the polish: the
  // polished point has zero slacks on its held sides and zero multipliers
  // elsewhere, a point the close start stalls from.
  const bool polish = status == QpStatus::kSolved && opt_.qp.polish;
  bool polished = false;
  if (polish) {
    FillFrom(it_, mat_.sigma, dim_, &prev_);  // no warm start reads objective
    polished = Polish(tol, false);
  }
  FillSolution(&sol);
  sol.status = status;
  sol.iterations = iter;
  prev_is_exact_ = false;
  have_exact_ = false;
  if (polished) StoreExact();
  if (status == QpStatus::kSolved) {
    if (!polish) prev_ = sol;
    have_prev_ = true;
  } else {
    have_prev_ = false;
  }
}

RiccatiIpmSolver::RiccatiIpmSolver(const QpSolverOptions& options,
                                   const IpmOptions& ipm) {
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
  ipm.Validate();
  impl_ = std::make_unique<Impl>(options, ipm);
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

void RiccatiIpmSolver::set_reuse_rounds(bool enabled) {
  impl_->set_reuse_rounds(enabled);
}

void RiccatiIpmSolver::set_local_rounds(bool enabled) {
  impl_->set_local_rounds(enabled);
}

void RiccatiIpmSolver::set_extend_runs(bool enabled) {
  impl_->set_extend_runs(enabled);
}

void RiccatiIpmSolver::set_sign_tolerance(bool enabled) {
  impl_->set_sign_tolerance(enabled);
}

void RiccatiIpmSolver::set_try_last_set(bool enabled) {
  impl_->set_try_last_set(enabled);
}

void RiccatiIpmSolver::set_kernel_isa(KernelIsa isa) {
  if (isa == KernelIsa::kAvx2Fma && !CpuHasAvx2Fma()) {
    throw std::invalid_argument(
        "RiccatiIpmSolver: kernel_isa: this CPU has no AVX2 with FMA");
  }
  impl_->set_kernel_isa(isa);
}

KernelIsa RiccatiIpmSolver::kernel_isa() const { return impl_->kernel_isa(); }

const RiccatiIpmSolver::Structure& RiccatiIpmSolver::last_structure() const {
  return impl_->structure();
}

}  // namespace ortholab
