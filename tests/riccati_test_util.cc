#include "riccati_test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace ortholab {
DenseResult DenseSolve(const OcpQp& qp, const std::vector<ActiveRow>& active) {
  const int N = qp.N, nx = qp.nx, nu = qp.nu, n = N * nu;
  // x_k = xf[k] + G[k] * U.
  std::vector<Eigen::VectorXd> xf(N + 1);
  std::vector<Eigen::MatrixXd> G(N + 1, Eigen::MatrixXd::Zero(nx, n));
  xf[0] = qp.x0;
  for (int k = 0; k < N; ++k) {
    xf[k + 1] = qp.A[k] * xf[k] + qp.b[k];
    G[k + 1] = qp.A[k] * G[k];
    G[k + 1].middleCols(k * nu, nu) += qp.B[k];
  }
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
  for (int k = 0; k <= N; ++k) {
    // Stage cost in (x_k, u_k) with x_k = xf + G U, u_k = E U.
    Eigen::MatrixXd E = Eigen::MatrixXd::Zero(nu, n);
    if (k < N) E.middleCols(k * nu, nu).setIdentity();
    H += G[k].transpose() * qp.Q[k] * G[k];
    g += G[k].transpose() * (qp.Q[k] * xf[k] + qp.q[k]);
    if (k < N) {
      H += E.transpose() * qp.R[k] * E + E.transpose() * qp.S[k] * G[k] +
           G[k].transpose() * qp.S[k].transpose() * E;
      g += E.transpose() * (qp.S[k] * xf[k] + qp.r[k]);
    }
  }
  const int na = static_cast<int>(active.size());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(na, n);
  Eigen::VectorXd e(na);
  for (int a = 0; a < na; ++a) {
    const ActiveRow& row = active[a];
    J.row(a) = row.cx.transpose() * G[row.stage];
    if (row.stage < N) J.row(a).segment(row.stage * nu, nu) += row.cu;
    e(a) = row.value - row.cx.dot(xf[row.stage]);
  }
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + na, n + na);
  K.topLeftCorner(n, n) = H;
  K.topRightCorner(n, na) = J.transpose();
  K.bottomLeftCorner(na, n) = J;
  Eigen::VectorXd rhs(n + na);
  rhs << -g, e;
  Eigen::VectorXd d(n + na);
  for (int i = 0; i < n + na; ++i) {
    const double m = K.row(i).cwiseAbs().maxCoeff();
    d(i) = m > 0.0 ? 1.0 / std::sqrt(m) : 1.0;
  }
  const Eigen::MatrixXd Ks = d.asDiagonal() * K * d.asDiagonal();
  const Eigen::VectorXd y = Ks.fullPivLu().solve(d.asDiagonal() * rhs);
  const Eigen::VectorXd U = d.head(n).cwiseProduct(y.head(n));
  DenseResult out;
  out.x.resize(N + 1);
  out.u.resize(N);
  out.pi.resize(N);
  for (int k = 0; k <= N; ++k) out.x[k] = xf[k] + G[k] * U;
  for (int k = 0; k < N; ++k) out.u[k] = U.segment(k * nu, nu);
  out.pi[N - 1] = qp.Q[N] * out.x[N] + qp.q[N];
  for (int k = N - 1; k >= 1; --k) {
    out.pi[k - 1] = qp.Q[k] * out.x[k] + qp.S[k].transpose() * out.u[k] +
                    qp.q[k] + qp.A[k].transpose() * out.pi[k];
  }
  return out;
}

double MaxAbs(const std::vector<Eigen::VectorXd>& v) {
  double m = 0.0;
  for (const auto& e : v) {
    if (e.size() > 0) m = std::max(m, e.cwiseAbs().maxCoeff());
  }
  return m;
}
double MaxDiff(const std::vector<Eigen::VectorXd>& a,
               const std::vector<Eigen::VectorXd>& b) {
  double m = 0.0;
  for (size_t k = 0; k < a.size(); ++k) {
    if (a[k].size() > 0) m = std::max(m, (a[k] - b[k]).cwiseAbs().maxCoeff());
  }
  return m;
}

void ExpectSameAnswer(const OcpQpSolution& a, const OcpQpSolution& b,
                      double x_rel, double u_rel, const std::string& what) {
  EXPECT_LE(MaxDiff(a.x, b.x), x_rel * std::max(1.0, MaxAbs(b.x))) << what;
  EXPECT_LE(MaxDiff(a.u, b.u), u_rel * std::max(1.0, MaxAbs(b.u))) << what;
  EXPECT_LE(std::abs(a.objective - b.objective),
            1e-12 * std::max(1.0, std::abs(b.objective)))
      << what;
}

Eigen::MatrixXd RandomSpd(int n, std::mt19937_64* rng, double shift) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd m(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) m(i, j) = g(*rng);
  }
  return m * m.transpose() / n + shift * Eigen::MatrixXd::Identity(n, n);
}

OcpQp RandomLq(int N, int nx, int nu, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  auto rnd = [&](int r, int c) {
    Eigen::MatrixXd m(r, c);
    for (int i = 0; i < r; ++i) {
      for (int j = 0; j < c; ++j) m(i, j) = g(rng);
    }
    return m;
  };
  OcpQp qp;
  qp.Resize(N, nx, nu, 0);
  qp.x0 = rnd(nx, 1);
  for (int k = 0; k <= N; ++k) {
    qp.Q[k] = RandomSpd(nx, &rng, 0.5);
    qp.q[k] = rnd(nx, 1);
    if (k < N) {
      qp.A[k] = Eigen::MatrixXd::Identity(nx, nx) + 0.3 * rnd(nx, nx);
      qp.B[k] = rnd(nx, nu);
      qp.b[k] = 0.1 * rnd(nx, 1);
      qp.R[k] = RandomSpd(nu, &rng, 0.5);
      qp.S[k] = 0.1 * rnd(nu, nx);
      qp.r[k] = rnd(nu, 1);
    }
  }
  return qp;
}

Scale ProblemScale(const OcpQp& qp, const OcpQpSolution& sol) {
  double h = 0.0;
  for (int k = 0; k <= qp.N; ++k) {
    h = std::max(h, qp.Q[k].cwiseAbs().maxCoeff());
    if (k < qp.N) h = std::max(h, qp.R[k].cwiseAbs().maxCoeff());
  }
  return {h * std::max(1.0, MaxAbs(sol.x)), std::max(1.0, MaxAbs(sol.x))};
}

void ExpectSameSolution(const OcpQpSolution& sol, const DenseResult& ref,
                        double rel) {
  const double xs = std::max(1.0, MaxAbs(ref.x));
  const double us = std::max(1.0, MaxAbs(ref.u));
  const double ps = std::max(1.0, MaxAbs(ref.pi));
  EXPECT_LE(MaxDiff(sol.x, ref.x), rel * xs);
  EXPECT_LE(MaxDiff(sol.u, ref.u), rel * us);
  EXPECT_LE(MaxDiff(sol.pi, ref.pi), rel * ps);
}

std::vector<ActiveRow> ActiveSet(const OcpQp& qp, const OcpQpSolution& sol) {
  std::vector<ActiveRow> act;
  auto near = [](double v, double b) {
    return std::abs(v - b) <= 1e-7 * (1.0 + std::abs(b));
  };
  for (int k = 0; k <= qp.N; ++k) {
    for (int i = 0; i < qp.nx && k >= 1; ++i) {
      for (double bnd : {qp.lbx[k](i), qp.ubx[k](i)}) {
        if (near(sol.x[k](i), bnd)) {
          ActiveRow r{k, Eigen::VectorXd::Zero(qp.nx),
                      Eigen::VectorXd::Zero(qp.nu), bnd};
          r.cx(i) = 1.0;
          act.push_back(r);
        }
      }
    }
    for (int i = 0; i < qp.nu && k < qp.N; ++i) {
      for (double bnd : {qp.lbu[k](i), qp.ubu[k](i)}) {
        if (near(sol.u[k](i), bnd)) {
          ActiveRow r{k, Eigen::VectorXd::Zero(qp.nx),
                      Eigen::VectorXd::Zero(qp.nu), bnd};
          r.cu(i) = 1.0;
          act.push_back(r);
        }
      }
    }
    for (int i = 0; i < qp.ng; ++i) {
      double v = qp.C[k].row(i).dot(sol.x[k]);
      if (k < qp.N) v += qp.D[k].row(i).dot(sol.u[k]);
      for (double bnd : {qp.lg[k](i), qp.ug[k](i)}) {
        if (near(v, bnd)) {
          act.push_back({k, qp.C[k].row(i).transpose(),
                         k < qp.N ? Eigen::VectorXd(qp.D[k].row(i).transpose())
                                  : Eigen::VectorXd::Zero(qp.nu),
                         bnd});
        }
      }
    }
  }
  return act;
}

// KKT residuals relative to the problem's scale. The solver stops at 1e-8
// on residuals scaled by 1 / max|Q, R| (1.8e8 here) and with x of order
// 50 Nm: 1e-8 relative to |Q| |x| is the contract, 1e-6 leaves margin
// for the unscaling. Equality and bounds are in the variables' own units.
void ExpectKktSmall(const OcpQp& qp, const OcpQpSolution& sol) {
  const KktResiduals r = ComputeKktResiduals(qp, sol);
  const Scale s = ProblemScale(qp, sol);
  EXPECT_LE(r.stationarity, 1e-6 * s.gradient);
  EXPECT_LE(r.equality, 1e-8 * s.state);
  EXPECT_LE(r.inequality, 1e-8 * s.state);
  EXPECT_LE(r.complementarity, 1e-6 * s.gradient);
  EXPECT_LE(r.dual_sign, 0.0);
}

void ExpectBitIdentical(const OcpQpSolution& a, const OcpQpSolution& b,
                        const std::string& what) {
  ASSERT_EQ(a.status, b.status) << what;
  EXPECT_EQ(a.iterations, b.iterations) << what;
  EXPECT_EQ(a.objective, b.objective) << what;
  auto same = [&](const std::vector<Eigen::VectorXd>& u,
                  const std::vector<Eigen::VectorXd>& v, const char* name) {
    ASSERT_EQ(u.size(), v.size()) << what << " " << name;
    for (size_t k = 0; k < u.size(); ++k) {
      EXPECT_TRUE(u[k] == v[k]) << what << " " << name << "[" << k << "]";
    }
  };
  same(a.x, b.x, "x");
  same(a.u, b.u, "u");
  same(a.pi, b.pi, "pi");
  same(a.lam_lbx, b.lam_lbx, "lam_lbx");
  same(a.lam_ubx, b.lam_ubx, "lam_ubx");
  same(a.lam_lbu, b.lam_lbu, "lam_lbu");
  same(a.lam_ubu, b.lam_ubu, "lam_ubu");
  same(a.lam_lg, b.lam_lg, "lam_lg");
  same(a.lam_ug, b.lam_ug, "lam_ug");
}

}  // namespace ortholab
