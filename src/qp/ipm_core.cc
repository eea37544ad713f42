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
  for (size_t e = 0; e < ineq_.rows.size(); ++e) {
    const Row& row = ineq_.rows[e];
    const double y = RowValue(row);
    if (row.has_lo) {
      it_.lam_lo[e] = keep_lam ? std::max(it_.lam_lo[e], floor_lam) : floor_lam;
      it_.t_lo[e] = std::max(y - row.lo, slack_floor(it_.lam_lo[e]));
    } else {
      it_.t_lo[e] = it_.lam_lo[e] = 0.0;
    }
    if (row.has_up) {
      it_.lam_up[e] = keep_lam ? std::max(it_.lam_up[e], floor_lam) : floor_lam;
      it_.t_up[e] = std::max(row.up - y, slack_floor(it_.lam_up[e]));
    } else {
      it_.t_up[e] = it_.lam_up[e] = 0.0;
    }
  }
}

void RiccatiIpmSolver::Impl::InitMultipliers(double floor_lam) {
  for (size_t e = 0; e < ineq_.rows.size(); ++e) {
    const Row& row = ineq_.rows[e];
    it_.lam_lo[e] = row.has_lo ? std::max(it_.lam_lo[e], floor_lam) : 0.0;
    it_.lam_up[e] = row.has_up ? std::max(it_.lam_up[e], floor_lam) : 0.0;
  }
}

void RiccatiIpmSolver::Impl::ComputeResiduals(const OcpQp& qp) {
  ResidualsT<true>(qp);
}

void RiccatiIpmSolver::Impl::ComputeFinishResiduals(const OcpQp& qp) {
  ResidualsT<false>(qp);
}

template <bool kFull>
void RiccatiIpmSolver::Impl::ResidualsT(const OcpQp& qp) {
  // The maxima and sums run in locals: as members, every row's update
  // would go through memory (the vectors' stores may alias them).
  double stat = 0.0, eq = 0.0, ineq = 0.0;
  for (int k = 0; k <= dim_.N; ++k) {
    const Eigen::VectorXd& x = it_.x[k];
    if (k < dim_.N) {
      Eigen::VectorXd& d = res_.rdyn[k];
      d = qp.b[k] - it_.x[k + 1];
      mat_.A(k).MulAdd(x, &d);
      mat_.B(k).MulAdd(it_.u[k], &d);
      if (kFull) eq = std::max(eq, d.cwiseAbs().maxCoeff());
      Eigen::VectorXd& ru = res_.ru[k];
      ru = R1(qp, k);
      mat_.R(k).MulAdd(it_.u[k], &ru);
      mat_.S(k).MulAdd(x, &ru);
      ru *= mat_.sigma;
    }
    if (k >= 1) {
      Eigen::VectorXd& rx = res_.rx[k];
      rx = qp.q[k];
      mat_.Q(k).MulAdd(x, &rx);
      if (k < dim_.N) mat_.S(k).MulTAdd(it_.u[k], &rx);
      rx *= mat_.sigma;
    }
  }
  // The finish's residuals end here: the multipliers' and pi's terms
  // would cancel in its Newton step (the polish's gradient puts the held
  // sides' own terms in, and its pi step is then pi itself).
  if (!kFull) return;
  double comp = 0.0, comp_max = 0.0, lam_max = 0.0;
  for (size_t e = 0; e < ineq_.rows.size(); ++e) {
    const Row& row = ineq_.rows[e];
    const double y = RowValue(row);
    double net = 0.0;
    lam_max = std::max({lam_max, it_.lam_lo[e], it_.lam_up[e]});
    if (row.has_lo) {
      res_.r_lo[e] = y - row.lo - it_.t_lo[e];
      ineq = std::max(ineq, std::abs(res_.r_lo[e]));
      comp += it_.lam_lo[e] * it_.t_lo[e];
      comp_max = std::max(comp_max, it_.lam_lo[e] * it_.t_lo[e]);
      net -= it_.lam_lo[e];
    }
    if (row.has_up) {
      res_.r_up[e] = row.up - y - it_.t_up[e];
      ineq = std::max(ineq, std::abs(res_.r_up[e]));
      comp += it_.lam_up[e] * it_.t_up[e];
      comp_max = std::max(comp_max, it_.lam_up[e] * it_.t_up[e]);
      net += it_.lam_up[e];
    }
    const int k = row.stage;
    RowScatter(row, net, &res_.rx[k], k < dim_.N ? &res_.ru[k] : &tmp_.u);
  }
  // Full stationarity (with the pi terms): the Newton step's dynamics
  // multiplier is then the step of pi.
  for (int k = 0; k <= dim_.N; ++k) {
    if (k < dim_.N && dim_.nu > 0) {
      mat_.B(k).MulTAdd(it_.pi[k], &res_.ru[k]);
      stat = std::max(stat, res_.ru[k].cwiseAbs().maxCoeff());
    }
    if (k >= 1) {
      res_.rx[k] -= it_.pi[k - 1];
      if (k < dim_.N) mat_.A(k).MulTAdd(it_.pi[k], &res_.rx[k]);
      stat = std::max(stat, res_.rx[k].cwiseAbs().maxCoeff());
    }
  }
  res_.stat = stat;
  res_.eq = eq;
  res_.ineq = ineq;
  res_.comp_max = comp_max;
  res_.lam_max = lam_max;
  res_.mu = ineq_.n_sides > 0 ? comp / ineq_.n_sides : 0.0;
  res_.scaled = false;
}

void RiccatiIpmSolver::Impl::TakeStep(double alpha, bool scale) {
  // With scale: a step of length alpha along an exact Newton direction
  // leaves (1 - alpha) of every linear residual (dynamics, stationarity, the
  // slacks' rows); the maxima scale with them (rounding is monotone).
  const double f = 1.0 - alpha;
  for (int k = 0; k < dim_.N; ++k) {
    it_.x[k + 1] += alpha * step_.x[k + 1];
    it_.u[k] += alpha * step_.u[k];
    it_.pi[k] += alpha * step_.pi[k];
    if (scale) {
      res_.rdyn[k] *= f;
      res_.ru[k] *= f;
      res_.rx[k + 1] *= f;
    }
  }
  // Complementarity is not linear: recomputed (with scale).
  double comp = 0.0, comp_max = 0.0, lam_max = 0.0;
  for (size_t e = 0; e < ineq_.rows.size(); ++e) {
    if (ineq_.rows[e].has_lo) {
      it_.t_lo[e] += alpha * step_.t_lo[e];
      it_.lam_lo[e] += alpha * step_.lam_lo[e];
    }
    if (ineq_.rows[e].has_up) {
      it_.t_up[e] += alpha * step_.t_up[e];
      it_.lam_up[e] += alpha * step_.lam_up[e];
    }
    if (!scale) continue;
    res_.r_lo[e] *= f;
    res_.r_up[e] *= f;
    const double cl = it_.lam_lo[e] * it_.t_lo[e],
                 cu = it_.lam_up[e] * it_.t_up[e];
    comp += cl + cu;  // zero for a missing side
    comp_max = std::max({comp_max, cl, cu});
    lam_max = std::max({lam_max, it_.lam_lo[e], it_.lam_up[e]});
  }
  if (!scale) return;
  res_.stat *= f;
  res_.eq *= f;
  res_.ineq *= f;
  res_.comp_max = comp_max;
  res_.lam_max = lam_max;
  res_.mu = ineq_.n_sides > 0 ? comp / ineq_.n_sides : 0.0;
  res_.scaled = true;
}

void RiccatiIpmSolver::Impl::ComputeWeights() {
  for (size_t e = 0; e < ineq_.rows.size(); ++e) {
    double w = 0.0;
    if (ineq_.rows[e].has_lo) w += it_.lam_lo[e] / it_.t_lo[e];
    if (ineq_.rows[e].has_up) w += it_.lam_up[e] / it_.t_up[e];
    fac_.w[e] = w;
    vec_.rc_lo[e] = it_.lam_lo[e] * it_.t_lo[e];
    vec_.rc_up[e] = it_.lam_up[e] * it_.t_up[e];
  }
}

bool RiccatiIpmSolver::Impl::SetCorrectorTargets(double alpha_aff) {
  // Centering from the predicted complementarity, then the corrector's
  // targets with the second-order term dlam_aff * dt_aff.
  double mu_aff = 0.0;
  for (size_t e = 0; e < ineq_.rows.size(); ++e) {
    if (ineq_.rows[e].has_lo) {
      mu_aff += (it_.lam_lo[e] + alpha_aff * step_.lam_lo[e]) *
                (it_.t_lo[e] + alpha_aff * step_.t_lo[e]);
    }
    if (ineq_.rows[e].has_up) {
      mu_aff += (it_.lam_up[e] + alpha_aff * step_.lam_up[e]) *
                (it_.t_up[e] + alpha_aff * step_.t_up[e]);
    }
  }
  if (ineq_.n_sides == 0) return false;
  mu_aff /= ineq_.n_sides;
  const double ratio = res_.mu > 0.0 ? mu_aff / res_.mu : 0.0;
  const double centering = std::min(1.0, ratio * ratio * ratio);
  for (size_t e = 0; e < ineq_.rows.size(); ++e) {
    vec_.rc_lo[e] = it_.lam_lo[e] * it_.t_lo[e] +
                    step_.lam_lo[e] * step_.t_lo[e] - centering * res_.mu;
    vec_.rc_up[e] = it_.lam_up[e] * it_.t_up[e] +
                    step_.lam_up[e] * step_.t_up[e] - centering * res_.mu;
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
  for (size_t e = 0; e < ineq_.rows.size(); ++e) {
    const Row& row = ineq_.rows[e];
    const int k = row.stage;
    const double dy = RowDot(row, step_.x[k], k < dim_.N ? step_.u[k] : tmp_.u);
    if (row.has_lo) {
      const double dt = dy + res_.r_lo[e];
      const double dl = -(rc_l[e] + it_.lam_lo[e] * dt) / it_.t_lo[e];
      step_.t_lo[e] = dt;
      step_.lam_lo[e] = dl;
      limit(it_.t_lo[e], dt);
      limit(it_.lam_lo[e], dl);
    }
    if (row.has_up) {
      const double dt = -dy + res_.r_up[e];
      const double dl = -(rc_u[e] + it_.lam_up[e] * dt) / it_.t_up[e];
      step_.t_up[e] = dt;
      step_.lam_up[e] = dl;
      limit(it_.t_up[e], dt);
      limit(it_.lam_up[e], dl);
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
  for (size_t e = 0; e < ineq_.rows.size(); ++e)
    nu = std::max({nu, it_.lam_lo[e], it_.lam_up[e]});
  if (!(nu > 0.0)) return false;
  double gap = 0.0;
  for (int k = 0; k < dim_.N; ++k) {
    tmp_.x = qp.b[k];
    if (k == 0) tmp_.x.noalias() += qp.A[0] * qp.x0;
    gap -= it_.pi[k].dot(tmp_.x);
  }
  std::vector<Eigen::VectorXd> fx(dim_.N + 1, Eigen::VectorXd::Zero(dim_.nx));
  std::vector<Eigen::VectorXd> fu(dim_.N, Eigen::VectorXd::Zero(dim_.nu));
  for (int k = 0; k <= dim_.N; ++k) {
    if (k < dim_.N) fu[k].noalias() = qp.B[k].transpose() * it_.pi[k];
    if (k >= 1) {
      fx[k] = -it_.pi[k - 1];
      if (k < dim_.N) fx[k].noalias() += qp.A[k].transpose() * it_.pi[k];
    }
  }
  for (size_t e = 0; e < ineq_.rows.size(); ++e) {
    const Row& row = ineq_.rows[e];
    const int k = row.stage;
    const double net =
        (row.has_up ? it_.lam_up[e] : 0.0) - (row.has_lo ? it_.lam_lo[e] : 0.0);
    double a0 = 0.0;
    for (int j = row.oz_begin; j < row.oz_end; ++j) {
      const int i = ineq_.z_idx[j];
      if (i < dim_.nx) {
        if (k == 0) {
          a0 += ineq_.z_val[j] * qp.x0(i);
        } else {
          fx[k](i) += net * ineq_.z_val[j];
        }
      } else {
        fu[k](i - dim_.nx) += net * ineq_.z_val[j];
      }
    }
    if (row.has_up) gap += it_.lam_up[e] * (row.up - a0);
    if (row.has_lo) gap -= it_.lam_lo[e] * (row.lo - a0);
  }
  double res = 0.0;
  for (int k = 0; k <= dim_.N; ++k) {
    if (k >= 1) res = std::max(res, fx[k].cwiseAbs().maxCoeff());
    if (k < dim_.N && dim_.nu > 0)
      res = std::max(res, fu[k].cwiseAbs().maxCoeff());
  }
  return res / nu < 1e-6 && gap / nu < -1e-6;
}

void RiccatiIpmSolver::Impl::FillSolution(OcpQpSolution* sol) const {
  FillFrom(it_, mat_.sigma, dim_, sol);
  sol->objective = Objective();
}

void RiccatiIpmSolver::Impl::FillFrom(const riccati::Iterate& it, double sigma,
                                      const riccati::Dims& d,
                                      OcpQpSolution* sol) const {
  const int N = d.N;
  sol->x = it.x;
  if (d.ns == 0) {
    sol->u = it.u;
    sol->s.clear();
    sol->lam_s.clear();
  } else {
    sol->u.resize(N);
    sol->s.resize(N);
    sol->lam_s.resize(N);
    for (int k = 0; k < N; ++k) {
      sol->u[k] = it.u[k].head(d.nu_in);
      sol->s[k] = it.u[k].tail(d.ns);
      sol->lam_s[k].setZero(d.ns);
    }
  }
  sol->pi.resize(N);
  for (int k = 0; k < N; ++k) sol->pi[k] = it.pi[k] / sigma;
  // Zeroed in place: no allocation when *sol already has these shapes.
  auto zeros = [N](std::vector<Eigen::VectorXd>* v, int n) {
    v->resize(N + 1);
    for (Eigen::VectorXd& e : *v) e.setZero(n);
  };
  zeros(&sol->lam_lbx, d.nx);
  zeros(&sol->lam_ubx, d.nx);
  zeros(&sol->lam_lbu, d.nu_in);
  zeros(&sol->lam_ubu, d.nu_in);
  zeros(&sol->lam_lg, d.ng);
  zeros(&sol->lam_ug, d.ng);
  // Box rows are not normalised (scale 1): one division for all of them.
  // Stage by stage, so that each stage's vectors are looked up once.
  const double unit_f = 1.0 / sigma;
  for (int k = 0; k <= N; ++k) {
    double* const x_lo = sol->lam_lbx[k].data();
    double* const x_up = sol->lam_ubx[k].data();
    double* const u_lo = sol->lam_lbu[k].data();
    double* const u_up = sol->lam_ubu[k].data();
    double* const g_lo = sol->lam_lg[k].data();
    double* const g_up = sol->lam_ug[k].data();
    double* const s_lo = d.ns > 0 && k < N ? sol->lam_s[k].data() : nullptr;
    for (int e = ineq_.stage_begin[k]; e < ineq_.stage_begin[k + 1]; ++e) {
      const Row& row = ineq_.rows[e];
      const double f = row.scale == 1.0 ? unit_f : row.scale / sigma;
      double* lo = g_lo;
      double* up = g_up;
      if (row.kind == kBoxX) {
        lo = x_lo;
        up = x_up;
      } else if (row.kind == kBoxU && row.index >= d.nu_in) {
        // A slack's s >= 0 (no upper side).
        s_lo[row.index - d.nu_in] = f * it.lam_lo[e];
        continue;
      } else if (row.kind == kBoxU) {
        lo = u_lo;
        up = u_up;
      }
      if (row.has_lo) lo[row.index] = f * it.lam_lo[e];
      if (row.has_up) up[row.index] = f * it.lam_up[e];
    }
  }
}

double RiccatiIpmSolver::Impl::Objective() const {
  const OcpQp& qp = *qp_;
  double f = 0.0;
  for (int k = 0; k <= dim_.N; ++k) {
    f += 0.5 * mat_.Q(k).Bilinear(it_.x[k], it_.x[k]) + qp.q[k].dot(it_.x[k]);
    if (k < dim_.N) {
      f += mat_.S(k).Bilinear(it_.u[k], it_.x[k]) +
           0.5 * mat_.R(k).Bilinear(it_.u[k], it_.u[k]) +
           R1(qp, k).dot(it_.u[k]);
    }
  }
  return f;
}

}  // namespace ortholab
