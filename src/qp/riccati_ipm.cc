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
  if (ns_ == 0) return qp;
  if (!packed_valid_) {
    packed_ = PackSoftConstraints(qp);
    packed_valid_ = true;
  }
  return packed_;
}

void RiccatiIpmSolver::Impl::ColdStart(const OcpQp& problem) {
  const OcpQp& qp = Packed(problem);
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
  // and propagate the last state through the last stage's dynamics (so the
  // tail starts without a dynamics residual).
  const OcpQpSolution& p = prev_;
  x_[0] = qp.x0;
  for (int k = 1; k < N_; ++k) x_[k] = p.x[k + 1];
  for (int k = 0; k < N_; ++k) {
    const int next = std::min(k + 1, N_ - 1);
    u_[k].head(nu_in_) = p.u[next];
    if (ns_ > 0) u_[k].tail(ns_) = p.s[next];
    pi_[k] = sigma_ * p.pi[next];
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
      ks = std::min(row.stage + 1, N_ - 1);
      if (row.index >= nu_in_) {  // a slack's s >= 0
        ll_[e] = f * p.lam_s[ks](row.index - nu_in_);
        lu_[e] = 0.0;
        continue;
      }
      lo = &p.lam_lbu;
      up = &p.lam_ubu;
    }
    ll_[e] = f * (*lo)[ks](row.index);
    lu_[e] = f * (*up)[ks](row.index);
  }
  if (close) {
    InitSlacks(ipm_.close_slack_floor, ipm_.close_multiplier_floor, true,
               ipm_.close_complementarity);
  } else {
    InitSlacks(ipm_.slack_floor, ipm_.multiplier_floor, true);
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
  N_ = qp.N;
  nx_ = qp.nx;
  nu_in_ = qp.nu;
  ns_ = qp.ns();
  nu_ = nu_in_ + ns_;
  ng_ = qp.ng;
  structure_.warm_started = false;
  qp_ = &qp;
  packed_valid_ = false;
  InvalidateCaches(qp);
  BuildSoft(qp);
  if (!hessian_cached_) sigma_ = ObjectiveScale(qp);
  if (!InputFinite(qp, !rows_cached_) || !BuildSparse(qp)) {
    sol = OcpQpSolution();
    sol.status = QpStatus::kNumericalError;
    have_prev_ = false;
    return;
  }
  DetectStructure(qp);
  if (Allocate()) base_cached_ = false;
  if (!rows_cached_) {
    rows_feasible_ = BuildRows(qp);
    rows_cached_ = true;
  }
  const bool rows_ok = rows_feasible_;
  if (!base_cached_) {
    BuildBaseHessians(qp);
    base_cached_ = true;
  }

  const bool warm = opt_.warm_start && have_prev_ &&
                    prev_.x.size() == static_cast<size_t>(N_ + 1) &&
                    prev_.x[0].size() == nx_ && prev_.u[0].size() == nu_in_ &&
                    prev_.lam_lg[0].size() == ng_ &&
                    (ns_ == 0 ? prev_.s.empty()
                              : !prev_.s.empty() && prev_.s[0].size() == ns_);
  // Warm starts begin close to the previous answer (its inactive rows keep
  // their small multipliers). A problem that moved further (a newly active
  // bound) can stall from there: after a step shorter than
  // ipm_.close_min_step, or ipm_.close_max_iterations iterations, the solve
  // restarts from the same shifted point with the conservative floors.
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
  // The largest, not the mean, complementarity: a single loose bound with a
  // weak cost would otherwise keep a barrier force on the answer.
  auto converged = [&] {
    return res_stat_ <= tol && res_eq_ <= tol && res_ineq_ <= tol &&
           comp_max_ <= (deep ? ipm_.deep_complementarity * tol : tol);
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
    if (close_warm && iter >= ipm_.close_max_iterations) {
      restart_conservative(true);
      continue;
    }
    if (iter >= opt_.max_iterations ||
        (lam_max_ > ipm_.large_multiplier && res_ineq_ > tol)) {
      if (CertifiedInfeasible(qp)) {
        status = QpStatus::kInfeasible;
        break;
      }
      if (iter >= opt_.max_iterations) break;
    }
    // Predictor (affine scaling) step, then the corrector. The predictor's
    // pi step is needed only when it is the step taken (no inequality, no
    // corrector).
    ComputeWeights();
    if (!FactorAll()) {
      status = QpStatus::kNumericalError;
      break;
    }
    double max_step = NewtonStep(rcl_, rcu_, n_sides_ == 0);
    if (SetCorrectorTargets(std::min(1.0, max_step))) {
      max_step = NewtonStep(rcl_, rcu_, true);
    }
    const double alpha = std::min(1.0, ipm_.step_to_boundary * max_step);
    if (close_warm && alpha < ipm_.close_min_step) {
      // The iteration counts (its factorisation was paid for).
      ++iter;
      restart_conservative(false);
      continue;
    }
    TakeStep(alpha, !exact_residuals_);
    ++iter;
    if (exact_residuals_) ComputeResiduals(qp);
  }
  // The next solve warm starts from the iterate before the polish: the
  // polished point has zero slacks on its held sides and zero multipliers
  // elsewhere, a point the close start stalls from.
  const bool polish = status == QpStatus::kSolved && opt_.polish;
  if (polish) {
    FillSolution(qp, &prev_);
    Polish(tol);
  }
  FillSolution(qp, &sol);
  sol.status = status;
  sol.iterations = iter;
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

const RiccatiIpmSolver::Structure& RiccatiIpmSolver::last_structure() const {
  return impl_->structure();
}

}  // namespace ortholab
