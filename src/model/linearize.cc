#include "model/linearize.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "core/error.h"
#include "core/text.h"

namespace ortholab {
namespace {

[[noreturn]] void Invalid(const char* argument, const std::string& message) {
  throw LinearizerArgumentError(argument, "StirlingLinearizer: " + message);
}

// False when no two geoms of `m` can ever touch: no explicit pair, and no
// two geoms of different bodies whose contype and conaffinity match (parent
// filtering and excludes can only remove more pairs).
bool CanCollide(const mjModel* m) {
  if (m->opt.disableflags & (mjDSBL_CONSTRAINT | mjDSBL_CONTACT)) return false;
  if (m->npair > 0) return true;
  for (int i = 0; i < m->ngeom; ++i) {
    for (int j = i + 1; j < m->ngeom; ++j) {
      if (m->geom_bodyid[i] == m->geom_bodyid[j]) continue;
      if ((m->geom_contype[i] & m->geom_conaffinity[j]) ||
          (m->geom_contype[j] & m->geom_conaffinity[i])) {
        return true;
      }
    }
  }
  return false;
}

}  // namespace

const char* DifferenceSchemeName(DifferenceScheme scheme) {
  return scheme == DifferenceScheme::kForward ? "forward" : "central";
}

bool ParseDifferenceScheme(const std::string& name, DifferenceScheme* scheme) {
  if (name == "central") {
    *scheme = DifferenceScheme::kCentral;
  } else if (name == "forward") {
    *scheme = DifferenceScheme::kForward;
  } else {
    return false;
  }
  return true;
}

std::vector<std::string> DifferenceSchemeNames() {
  return {"central", "forward"};
}

LinearizerArgumentError::LinearizerArgumentError(std::string argument,
                                                 const std::string& message)
    : std::invalid_argument(message), argument_(std::move(argument)) {}

bool IsJointMotor(const mjModel* m, int a) {
  // tau = ctrl only for a direct joint motor with unit gain and gear.
  return m->actuator_trntype[a] == mjTRN_JOINT &&
         m->actuator_dyntype[a] == mjDYN_NONE &&
         m->actuator_gaintype[a] == mjGAIN_FIXED &&
         m->actuator_biastype[a] == mjBIAS_NONE &&
         m->actuator_gainprm[a * mjNGAIN] == 1.0 &&
         m->actuator_gear[a * 6] == 1.0;
}

int FindJointMotor(const mjModel* m, int joint_id) {
  for (int a = 0; a < m->nu; ++a) {
    if (IsJointMotor(m, a) && m->actuator_trnid[2 * a] == joint_id) return a;
  }
  return -1;
}

StirlingLinearizer::StirlingLinearizer(const mjModel* m,
                                       std::vector<int> joint_ids,
                                       std::vector<int> actuator_ids,
                                       int site_id, std::vector<int> axes,
                                       StirlingConfig config)
    : m_(m),
      joint_ids_(std::move(joint_ids)),
      actuator_ids_(std::move(actuator_ids)),
      axes_(std::move(axes)),
      site_id_(site_id),
      config_(config),
      m_sel_(static_cast<int>(joint_ids_.size())) {
  if (!m_) Invalid("model", "expected a model, got null");
  if (m_sel_ < 1) Invalid("joint_ids", "expected at least 1 joint, got 0");
  if (actuator_ids_.size() != joint_ids_.size()) {
    Invalid("actuator_ids", "expected one actuator per joint: expected " +
                                std::to_string(m_sel_) + " actuator ids, got " +
                                std::to_string(actuator_ids_.size()));
  }
  if (!(std::isfinite(config_.k_s) && config_.k_s > 0 && config_.k_s < 1)) {
    Invalid("k_s", "k_s: expected a number in (0, 1), got " +
                       FormatNumber(config_.k_s, kMessageDigits));
  }
  for (int i = 0; i < m_sel_; ++i) {
    const int j = joint_ids_[i];
    const std::string where = "joint_ids[" + std::to_string(i) + "]";
    if (j < 0 || j >= m_->njnt) {
      Invalid("joint_ids", where + ": expected a joint id in [0, " +
                               std::to_string(m_->njnt) + "), got " +
                               std::to_string(j));
    }
    const std::string name = ObjectName(m_, mjOBJ_JOINT, j);
    const int type = m_->jnt_type[j];
    if (type != mjJNT_HINGE && type != mjJNT_SLIDE) {
      Invalid("joint_ids",
              where + " '" + name +
                  "': expected a hinge or slide joint (1 dof), got " +
                  JointTypeName(type));
    }
    for (int k = 0; k < i; ++k) {
      if (joint_ids_[k] == j) {
        Invalid("joint_ids", where + " '" + name +
                                 "': expected distinct joints, got it " +
                                 "twice");
      }
    }
    const int a = actuator_ids_[i];
    const std::string awhere = "actuator_ids[" + std::to_string(i) + "]";
    if (a < 0 || a >= m_->nu) {
      Invalid("actuator_ids", awhere + ": expected an actuator id in [0, " +
                                  std::to_string(m_->nu) + "), got " +
                                  std::to_string(a));
    }
    const std::string aname = ObjectName(m_, mjOBJ_ACTUATOR, a);
    const bool motor = IsJointMotor(m_, a);
    if (!motor) {
      Invalid("actuator_ids",
              awhere + " '" + aname +
                  "': expected a joint motor with gear 1 (tau = ctrl), got "
                  "another actuator type");
    }
    if (m_->actuator_trnid[2 * a] != j) {
      Invalid("actuator_ids",
              awhere + " '" + aname + "': expected the motor of joint '" +
                  name + "', got the motor of '" +
                  ObjectName(m_, mjOBJ_JOINT, m_->actuator_trnid[2 * a]) + "'");
    }
    qpos_adr_.push_back(m_->jnt_qposadr[j]);
    dof_adr_.push_back(m_->jnt_dofadr[j]);
  }
  if (axes_.size() > 3) {
    Invalid("axes", "axes: expected at most 3 axes, got " +
                        std::to_string(axes_.size()));
  }
  for (size_t i = 0; i < axes_.size(); ++i) {
    if (axes_[i] < 0 || axes_[i] > 2) {
      Invalid("axes", "axes[" + std::to_string(i) +
                          "]: expected 0, 1 or 2, got " +
                          std::to_string(axes_[i]));
    }
    for (size_t k = 0; k < i; ++k) {
      if (axes_[k] == axes_[i]) {
        Invalid("axes", "axes: expected distinct axes, got " +
                            std::to_string(axes_[i]) + " twice");
      }
    }
  }
  if (!axes_.empty() && (site_id_ < 0 || site_id_ >= m_->nsite)) {
    Invalid("site_id", "site_id: expected a site id in [0, " +
                           std::to_string(m_->nsite) + ") for " +
                           std::to_string(axes_.size()) + " output axes, got " +
                           std::to_string(site_id_));
  }
  euler_ = m_->opt.integrator == mjINT_EULER;
  b_analytic_ok_ = euler_ && m_->opt.solver == mjSOL_NEWTON;
  step_model_ = m_;
  if (!CanCollide(m_) && !(m_->opt.disableflags & mjDSBL_CONTACT)) {
    contact_free_.reset(mj_copyModel(nullptr, m_));
    ORTHOLAB_CHECK(contact_free_ != nullptr, "mj_copyModel failed");
    contact_free_->opt.disableflags |= mjDSBL_CONTACT;
    step_model_ = contact_free_.get();
  }

  scratch_.reset(mj_makeData(step_model_));
  ORTHOLAB_CHECK(scratch_ != nullptr, "mj_makeData failed");
  const int n = 2 * m_sel_, p = output_size();
  model_.A.setZero(n, n);
  model_.B.setZero(n, m_sel_);
  model_.w.setZero(n);
  model_.C.setZero(p, n);
  model_.w_o.setZero(p);
  xi0_.setZero(n);
  tau0_.setZero(m_sel_);
  nominal_next_.setZero(n);
  next_plus_.setZero(n);
  next_minus_.setZero(n);
  nominal_output_.setZero(p);
  out_plus_.setZero(p);
  out_minus_.setZero(p);
  if (config_.scheme == DifferenceScheme::kForward) {
    const int nv = m_->nv;
    m_buf_.assign(static_cast<size_t>(nv) * nv, 0.0);
    m_full_.setZero(nv, nv);
    hessian_.setZero(nv, nv);
    rhs_.setZero(nv, m_sel_);
    sol_.setZero(nv, m_sel_);
    h_llt_ = Eigen::LLT<Eigen::MatrixXd>(nv);
    md_llt_ = Eigen::LLT<Eigen::MatrixXd>(nv);
  }
  b_fd_.assign(m_sel_, true);
}

void StirlingLinearizer::Restore() {
  const mjModel* m = step_model_;
  mjData* s = scratch_.get();
  // Exactly what one step changes; the other inputs (mocap, applied forces,
  // userdata) were copied once per Linearize.
  mju_copy(s->qpos, src_->qpos, m->nq);
  mju_copy(s->qvel, src_->qvel, m->nv);
  mju_copy(s->act, src_->act, m->na);
  mju_copy(s->ctrl, src_->ctrl, m->nu);
  mju_copy(s->qacc_warmstart, src_->qacc_warmstart, m->nv);
  s->time = src_->time;
  for (int i = 0; i < m_sel_; ++i) s->ctrl[actuator_ids_[i]] = tau0_(i);
}

void StirlingLinearizer::Step(Skip skip, Eigen::VectorXd* output) {
  const mjModel* m = step_model_;
  mjData* s = scratch_.get();
  auto read_output = [&] {
    if (!output) return;
    for (size_t k = 0; k < axes_.size(); ++k)
      (*output)(k) = s->site_xpos[3 * site_id_ + axes_[k]];
  };
  if (!euler_) {
    // mj_step recomputes every stage (RK4 also at its inner points, which
    // overwrite the kinematics), so the output is read before it.
    ORTHOLAB_CHECK(skip == Skip::kNone, "stage skipping needs Euler");
    if (output && !axes_.empty()) {
      mj_kinematics(m, s);
      read_output();
    }
    mj_step(m, s);
    return;
  }
  // mj_step for Euler, minus sensors (they do not feed the next state) and
  // minus the stages this perturbation leaves as they were.
  const int stage = skip == Skip::kNone       ? mjSTAGE_NONE
                    : skip == Skip::kPosition ? mjSTAGE_POS
                                              : mjSTAGE_VEL;
  mj_checkPos(m, s);
  mj_checkVel(m, s);
  mj_forwardSkip(m, s, stage, 1);
  mj_checkAcc(m, s);
  if (skip == Skip::kNone) read_output();
  // mj_Euler factors M + dt D in place: the analytic B needs M itself.
  if (capture_m_) mj_fullM(m, m_buf_.data(), s->qM);
  mj_Euler(m, s);
}

void StirlingLinearizer::ReadState(Eigen::VectorXd* xi) const {
  const mjData* s = scratch_.get();
  for (int i = 0; i < m_sel_; ++i) {
    (*xi)(i) = s->qpos[qpos_adr_[i]];
    (*xi)(m_sel_ + i) = s->qvel[dof_adr_[i]];
  }
}

void StirlingLinearizer::PerturbedStep(double* coord, double delta, Skip skip,
                                       Eigen::VectorXd* output,
                                       Eigen::VectorXd* next) {
  Restore();
  *coord += delta;
  Step(skip, output);
  ReadState(next);
}

void StirlingLinearizer::LinearizeCentral() {
  mjData* s = scratch_.get();
  // Paper eq. 6 with h = k_s: mu_i delta_i psi = (psi(x + h e_i) -
  // psi(x - h e_i)) / 2, so column i = mu_i delta_i psi / h is the central
  // difference (psi(+) - psi(-)) / (2 h) (derivation in docs/linearize.md).
  const double h = config_.k_s;
  const double inv_2h = 0.5 / h;
  const bool has_output = !axes_.empty();

  // Positions first: they redo every stage, and the nominal step after them
  // leaves the position and velocity stages at x0 for the skipping steps.
  for (int i = 0; i < m_sel_; ++i) {
    double* q = &s->qpos[qpos_adr_[i]];
    PerturbedStep(q, h, Skip::kNone, has_output ? &out_plus_ : nullptr,
                  &next_plus_);
    PerturbedStep(q, -h, Skip::kNone, has_output ? &out_minus_ : nullptr,
                  &next_minus_);
    model_.A.col(i) = (next_plus_ - next_minus_) * inv_2h;
    if (has_output) model_.C.col(i) = (out_plus_ - out_minus_) * inv_2h;
  }
  Restore();
  Step(Skip::kNone, has_output ? &nominal_output_ : nullptr);
  ReadState(&nominal_next_);

  // Torques change only actuation onward.
  const Skip torque_skip = euler_ ? Skip::kVelocity : Skip::kNone;
  for (int i = 0; i < m_sel_; ++i) {
    double* tau = &s->ctrl[actuator_ids_[i]];
    PerturbedStep(tau, h, torque_skip, nullptr, &next_plus_);
    PerturbedStep(tau, -h, torque_skip, nullptr, &next_minus_);
    model_.B.col(i) = (next_plus_ - next_minus_) * inv_2h;
  }
  // Velocities keep the position stage (last computed at x0 above).
  const Skip velocity_skip = euler_ ? Skip::kPosition : Skip::kNone;
  for (int i = 0; i < m_sel_; ++i) {
    double* qd = &s->qvel[dof_adr_[i]];
    PerturbedStep(qd, h, velocity_skip, nullptr, &next_plus_);
    PerturbedStep(qd, -h, velocity_skip, nullptr, &next_minus_);
    model_.A.col(m_sel_ + i) = (next_plus_ - next_minus_) * inv_2h;
  }
}

void StirlingLinearizer::LinearizeForward() {
  mjData* s = scratch_.get();
  const double h = config_.k_s;
  const double inv_h = 1.0 / h;
  const bool has_output = !axes_.empty();
  // psi(x + h e_i) into the columns first; the nominal step after them
  // leaves the position and velocity stages at x0 for the skipping steps.
  for (int i = 0; i < m_sel_; ++i) {
    PerturbedStep(&s->qpos[qpos_adr_[i]], h, Skip::kNone,
                  has_output ? &out_plus_ : nullptr, &next_plus_);
    model_.A.col(i) = next_plus_;
    if (has_output) model_.C.col(i) = out_plus_;
  }
  Restore();
  capture_m_ = b_analytic_ok_;
  Step(Skip::kNone, has_output ? &nominal_output_ : nullptr);
  capture_m_ = false;
  ReadState(&nominal_next_);
  for (int i = 0; i < m_sel_; ++i) {
    model_.A.col(i) = (model_.A.col(i) - nominal_next_) * inv_h;
    if (has_output) {
      model_.C.col(i) = (model_.C.col(i) - nominal_output_) * inv_h;
    }
  }
  AnalyticB();
  const Skip torque_skip = euler_ ? Skip::kVelocity : Skip::kNone;
  for (int i = 0; i < m_sel_; ++i) {
    if (!b_fd_[i]) continue;
    PerturbedStep(&s->ctrl[actuator_ids_[i]], h, torque_skip, nullptr,
                  &next_plus_);
    model_.B.col(i) = (next_plus_ - nominal_next_) * inv_h;
  }
  const Skip velocity_skip = euler_ ? Skip::kPosition : Skip::kNone;
  for (int i = 0; i < m_sel_; ++i) {
    PerturbedStep(&s->qvel[dof_adr_[i]], h, velocity_skip, nullptr,
                  &next_plus_);
    model_.A.col(m_sel_ + i) = (next_plus_ - nominal_next_) * inv_h;
  }
}

void StirlingLinearizer::AnalyticB() {
  const mjModel* m = step_model_;
  const mjData* s = scratch_.get();
  const int nv = m->nv;
  const double h = config_.k_s;
  for (int i = 0; i < m_sel_; ++i) {
    const int a = actuator_ids_[i];
    // MuJoCo clamps ctrl inside the step: near a limit the step is not
    // linear in the torque over [tau0, tau0 + k_s].
    const bool clamped = m->actuator_ctrllimited[a] &&
                         !(m->opt.disableflags & mjDSBL_CLAMPCTRL) &&
                         (tau0_(i) < m->actuator_ctrlrange[2 * a] ||
                          tau0_(i) + h > m->actuator_ctrlrange[2 * a + 1]);
    b_fd_[i] = !b_analytic_ok_ || clamped;
  }
  if (!b_analytic_ok_) return;
  // The Newton solver's qacc minimises 1/2 (a - a0)' M (a - a0) plus, per
  // constraint row, a cost that is quadratic (1/2 D (J a - aref)^2), linear
  // (friction beyond its limit, a constant force) or zero. In that piece
  // qacc is affine in M a0 = qfrc_smooth, which the torque enters with unit
  // gain: dqacc/dtau = H^-1 e with H = M + sum_quadratic D J'J. An elliptic
  // cone is not piecewise quadratic: differences then.
  for (int r = 0; r < s->nefc; ++r) {
    if (s->efc_state[r] == mjCNSTRSTATE_CONE) {
      std::fill(b_fd_.begin(), b_fd_.end(), true);
      return;
    }
  }
  for (int r = 0; r < nv; ++r) {
    for (int c = 0; c < nv; ++c) m_full_(r, c) = m_buf_[r * nv + c];
  }
  hessian_ = m_full_;
  const bool sparse = mj_isSparse(m);
  for (int r = 0; r < s->nefc; ++r) {
    if (s->efc_state[r] != mjCNSTRSTATE_QUADRATIC) continue;
    const double D = s->efc_D[r];
    if (sparse) {
      const int adr = s->efc_J_rowadr[r], nnz = s->efc_J_rownnz[r];
      for (int p = 0; p < nnz; ++p) {
        for (int q = 0; q < nnz; ++q) {
          hessian_(s->efc_J_colind[adr + p], s->efc_J_colind[adr + q]) +=
              D * s->efc_J[adr + p] * s->efc_J[adr + q];
        }
      }
    } else {
      const mjtNum* J = s->efc_J + static_cast<size_t>(r) * nv;
      for (int p = 0; p < nv; ++p) {
        if (J[p] == 0) continue;
        for (int q = 0; q < nv; ++q) hessian_(p, q) += D * J[p] * J[q];
      }
    }
  }
  rhs_.setZero();
  for (int i = 0; i < m_sel_; ++i) rhs_(dof_adr_[i], i) = 1.0;
  h_llt_.compute(hessian_);
  sol_ = rhs_;
  h_llt_.solveInPlace(sol_);
  // mj_Euler integrates joint damping implicitly: qvel+ = qvel + dt (M +
  // dt D)^-1 M qacc; without damping qvel+ = qvel + dt qacc.
  const double dt = m->opt.timestep;
  bool damped = false;
  for (int v = 0; v < nv; ++v) damped = damped || m->dof_damping[v] > 0;
  if (damped) {
    rhs_.noalias() = m_full_ * sol_;
    hessian_ = m_full_;
    for (int v = 0; v < nv; ++v) hessian_(v, v) += dt * m->dof_damping[v];
    md_llt_.compute(hessian_);
    sol_ = rhs_;
    md_llt_.solveInPlace(sol_);
  }
  // qpos+ = qpos + dt qvel+ for hinge and slide joints.
  for (int i = 0; i < m_sel_; ++i) {
    if (b_fd_[i]) continue;
    for (int r = 0; r < m_sel_; ++r) {
      const double dv = dt * sol_(dof_adr_[r], i);
      model_.B(m_sel_ + r, i) = dv;
      model_.B(r, i) = dt * dv;
    }
  }
}

const LinearModel& StirlingLinearizer::Linearize(const mjData* d,
                                                 const Eigen::VectorXd& tau) {
  if (!d) Invalid("data", "Linearize: expected data, got null");
  if (tau.size() != m_sel_) {
    Invalid("tau", "Linearize: tau: expected " + std::to_string(m_sel_) +
                       " torques, got " + std::to_string(tau.size()));
  }
  const mjModel* m = m_;
  mjData* s = scratch_.get();
  src_ = d;
  tau0_ = tau;
  // Inputs that no step changes: copied once here.
  mju_copy(s->mocap_pos, d->mocap_pos, 3 * m->nmocap);
  mju_copy(s->mocap_quat, d->mocap_quat, 4 * m->nmocap);
  mju_copy(s->xfrc_applied, d->xfrc_applied, 6 * m->nbody);
  mju_copy(s->qfrc_applied, d->qfrc_applied, m->nv);
  mju_copy(s->userdata, d->userdata, m->nuserdata);
  for (int i = 0; i < m_sel_; ++i) {
    xi0_(i) = d->qpos[qpos_adr_[i]];
    xi0_(m_sel_ + i) = d->qvel[dof_adr_[i]];
  }

  if (config_.scheme == DifferenceScheme::kForward) {
    LinearizeForward();
  } else {
    LinearizeCentral();
  }
  // P depends on positions only: C's velocity columns stay zero.

  // Eq. 7-8: the affine terms make the model exact at the operating point.
  model_.w = nominal_next_;
  model_.w.noalias() -= model_.A * xi0_;
  model_.w.noalias() -= model_.B * tau0_;
  model_.w_o = nominal_output_;
  model_.w_o.noalias() -= model_.C * xi0_;
  src_ = nullptr;
  return model_;
}

}  // namespace ortholab
