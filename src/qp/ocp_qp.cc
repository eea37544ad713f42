// OcpQp shape checks, objective and KKT residuals.
//
// Multiplier sign convention (every QpSolver must follow it,
// ComputeKktResiduals checks it). All inequality multipliers are >= 0; the
// Lagrangian is
//
//   L = f(x, u)
//     + sum_{k=0}^{N-1} pi_k' (A_k x_k + B_k u_k + b_k - x_{k+1})
//     + sum_{k=1}^{N}   lam_ubx_k' (x_k - ubx_k) - lam_lbx_k' (x_k - lbx_k)
//     + sum_{k=0}^{N-1} lam_ubu_k' (u_k - ubu_k) - lam_lbu_k' (u_k - lbu_k)
//     + sum_{k=0}^{N}   lam_ug_k' (g_k - ug_k)   - lam_lg_k' (g_k - lg_k)
//
// with g_k = C_k x_k + D_k u_k (g_N = C_N x_N). Stationarity is taken with
// respect to u_0..u_{N-1} and x_1..x_N only (x_0 is data):
//
//   dL/du_k = R_k u_k + S_k x_k + r_k + B_k' pi_k + lam_ubu_k - lam_lbu_k
//             + D_k' (lam_ug_k - lam_lg_k)                             = 0
//   dL/dx_k = Q_k x_k + S_k' u_k + q_k + A_k' pi_k - pi_{k-1}
//             + lam_ubx_k - lam_lbx_k + C_k' (lam_ug_k - lam_lg_k)     = 0
//             (k = 1..N; at k = N there is no u, S, A or pi_N term)
//
// So pi_k is the gradient of the optimal cost-to-go with respect to x_{k+1}
// (pi_{k-1} = dV_k/dx_k). An infinite bound contributes nothing to L: its
// multiplier must be 0 and a non-zero one shows up as |lam| in the
// complementarity residual. Solution vectors are laid out like the bounds:
// lam_lbx/lam_ubx/lam_lg/lam_ug have N+1 entries, lam_lbu/lam_ubu N or N+1
// (entry N ignored), pi N; lam_lbx[0], lam_ubx[0] are ignored (any size).
//
// Q_k and R_k must be symmetric (Validate checks it): solvers may read only
// one triangle.
#include "qp/ocp_qp.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "core/error.h"
#include "core/text.h"

namespace ortholab {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string Name(const char* member, int k) {
  return std::string("OcpQp.") + member + "[" + std::to_string(k) + "]";
}

[[noreturn]] void Fail(const std::string& where, const std::string& what) {
  throw std::invalid_argument(where + ": " + what);
}

template <typename T>
void CheckCount(const std::vector<T>& v, size_t expected, const char* member) {
  if (v.size() != expected) {
    Fail(std::string("OcpQp.") + member,
         "expected " + std::to_string(expected) + " entries, got " +
             std::to_string(v.size()));
  }
}

void CheckMatrix(const std::vector<Eigen::MatrixXd>& v, int k, int rows,
                 int cols, const char* member) {
  const Eigen::MatrixXd& m = v[k];
  if (m.rows() != rows || m.cols() != cols) {
    Fail(Name(member, k), "expected " + std::to_string(rows) + "x" +
                              std::to_string(cols) + ", got " +
                              std::to_string(m.rows()) + "x" +
                              std::to_string(m.cols()));
  }
  if (!m.allFinite()) Fail(Name(member, k), "has a non-finite entry");
}

void CheckVector(const std::vector<Eigen::VectorXd>& v, int k, int size,
                 const char* member) {
  if (v[k].size() != size) {
    Fail(Name(member, k), "expected " + std::to_string(size) + ", got " +
                              std::to_string(v[k].size()));
  }
  if (!v[k].allFinite()) Fail(Name(member, k), "has a non-finite entry");
}

// Symmetry relative to the largest entry: products like M'M computed in
// floating point are symmetric only to rounding.
void CheckSymmetric(const std::vector<Eigen::MatrixXd>& v, int k,
                    const char* member) {
  const Eigen::MatrixXd& m = v[k];
  const double scale = std::max(1.0, m.cwiseAbs().maxCoeff());
  const double asym = (m - m.transpose()).cwiseAbs().maxCoeff();
  if (asym > 1e-9 * scale) {
    std::ostringstream s;
    s << "not symmetric (max |M - M'| = " << asym << ")";
    Fail(Name(member, k), s.str());
  }
}

void CheckBounds(const std::vector<Eigen::VectorXd>& lb,
                 const std::vector<Eigen::VectorXd>& ub, int k, int size,
                 const char* lb_name, const char* ub_name) {
  for (const auto* pair : {&lb, &ub}) {
    const char* name = pair == &lb ? lb_name : ub_name;
    if ((*pair)[k].size() != size) {
      Fail(Name(name, k), "expected " + std::to_string(size) + ", got " +
                              std::to_string((*pair)[k].size()));
    }
  }
  for (int i = 0; i < size; ++i) {
    const double l = lb[k](i), u = ub[k](i);
    const std::string idx = "(" + std::to_string(i) + ")";
    const std::string where = Name(lb_name, k) + idx;
    const std::string where_ub = Name(ub_name, k) + idx;
    if (std::isnan(l)) Fail(where, "lower bound is NaN");
    if (std::isnan(u)) Fail(where_ub, "upper bound is NaN");
    if (l == kInf) Fail(where, "lower bound is +inf");
    if (u == -kInf) Fail(where_ub, "upper bound is -inf");
    if (l > u) {
      Fail(where, "lower bound " + FormatNumber(l, kMessageDigits) +
                      " > upper bound " + FormatNumber(u, kMessageDigits));
    }
  }
}

// changed.same_dynamics' promise: v[k] bitwise v[0] (shapes are checked).
void CheckSameAsFirst(const std::vector<Eigen::MatrixXd>& v, int k,
                      const char* member) {
  const Eigen::MatrixXd& a = v[k];
  const Eigen::MatrixXd& b = v[0];
  if (a.size() > 0 &&
      std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) != 0) {
    Fail(Name(member, k),
         "differs from stage 0's, but changed.same_dynamics says it does not");
  }
}

// Accumulates the KKT residuals of one bound pair on a value `v`.
void BoundResiduals(const Eigen::VectorXd& v, const Eigen::VectorXd& lb,
                    const Eigen::VectorXd& ub, const Eigen::VectorXd& lam_lb,
                    const Eigen::VectorXd& lam_ub, KktResiduals* res) {
  for (int i = 0; i < v.size(); ++i) {
    const double pairs[2][3] = {{lb(i), lam_lb(i), v(i) - lb(i)},
                                {ub(i), lam_ub(i), ub(i) - v(i)}};
    for (const auto& p : pairs) {
      const double bound = p[0], lam = p[1], slack = p[2];
      res->dual_sign = std::max(res->dual_sign, -lam);
      if (std::isinf(bound)) {
        res->complementarity = std::max(res->complementarity, std::abs(lam));
      } else {
        res->inequality = std::max(res->inequality, -slack);
        res->complementarity =
            std::max(res->complementarity, std::abs(lam * slack));
      }
    }
  }
}

// lam_ub - lam_lb with infinite bounds' multipliers dropped (they are
// reported through complementarity instead).
Eigen::VectorXd NetMultiplier(const Eigen::VectorXd& lb,
                              const Eigen::VectorXd& ub,
                              const Eigen::VectorXd& lam_lb,
                              const Eigen::VectorXd& lam_ub) {
  Eigen::VectorXd net(lb.size());
  for (int i = 0; i < lb.size(); ++i) {
    net(i) = (std::isinf(ub(i)) ? 0.0 : lam_ub(i)) -
             (std::isinf(lb(i)) ? 0.0 : lam_lb(i));
  }
  return net;
}

void CheckSolutionVector(const std::vector<Eigen::VectorXd>& v, int k, int size,
                         const char* member) {
  if (static_cast<int>(v.size()) <= k || v[k].size() != size) {
    std::string got = static_cast<int>(v.size()) <= k
                          ? "missing"
                          : "got " + std::to_string(v[k].size());
    throw std::invalid_argument(std::string("OcpQpSolution.") + member + "[" +
                                std::to_string(k) + "]: expected " +
                                std::to_string(size) + ", " + got);
  }
}

}  // namespace

void OcpQp::Resize(int N_in, int nx_in, int nu_in, int ng_in) {
  if (N_in < 1 || nx_in < 1 || nu_in < 0 || ng_in < 0) {
    throw std::invalid_argument(
        "OcpQp::Resize: expected N >= 1, nx >= 1, nu >= 0, ng >= 0, got N = " +
        std::to_string(N_in) + ", nx = " + std::to_string(nx_in) +
        ", nu = " + std::to_string(nu_in) + ", ng = " + std::to_string(ng_in));
  }
  N = N_in;
  nx = nx_in;
  nu = nu_in;
  ng = ng_in;
  const size_t n1 = N + 1;
  x0 = Eigen::VectorXd::Zero(nx);
  A.assign(N, Eigen::MatrixXd::Zero(nx, nx));
  B.assign(N, Eigen::MatrixXd::Zero(nx, nu));
  b.assign(N, Eigen::VectorXd::Zero(nx));
  Q.assign(n1, Eigen::MatrixXd::Zero(nx, nx));
  R.assign(n1, Eigen::MatrixXd::Zero(nu, nu));
  S.assign(n1, Eigen::MatrixXd::Zero(nu, nx));
  q.assign(n1, Eigen::VectorXd::Zero(nx));
  r.assign(n1, Eigen::VectorXd::Zero(nu));
  lbx.assign(n1, Eigen::VectorXd::Constant(nx, -kInf));
  ubx.assign(n1, Eigen::VectorXd::Constant(nx, kInf));
  lbu.assign(n1, Eigen::VectorXd::Constant(nu, -kInf));
  ubu.assign(n1, Eigen::VectorXd::Constant(nu, kInf));
  C.assign(n1, Eigen::MatrixXd::Zero(ng, nx));
  D.assign(n1, Eigen::MatrixXd::Zero(ng, nu));
  lg.assign(n1, Eigen::VectorXd::Constant(ng, -kInf));
  ug.assign(n1, Eigen::VectorXd::Constant(ng, kInf));
  soft.clear();
}

void OcpQp::Validate() const {
  if (N < 1 || nx < 1 || nu < 0 || ng < 0) {
    throw std::invalid_argument(
        "OcpQp: expected N >= 1, nx >= 1, nu >= 0, ng >= 0, got N = " +
        std::to_string(N) + ", nx = " + std::to_string(nx) +
        ", nu = " + std::to_string(nu) + ", ng = " + std::to_string(ng));
  }
  if (x0.size() != nx) {
    Fail("OcpQp.x0", "expected " + std::to_string(nx) + ", got " +
                         std::to_string(x0.size()));
  }
  if (!x0.allFinite()) Fail("OcpQp.x0", "has a non-finite entry");
  const size_t n = N, n1 = N + 1;
  CheckCount(A, n, "A");
  CheckCount(B, n, "B");
  CheckCount(b, n, "b");
  CheckCount(Q, n1, "Q");
  CheckCount(R, n1, "R");
  CheckCount(S, n1, "S");
  CheckCount(q, n1, "q");
  CheckCount(r, n1, "r");
  CheckCount(lbx, n1, "lbx");
  CheckCount(ubx, n1, "ubx");
  CheckCount(lbu, n1, "lbu");
  CheckCount(ubu, n1, "ubu");
  CheckCount(C, n1, "C");
  CheckCount(D, n1, "D");
  CheckCount(lg, n1, "lg");
  CheckCount(ug, n1, "ug");
  for (int k = 0; k <= N; ++k) {
    CheckMatrix(Q, k, nx, nx, "Q");
    CheckSymmetric(Q, k, "Q");
    CheckVector(q, k, nx, "q");
    CheckMatrix(C, k, ng, nx, "C");
    CheckBounds(lg, ug, k, ng, "lg", "ug");
    if (k >= 1) CheckBounds(lbx, ubx, k, nx, "lbx", "ubx");
    if (k < N) {
      CheckMatrix(A, k, nx, nx, "A");
      CheckMatrix(B, k, nx, nu, "B");
      CheckVector(b, k, nx, "b");
      CheckMatrix(R, k, nu, nu, "R");
      CheckSymmetric(R, k, "R");
      CheckMatrix(S, k, nu, nx, "S");
      CheckVector(r, k, nu, "r");
      CheckMatrix(D, k, ng, nu, "D");
      CheckBounds(lbu, ubu, k, nu, "lbu", "ubu");
    }
  }
  for (int k = 1; k < N && changed.same_dynamics; ++k) {
    CheckSameAsFirst(A, k, "A");
    CheckSameAsFirst(B, k, "B");
  }
  for (int j = 0; j < ns(); ++j) {
    const OcpQpSoftConstraint& c = soft[j];
    const std::string where = "OcpQp.soft[" + std::to_string(j) + "]";
    for (const std::vector<int>* rows : {&c.lower_rows, &c.upper_rows}) {
      for (int row : *rows) {
        if (row < 0 || row >= ng) {
          Fail(where, "row " + std::to_string(row) + " outside 0.." +
                          std::to_string(ng - 1));
        }
      }
    }
    if (!(c.Z >= 0.0) || !std::isfinite(c.Z)) {
      Fail(where + ".Z", "expected a finite weight >= 0, got " +
                             FormatNumber(c.Z, kMessageDigits));
    }
    if (!std::isfinite(c.z)) {
      Fail(where + ".z", "expected a finite weight, got " +
                             FormatNumber(c.z, kMessageDigits));
    }
  }
}

const char* QpStatusName(QpStatus s) {
  return EnumName(s,
                  {"solved", "max_iterations", "infeasible", "numerical_error"},
                  "unknown");
}

double OcpQpObjective(const OcpQp& qp, const std::vector<Eigen::VectorXd>& x,
                      const std::vector<Eigen::VectorXd>& u) {
  if (static_cast<int>(x.size()) != qp.N + 1 ||
      static_cast<int>(u.size()) < qp.N) {
    throw std::invalid_argument(
        "OcpQpObjective: expected " + std::to_string(qp.N + 1) +
        " states and " + std::to_string(qp.N) + " inputs, got " +
        std::to_string(x.size()) + " and " + std::to_string(u.size()));
  }
  double f = 0.0;
  for (int k = 0; k <= qp.N; ++k) {
    ORTHOLAB_CHECK(x[k].size() == qp.nx, "state size");
    f += 0.5 * x[k].dot(qp.Q[k] * x[k]) + qp.q[k].dot(x[k]);
    if (k < qp.N) {
      ORTHOLAB_CHECK(u[k].size() == qp.nu, "input size");
      f += u[k].dot(qp.S[k] * x[k]) + 0.5 * u[k].dot(qp.R[k] * u[k]) +
           qp.r[k].dot(u[k]);
    }
  }
  return f;
}

OcpQp PackSoftConstraints(const OcpQp& qp) {
  const int N = qp.N, nx = qp.nx, nu = qp.nu, ns = qp.ns(), n = nu + ns;
  OcpQp p = qp;
  p.soft.clear();
  p.nu = n;
  for (int k = 0; k <= N; ++k) {
    const bool stage = k < N;  // the slacks' entries; zeros / no bound at N
    Eigen::MatrixXd r = Eigen::MatrixXd::Zero(n, n);
    r.topLeftCorner(nu, nu) = qp.R[k];
    Eigen::MatrixXd s = Eigen::MatrixXd::Zero(n, nx);
    s.topRows(nu) = qp.S[k];
    Eigen::VectorXd r1 = Eigen::VectorXd::Zero(n);
    r1.head(nu) = qp.r[k];
    Eigen::VectorXd lb = Eigen::VectorXd::Constant(n, -kInf);
    Eigen::VectorXd ub = Eigen::VectorXd::Constant(n, kInf);
    lb.head(nu) = qp.lbu[k];
    ub.head(nu) = qp.ubu[k];
    Eigen::MatrixXd d = Eigen::MatrixXd::Zero(qp.ng, n);
    d.leftCols(nu) = qp.D[k];
    for (int j = 0; j < ns && stage; ++j) {
      const OcpQpSoftConstraint& c = qp.soft[j];
      r(nu + j, nu + j) = c.Z;
      r1(nu + j) = c.z;
      lb(nu + j) = 0.0;
      for (int row : c.lower_rows) d(row, nu + j) = 1.0;
      for (int row : c.upper_rows) d(row, nu + j) = -1.0;
    }
    p.R[k] = r;
    p.S[k] = s;
    p.r[k] = r1;
    p.lbu[k] = lb;
    p.ubu[k] = ub;
    p.D[k] = d;
    if (stage) {
      p.B[k] = Eigen::MatrixXd::Zero(nx, n);
      p.B[k].leftCols(nu) = qp.B[k];
    }
  }
  return p;
}

OcpQpSolution PackSolution(const OcpQp& qp, const OcpQpSolution& sol) {
  const int nu = qp.nu, ns = qp.ns();
  OcpQpSolution p = sol;
  if (ns == 0) return p;
  auto append = [&](std::vector<Eigen::VectorXd>* v,
                    const std::vector<Eigen::VectorXd>* tail) {
    for (size_t k = 0; k < v->size(); ++k) {
      Eigen::VectorXd e = Eigen::VectorXd::Zero(nu + ns);
      e.head(nu) = (*v)[k];
      if (tail != nullptr && k < tail->size()) e.tail(ns) = (*tail)[k];
      (*v)[k] = e;
    }
  };
  append(&p.u, &sol.s);
  append(&p.lam_lbu, &sol.lam_s);
  append(&p.lam_ubu, nullptr);
  p.s.clear();
  p.lam_s.clear();
  return p;
}

void SplitPackedSolution(const OcpQp& qp, OcpQpSolution* sol) {
  const int nu = qp.nu, ns = qp.ns();
  if (ns == 0) return;
  sol->s.resize(sol->u.size());
  sol->lam_s.resize(sol->lam_lbu.size());
  for (size_t k = 0; k < sol->u.size(); ++k) {
    sol->s[k] = sol->u[k].tail(ns);
    sol->u[k].conservativeResize(nu);
  }
  for (size_t k = 0; k < sol->lam_lbu.size(); ++k) {
    sol->lam_s[k] = sol->lam_lbu[k].tail(ns);
    sol->lam_lbu[k].conservativeResize(nu);
  }
  for (Eigen::VectorXd& e : sol->lam_ubu) e.conservativeResize(nu);
}

KktResiduals ComputeKktResiduals(const OcpQp& qp, const OcpQpSolution& sol) {
  if (qp.ns() > 0) {
    return ComputeKktResiduals(PackSoftConstraints(qp), PackSolution(qp, sol));
  }
  const int N = qp.N, nx = qp.nx, nu = qp.nu, ng = qp.ng;
  for (int k = 0; k <= N; ++k) {
    CheckSolutionVector(sol.x, k, nx, "x");
    if (k >= 1) {
      CheckSolutionVector(sol.lam_lbx, k, nx, "lam_lbx");
      CheckSolutionVector(sol.lam_ubx, k, nx, "lam_ubx");
    }
    CheckSolutionVector(sol.lam_lg, k, ng, "lam_lg");
    CheckSolutionVector(sol.lam_ug, k, ng, "lam_ug");
    if (k < N) {
      CheckSolutionVector(sol.u, k, nu, "u");
      CheckSolutionVector(sol.pi, k, nx, "pi");
      CheckSolutionVector(sol.lam_lbu, k, nu, "lam_lbu");
      CheckSolutionVector(sol.lam_ubu, k, nu, "lam_ubu");
    }
  }

  KktResiduals res;
  res.equality = (sol.x[0] - qp.x0).cwiseAbs().maxCoeff();
  for (int k = 0; k < N; ++k) {
    const Eigen::VectorXd defect =
        qp.A[k] * sol.x[k] + qp.B[k] * sol.u[k] + qp.b[k] - sol.x[k + 1];
    if (nx > 0) {
      res.equality = std::max(res.equality, defect.cwiseAbs().maxCoeff());
    }
  }

  for (int k = 0; k <= N; ++k) {
    const Eigen::VectorXd& x = sol.x[k];
    Eigen::VectorXd g = qp.C[k] * x;
    if (k < N) g += qp.D[k] * sol.u[k];
    BoundResiduals(g, qp.lg[k], qp.ug[k], sol.lam_lg[k], sol.lam_ug[k], &res);
    const Eigen::VectorXd net_g =
        NetMultiplier(qp.lg[k], qp.ug[k], sol.lam_lg[k], sol.lam_ug[k]);

    if (k < N) {
      const Eigen::VectorXd& u = sol.u[k];
      BoundResiduals(u, qp.lbu[k], qp.ubu[k], sol.lam_lbu[k], sol.lam_ubu[k],
                     &res);
      Eigen::VectorXd grad_u =
          qp.R[k] * u + qp.S[k] * x + qp.r[k] +
          qp.B[k].transpose() * sol.pi[k] +
          NetMultiplier(qp.lbu[k], qp.ubu[k], sol.lam_lbu[k], sol.lam_ubu[k]) +
          qp.D[k].transpose() * net_g;
      if (nu > 0) {
        res.stationarity =
            std::max(res.stationarity, grad_u.cwiseAbs().maxCoeff());
      }
    }
    if (k >= 1) {
      BoundResiduals(x, qp.lbx[k], qp.ubx[k], sol.lam_lbx[k], sol.lam_ubx[k],
                     &res);
      Eigen::VectorXd grad_x =
          qp.Q[k] * x + qp.q[k] - sol.pi[k - 1] +
          NetMultiplier(qp.lbx[k], qp.ubx[k], sol.lam_lbx[k], sol.lam_ubx[k]) +
          qp.C[k].transpose() * net_g;
      if (k < N) {
        grad_x +=
            qp.S[k].transpose() * sol.u[k] + qp.A[k].transpose() * sol.pi[k];
      }
      res.stationarity =
          std::max(res.stationarity, grad_x.cwiseAbs().maxCoeff());
    }
  }
  return res;
}

}  // namespace ortholab
