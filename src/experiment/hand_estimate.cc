#include "experiment/hand_estimate.h"

namespace ortholab {

namespace {

// Damping of the least-squares solve (m^2, against J J' entries of order
// 0.1-1 m^2): keeps the estimate finite at a singular pose.
constexpr double kDampingM2 = 1e-9;

}  // namespace

HandForceEstimator::HandForceEstimator(const mjModel* m, int site_id)
    : m_(m),
      site_id_(site_id),
      jacp_(3 * m->nv),
      jacr_(3 * m->nv),
      tau_e_(m->nv),
      jac_(6, m->nv) {}

Eigen::Vector3d HandForceEstimator::Estimate(const mjData* d) {
  const int nv = m_->nv;
  // The model's gravity torque G: each body's weight through its centre of
  // mass Jacobian (what qfrc_bias holds at rest).
  tau_e_.setZero();
  for (int b = 1; b < m_->nbody; ++b) {
    const double mass = m_->body_mass[b];
    if (mass == 0.0) continue;
    mj_jacBodyCom(m_, d, jacp_.data(), nullptr, b);
    for (int i = 0; i < nv; ++i) {
      double g = 0.0;
      for (int k = 0; k < 3; ++k)
        g -= jacp_[k * nv + i] * mass * m_->opt.gravity[k];
      tau_e_[i] += g;
    }
  }
  // Minus the torque sensors (the actuators' torque) and the friction the
  // model knows: passive damping (and springs) and dof frictionloss.
  for (int i = 0; i < nv; ++i)
    tau_e_[i] -= d->qfrc_actuator[i] + d->qfrc_passive[i];
  for (int r = 0; r < d->nefc; ++r) {
    if (d->efc_type[r] == mjCNSTR_FRICTION_DOF)
      tau_e_[d->efc_id[r]] -= d->efc_force[r];
  }
  mj_jacSite(m_, d, jacp_.data(), jacr_.data(), site_id_);
  for (int k = 0; k < 3; ++k) {
    for (int i = 0; i < nv; ++i) {
      jac_(k, i) = jacp_[k * nv + i];
      jac_(3 + k, i) = jacr_[k * nv + i];
    }
  }
  // Least squares of J' w = tau_e: (J J' + damping) w = J tau_e.
  Eigen::Matrix<double, 6, 6> normal = jac_ * jac_.transpose();
  normal.diagonal().array() += kDampingM2;
  const Eigen::Matrix<double, 6, 1> rhs = jac_ * tau_e_;
  const Eigen::Matrix<double, 6, 1> wrench = normal.ldlt().solve(rhs);
  return wrench.head<3>();
}

}  // namespace ortholab
