// The interior-point core of the Riccati solver (riccati_ipm_impl.h):
// slack initialisation, residuals, barrier weights, the corrector's
// targets, the row steps and step length, the variable update, the
// infeasibility certificate and the returned solution.
#include <algorithm>
#include <cmath>
#include <vector>

#include "qp/riccati_ipm_impl.h"

namespace ortholab {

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

void RiccatiIpmSolver::Impl::ComputeResiduals(const OcpQp& qp) {
  // The maxima and sums run in locals: as members, every row's update
  // would go through memory (the vectors' stores may alias them).
  double stat = 0.0, eq = 0.0, ineq = 0.0;
  for (int k = 0; k <= N_; ++k) {
    const Eigen::VectorXd& x = x_[k];
    if (k < N_) {
      Eigen::VectorXd& d = rdyn_[k];
      d = qp.b[k] - x_[k + 1];
      pool_[sa_[k]].MulAdd(x, &d);
      pool_[sb_[k]].MulAdd(u_[k], &d);
      eq = std::max(eq, d.cwiseAbs().maxCoeff());
      Eigen::VectorXd& ru = ru_[k];
      ru = R1(qp, k);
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
  double comp = 0.0, comp_max = 0.0, lam_max = 0.0;
  for (size_t e = 0; e < rows_.size(); ++e) {
    const Row& row = rows_[e];
    const double y = RowValue(row);
    double net = 0.0;
    lam_max = std::max({lam_max, ll_[e], lu_[e]});
    if (row.has_lo) {
      rpl_[e] = y - row.lo - tl_[e];
      ineq = std::max(ineq, std::abs(rpl_[e]));
      comp += ll_[e] * tl_[e];
      comp_max = std::max(comp_max, ll_[e] * tl_[e]);
      net -= ll_[e];
    }
    if (row.has_up) {
      rpu_[e] = row.up - y - tu_[e];
      ineq = std::max(ineq, std::abs(rpu_[e]));
      comp += lu_[e] * tu_[e];
      comp_max = std::max(comp_max, lu_[e] * tu_[e]);
      net += lu_[e];
    }
    const int k = row.stage;
    RowScatter(row, net, &rx_[k], k < N_ ? &ru_[k] : &tmpu_);
  }
  // Full stationarity (with the pi terms): the Newton step's dynamics
  // multiplier is then the step of pi.
  for (int k = 0; k <= N_; ++k) {
    if (k < N_ && nu_ > 0) {
      pool_[sb_[k]].MulTAdd(pi_[k], &ru_[k]);
      stat = std::max(stat, ru_[k].cwiseAbs().maxCoeff());
    }
    if (k >= 1) {
      rx_[k] -= pi_[k - 1];
      if (k < N_) pool_[sa_[k]].MulTAdd(pi_[k], &rx_[k]);
      stat = std::max(stat, rx_[k].cwiseAbs().maxCoeff());
    }
  }
  res_stat_ = stat;
  res_eq_ = eq;
  res_ineq_ = ineq;
  comp_max_ = comp_max;
  lam_max_ = lam_max;
  mu_ = n_sides_ > 0 ? comp / n_sides_ : 0.0;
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

bool RiccatiIpmSolver::Impl::SetCorrectorTargets(double alpha_aff) {
  // Centering from the predicted complementarity, then the corrector's
  // targets with the second-order term dlam_aff * dt_aff.
  double mu_aff = 0.0;
  for (size_t e = 0; e < rows_.size(); ++e) {
    if (rows_[e].has_lo) {
      mu_aff += (ll_[e] + alpha_aff * dll_[e]) * (tl_[e] + alpha_aff * dtl_[e]);
    }
    if (rows_[e].has_up) {
      mu_aff += (lu_[e] + alpha_aff * dlu_[e]) * (tu_[e] + alpha_aff * dtu_[e]);
    }
  }
  if (n_sides_ == 0) return false;
  mu_aff /= n_sides_;
  const double ratio = mu_ > 0.0 ? mu_aff / mu_ : 0.0;
  const double centering = std::min(1.0, ratio * ratio * ratio);
  for (size_t e = 0; e < rows_.size(); ++e) {
    rcl_[e] = ll_[e] * tl_[e] + dll_[e] * dtl_[e] - centering * mu_;
    rcu_[e] = lu_[e] * tu_[e] + dlu_[e] * dtu_[e] - centering * mu_;
  }
  return true;
}

double RiccatiIpmSolver::Impl::ForwardAndRowSteps(
    const std::vector<double>& rc_l, const std::vector<double>& rc_u,
    bool with_pi) {
  Forward(with_pi);
  double alpha = kInf;  // uncapped, so that tau * alpha may still reach 1
  // The quotient only where it may be below alpha: v > alpha (-dv) (1 +
  // 1e-12) puts -v / dv above alpha whatever the rounding, so the minimum
  // is the same bits without most divisions.
  auto limit = [&alpha](double v, double dv) {
    if (dv < 0.0 && v <= alpha * (-dv) * (1.0 + 1e-12)) {
      alpha = std::min(alpha, -v / dv);
    }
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

// A Farkas certificate from the (normalised) multipliers: G'pi + J'(lu - ll)
// ~ 0 over the free variables while -pi'c + lu'(up - a0) - ll'(lo - a0) < 0
// proves that no point satisfies the constraints.
bool RiccatiIpmSolver::Impl::CertifiedInfeasible(const OcpQp& problem) {
  const OcpQp& qp = Packed(problem);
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
  if (ns_ == 0) {
    sol->u = u_;
    sol->s.clear();
    sol->lam_s.clear();
  } else {
    sol->u.resize(N);
    sol->s.resize(N);
    sol->lam_s.resize(N);
    for (int k = 0; k < N; ++k) {
      sol->u[k] = u_[k].head(nu_in_);
      sol->s[k] = u_[k].tail(ns_);
      sol->lam_s[k].setZero(ns_);
    }
  }
  sol->pi.resize(N);
  for (int k = 0; k < N; ++k) sol->pi[k] = pi_[k] / sigma_;
  // Zeroed in place: no allocation when *sol already has these shapes.
  auto zeros = [N](std::vector<Eigen::VectorXd>* v, int n) {
    v->resize(N + 1);
    for (Eigen::VectorXd& e : *v) e.setZero(n);
  };
  zeros(&sol->lam_lbx, nx_);
  zeros(&sol->lam_ubx, nx_);
  zeros(&sol->lam_lbu, nu_in_);
  zeros(&sol->lam_ubu, nu_in_);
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
    } else if (row.kind == kBoxU && row.index >= nu_in_) {
      // A slack's s >= 0 (no upper side).
      sol->lam_s[row.stage](row.index - nu_in_) = f * ll_[e];
      continue;
    } else if (row.kind == kBoxU) {
      lo = &sol->lam_lbu;
      up = &sol->lam_ubu;
    }
    if (row.has_lo) (*lo)[row.stage](row.index) = f * ll_[e];
    if (row.has_up) (*up)[row.stage](row.index) = f * lu_[e];
  }
  sol->objective = Objective();
}

double RiccatiIpmSolver::Impl::Objective() const {
  const OcpQp& qp = *qp_;
  double f = 0.0;
  for (int k = 0; k <= N_; ++k) {
    f += 0.5 * pool_[sq_[k]].Bilinear(x_[k], x_[k]) + qp.q[k].dot(x_[k]);
    if (k < N_) {
      f += pool_[ss_[k]].Bilinear(u_[k], x_[k]) +
           0.5 * pool_[sr_[k]].Bilinear(u_[k], u_[k]) + R1(qp, k).dot(u_[k]);
    }
  }
  return f;
}

}  // namespace ortholab
