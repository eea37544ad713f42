#include "qp_test_problems.h"

namespace ortholab {

OcpQp ScalarTestQp(int ng) {
  OcpQp qp;
  qp.Resize(1, 1, 1, ng);
  qp.x0 << 1.0;
  qp.A[0] << 1.0;
  qp.B[0] << 1.0;
  qp.R[0] << 1.0;
  qp.Q[1] << 1.0;
  return qp;
}

OcpQpSolution ZeroSolution(const OcpQp& qp) {
  OcpQpSolution s;
  s.x.assign(qp.N + 1, Eigen::VectorXd::Zero(qp.nx));
  s.x[0] = qp.x0;
  s.u.assign(qp.N, Eigen::VectorXd::Zero(qp.nu));
  s.pi.assign(qp.N, Eigen::VectorXd::Zero(qp.nx));
  s.lam_lbx.assign(qp.N + 1, Eigen::VectorXd::Zero(qp.nx));
  s.lam_ubx = s.lam_lbx;
  s.lam_lbu.assign(qp.N, Eigen::VectorXd::Zero(qp.nu));
  s.lam_ubu = s.lam_lbu;
  s.lam_lg.assign(qp.N + 1, Eigen::VectorXd::Zero(qp.ng));
  s.lam_ug = s.lam_lg;
  return s;
}

OcpQp RandomCoupledLq(int N, int nx, int nu, double a_scale,
                      std::mt19937* rng) {
  std::normal_distribution<double> g;
  auto randm = [&](int r, int c) {
    Eigen::MatrixXd m(r, c);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) m(i, j) = g(*rng);
    return m;
  };
  OcpQp qp;
  qp.Resize(N, nx, nu, 0);
  qp.x0 = randm(nx, 1);
  for (int k = 0; k <= N; ++k) {
    const Eigen::MatrixXd m = randm(nx + nu, nx + nu);
    const Eigen::MatrixXd h =
        m * m.transpose() + Eigen::MatrixXd::Identity(nx + nu, nx + nu);
    qp.Q[k] = h.topLeftCorner(nx, nx);
    qp.R[k] = h.bottomRightCorner(nu, nu);
    qp.S[k] = h.bottomLeftCorner(nu, nx);
    qp.q[k] = randm(nx, 1);
    qp.r[k] = randm(nu, 1);
    if (k < N) {
      qp.A[k] = a_scale * randm(nx, nx);
      qp.B[k] = randm(nx, nu);
      qp.b[k] = randm(nx, 1);
    }
  }
  qp.Validate();
  return qp;
}

OcpQpSolution DenseKktSolution(const OcpQp& qp) {
  const int N = qp.N, nx = qp.nx, nu = qp.nu;
  // u_k at k (nx + nu), x_k at k (nx + nu) - nx.
  const int nz = N * (nx + nu), ne = N * nx;
  auto iu = [&](int k) { return k * (nx + nu); };
  auto ix = [&](int k) { return k * (nx + nu) - nx; };
  // K = [H E'; E 0] over [z; pi], rhs = [-h; e]: cost H z + h, dynamics
  // rows E z = e (A_k x_k + B_k u_k - x_{k+1} = -b_k).
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(nz + ne, nz + ne);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(nz + ne);
  for (int k = 0; k <= N; ++k) {
    if (k >= 1) {
      K.block(ix(k), ix(k), nx, nx) = qp.Q[k];
      rhs.segment(ix(k), nx) = -qp.q[k];
    }
    if (k == N) continue;
    K.block(iu(k), iu(k), nu, nu) = qp.R[k];
    rhs.segment(iu(k), nu) = -qp.r[k];
    const int row = nz + k * nx;
    if (k >= 1) {
      K.block(iu(k), ix(k), nu, nx) = qp.S[k];
      K.block(ix(k), iu(k), nx, nu) = qp.S[k].transpose();
      K.block(row, ix(k), nx, nx) = qp.A[k];
      rhs.segment(row, nx) = -qp.b[k];
    } else {
      rhs.segment(iu(0), nu) -= qp.S[0] * qp.x0;
      rhs.segment(row, nx) = -qp.b[0] - qp.A[0] * qp.x0;
    }
    K.block(row, iu(k), nx, nu) = qp.B[k];
    K.block(row, ix(k + 1), nx, nx) = -Eigen::MatrixXd::Identity(nx, nx);
  }
  K.topRightCorner(nz, ne) = K.bottomLeftCorner(ne, nz).transpose();
  const Eigen::VectorXd sol = K.fullPivLu().solve(rhs);

  OcpQpSolution s = ZeroSolution(qp);
  for (int k = 0; k < N; ++k) {
    s.u[k] = sol.segment(iu(k), nu);
    s.x[k + 1] = sol.segment(ix(k + 1), nx);
    s.pi[k] = sol.segment(nz + k * nx, nx);
  }
  return s;
}

}  // namespace ortholab
