#include "mpc_shaped_qp.h"

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

namespace ortholab {
namespace {

constexpr double kDt = 1e-3;      // s
constexpr double kDtauMax = 1.0;  // Nm per step
constexpr double kTauMax = 50.0;  // Nm
constexpr double kRtau = 0.02;    // weight on dtau
constexpr int kEndEffectorRows = 2;

}  // namespace

MpcShapedQpGenerator::MpcShapedQpGenerator(int m, int N, uint64_t seed)
    : m_(m), N_(N) {
  if (m < 1 || N < 1) {
    throw std::invalid_argument(
        "MpcShapedQpGenerator: expected m >= 1 and N >= 1, got m = " +
        std::to_string(m) + ", N = " + std::to_string(N));
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unif(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  auto uni = [&](double lo, double hi) { return lo + (hi - lo) * unif(rng); };

  // Inertia with eigenvalues in [0.1, 2] kg m^2, random orientation.
  Eigen::MatrixXd g(m, m);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) g(i, j) = gauss(rng);
  }
  const Eigen::MatrixXd rot =
      Eigen::HouseholderQR<Eigen::MatrixXd>(g).householderQ() *
      Eigen::MatrixXd::Identity(m, m);
  Eigen::VectorXd eig(m);
  for (int i = 0; i < m; ++i) eig(i) = uni(0.1, 2.0);
  const Eigen::MatrixXd minv =
      rot * eig.cwiseInverse().asDiagonal() * rot.transpose();
  // Joint stiffness (Nm/rad) and damping (Nm s/rad) of the compliant arm.
  Eigen::VectorXd stiff(m), damp(m), gravity(m);
  for (int i = 0; i < m; ++i) {
    stiff(i) = uni(0.0, 20.0);
    damp(i) = uni(0.5, 2.0);
    gravity(i) = uni(-5.0, 5.0);
  }
  const int n2 = 2 * m;
  Eigen::MatrixXd a_xi = Eigen::MatrixXd::Identity(n2, n2);
  a_xi.block(0, m, m, m).diagonal().setConstant(kDt);
  a_xi.block(m, 0, m, m) = -kDt * minv * stiff.asDiagonal();
  a_xi.block(m, m, m, m) -= kDt * minv * damp.asDiagonal();
  Eigen::MatrixXd b_xi(n2, m);
  b_xi << kDt * kDt * minv, kDt * minv;

  A_ = Eigen::MatrixXd::Zero(3 * m, 3 * m);
  A_.topLeftCorner(n2, n2) = a_xi;
  A_.topRightCorner(n2, m) = b_xi;
  A_.bottomRightCorner(m, m).setIdentity();
  B_ = Eigen::MatrixXd::Zero(3 * m, 3 * m);
  B_.topLeftCorner(n2, m) = b_xi;
  B_.block(n2, 0, m, m).setIdentity();
  b_ = Eigen::VectorXd::Zero(3 * m);
  b_.head(n2) = -b_xi * gravity;

  w1_.resize(n2);
  w2_.resize(n2);
  for (int i = 0; i < m; ++i) {
    const double f = m > 1 ? static_cast<double>(i) / (m - 1) : 0.0;
    w1_(i) = 1e8 * (1.0 - 0.2 * f);
    w2_(i) = 8e7 * (1.0 - 0.2 * f);
    w1_(m + i) = 1e3;
    w2_(m + i) = 1e2;
  }

  q_center_.resize(m);
  for (int i = 0; i < m; ++i) q_center_(i) = uni(-0.5, 0.5);
  amplitude_rad_ = 0.3;
  // Slow enough (<= 0.9 rad/s) for the arm to stop within the 50 ms
  // horizon under the torque limits, so closed-loop sequences stay feasible.
  omega_rad_s_ = 2.0 * M_PI * uni(0.2, 0.5);
  phase_rad_ = uni(0.0, 2.0 * M_PI);
  // v: joint range narrower than the reference swing, speed limit.
  v_lo_.resize(n2);
  v_hi_.resize(n2);
  v_lo_.head(m) = q_center_.array() - 0.25;
  v_hi_.head(m) = q_center_.array() + 0.25;
  v_lo_.tail(m).setConstant(-2.0);
  v_hi_.tail(m).setConstant(2.0);

  cp_.resize(kEndEffectorRows, m);
  for (int i = 0; i < kEndEffectorRows; ++i) {
    for (int j = 0; j < m; ++j) cp_(i, j) = gauss(rng);
  }
  h_ = cp_ * q_center_ +
       0.5 * amplitude_rad_ * cp_.cwiseAbs().rowwise().sum() / std::sqrt(m);

  x_init_ = Eigen::VectorXd::Zero(3 * m);
  for (int i = 0; i < m; ++i) {
    x_init_(i) =
        q_center_(i) + amplitude_rad_ * std::sin(phase_rad_) + uni(-0.05, 0.05);
  }
  x_init_.tail(m) = gravity;
  // The start must satisfy the end-effector rows with a margin.
  const Eigen::VectorXd ee0 = cp_ * x_init_.head(m);
  h_ = h_.cwiseMax((ee0.array() + 0.02).matrix());
}

OcpQp MpcShapedQpGenerator::Make(int step, const Eigen::VectorXd& x0) const {
  const int m = m_, n2 = 2 * m, nx = 3 * m, nu = 3 * m;
  const double inf = std::numeric_limits<double>::infinity();
  OcpQp qp;
  qp.Resize(N_, nx, nu, m + kEndEffectorRows);
  if (x0.size() != nx) {
    throw std::invalid_argument("MpcShapedQpGenerator::Make: x0: expected " +
                                std::to_string(nx) + ", got " +
                                std::to_string(x0.size()));
  }
  qp.x0 = x0;
  Eigen::VectorXd xi_d(n2);
  for (int k = 0; k <= N_; ++k) {
    const double t = (step + k) * kDt;
    const double s = omega_rad_s_ * t + phase_rad_;
    xi_d.head(m) = q_center_.array() + amplitude_rad_ * std::sin(s);
    xi_d.tail(m).setConstant(amplitude_rad_ * omega_rad_s_ * std::cos(s));
    // General rows: tau_prev + dtau in the torque range, end-effector rows.
    qp.C[k].block(0, n2, m, m).setIdentity();
    qp.lg[k].head(m).setConstant(-kTauMax);
    qp.ug[k].head(m).setConstant(kTauMax);
    qp.C[k].bottomLeftCorner(kEndEffectorRows, m) = cp_;
    // Not at k = 0: x0 is measured, a violated row there would make the
    // whole QP infeasible.
    qp.ug[k].tail(kEndEffectorRows) =
        k == 0 ? Eigen::VectorXd::Constant(kEndEffectorRows, inf) : h_;
    qp.lg[k].tail(kEndEffectorRows).setConstant(-inf);
    if (k == N_) {
      qp.Q[k].topLeftCorner(n2, n2) = w2_.asDiagonal();
      qp.q[k].head(n2) = -w2_.cwiseProduct(xi_d);
      break;
    }
    qp.A[k] = A_;
    qp.B[k] = B_;
    qp.b[k] = b_;
    qp.D[k].topLeftCorner(m, m).setIdentity();
    qp.Q[k].topLeftCorner(n2, n2) = w1_.asDiagonal();
    qp.R[k].topLeftCorner(m, m).diagonal().setConstant(kRtau);
    qp.R[k].bottomRightCorner(n2, n2) = (w1_ + w2_).asDiagonal();
    qp.S[k].bottomLeftCorner(n2, n2) = -Eigen::MatrixXd(w1_.asDiagonal());
    qp.r[k].tail(n2) = -w2_.cwiseProduct(xi_d);
    qp.lbu[k].head(m).setConstant(-kDtauMax);
    qp.ubu[k].head(m).setConstant(kDtauMax);
    qp.lbu[k].tail(n2) = v_lo_;
    qp.ubu[k].tail(n2) = v_hi_;
  }
  return qp;
}

Eigen::VectorXd MpcShapedQpGenerator::Step(const Eigen::VectorXd& x,
                                           const Eigen::VectorXd& u) const {
  return A_ * x + B_ * u + b_;
}

OcpQp MakeMpcShapedQp(int m, int N, uint64_t seed) {
  MpcShapedQpGenerator gen(m, N, seed);
  return gen.Make(0, gen.initial_state());
}

}  // namespace ortholab
