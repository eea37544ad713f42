#include "experiment/hand_estimate.h"

namespace ortholab {

namespace {

// Damping of the least-squares solve (m^2, against J J' entries of order
// 0.1-1 m^2): keeps the estimate finite at a singular pose.
constexpr double kDampingM2 = 1e-9;

}  // namespace

HandForceEstimator::HandForceEstimator(const mjModel* m, int site_id,
                                       HandEstimateCompensation compensation)
    : m_(m),
      site_id_(site_id),
      compensation_(compensation),
      jacp_(3 * m->nv),
      jacr_(3 * m->nv),
      inertial_(m->nv),
      tau_e_(m->nv),
      gravity_(m->nv),
      jac_(6, m->nv) {}

Eigen::Vector3d HandForceEstimator::Estimate(const mjData* d) {
  const int nv = m_->nv;
  // The model's gravity torque G: each body's weight through its centre of
  // mass Jacobian (what qfrc_bias holds at rest).
  gravity_.setZero();
  for (int b = 1; b < m_->nbody; ++b) {
    const double mass = m_->body_mass[b];
    if (mass == 0.0) continue;
    mj_jacBodyCom(m_, d, jacp_.data(), nullptr, b);
    for (int i = 0; i < nv; ++i) {
      double g = 0.0;
      for (int k = 0; k < 3; ++k)
        g -= jacp_[k * nv + i] * mass * m_->opt.gravity[k];
      gravity_[i] += g;
    }
  }
  tau_e_ = gravity_;
  // Minus the torque sensors (the actuators' torque) and the share c_f of
  // the friction the model knows: passive damping (and springs) and dof
  // frictionloss.
  const double c_f = compensation_.friction;
  for (int i = 0; i < nv; ++i)
    tau_e_[i] -= d->qfrc_actuator[i] + c_f * d->qfrc_passive[i];
  for (int r = 0; r < d->nefc; ++r) {
    if (d->efc_type[r] == mjCNSTR_FRICTION_DOF)
      tau_e_[d->efc_id[r]] -= c_f * d->efc_force[r];
  }
  // Plus the share c_i of the inertial and Coriolis torques: M qdd +
  // qfrc_bias - G (skipped at 0, the paper's estimate, so it stays exact).
  const double c_i = compensation_.inertia;
  if (c_i != 0.0) {
    mj_mulM(m_, d, inertial_.data(), d->qacc);
    for (int i = 0; i < nv; ++i)
      tau_e_[i] += c_i * (inertial_[i] + d->qfrc_bias[i] - gravity_[i]);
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
