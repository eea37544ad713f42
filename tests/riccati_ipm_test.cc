// RiccatiIpmSolver against closed forms, a dense KKT reference, the
// infeasible / NaN contract, warm starts and a closed-loop sequence of
// MPC-shaped QPs (timings are printed, never asserted).
#include "controllers/qp/riccati_ipm.h"

#include <gtest/gtest.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "controllers/qp/mpc_shaped_qp.h"

// Counts the heap allocations of this test binary (operator new and
// Eigen both end in malloc) for the allocation test below; every other test
// only pays an atomic increment. glibc lets the executable interpose malloc.
namespace {
std::atomic<long> g_allocations{0};
}  // namespace
// Not under a sanitizer: its runtime owns malloc and calls it before this
// binary's statics exist.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define ORTHOLAB_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define ORTHOLAB_SANITIZED 1
#endif
#endif
#if defined(__GLIBC__) && !defined(ORTHOLAB_SANITIZED)
#define ORTHOLAB_COUNTS_MALLOC 1
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* malloc(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
#endif

namespace ortholab {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Dense reference: the states are condensed out (x = x_free + G u by
// forward simulation), leaving a dense QP in u with every inequality dropped
// except the sides in `active`, fixed at their bounds. The KKT matrix is
// equilibrated before a full-pivot LU so the 1e-2 .. 1e8 weights cost few
// digits. pi then follows from the x-stationarity recursion (OcpQp
// convention), which is exact only when no active row involves x.
struct DenseResult {
  std::vector<Eigen::VectorXd> x, u, pi;
};
struct ActiveRow {
  int stage;
  Eigen::VectorXd cx, cu;  // row over x_k, u_k
  double value;
};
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

// Two answers to the same QP agree: x and u to the given tolerances
// relative to b's largest entry (at least 1), the objective to 1e-12.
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

// A random unconstrained LQ problem (dense A, B, S: no structure to find).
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

// Relative KKT residuals: each divided by the size of the terms it sums.
struct Scale {
  double gradient, state;
};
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

TEST(RiccatiIpmTest, RejectsBadOptions) {
  QpSolverOptions o;
  o.max_iterations = 0;
  EXPECT_THROW(RiccatiIpmSolver{o}, std::invalid_argument);
  o = QpSolverOptions();
  o.tolerance = -1.0;
  EXPECT_THROW(RiccatiIpmSolver{o}, std::invalid_argument);
  EXPECT_EQ(RiccatiIpmSolver().name(), "riccati_ipm");
}

// Without inequalities one Newton step is exact: it must equal the dense
// KKT solve to rounding (1e-9 relative leaves ~1e5 for conditioning of
// these well-scaled random problems).
TEST(RiccatiIpmTest, UnconstrainedMatchesDenseKkt) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    const OcpQp qp = RandomLq(8, 4, 2, seed);
    qp.Validate();
    RiccatiIpmSolver solver;
    const OcpQpSolution sol = solver.Solve(qp);
    ASSERT_EQ(sol.status, QpStatus::kSolved) << QpStatusName(sol.status);
    ExpectSameSolution(sol, DenseSolve(qp, {}), 1e-9);
    EXPECT_NEAR(sol.objective, OcpQpObjective(qp, sol.x, sol.u), 1e-12);
  }
}

// The same with the MPC structure (eliminated v, substituted tau_prev) but
// no bounds: checks the Schur complement and substitution paths.
TEST(RiccatiIpmTest, UnconstrainedMpcStructureMatchesDenseKkt) {
  OcpQp qp = MakeMpcShapedQp(2, 10, 7);
  for (int k = 0; k <= qp.N; ++k) {
    qp.lbu[k].setConstant(-kInf);
    qp.ubu[k].setConstant(kInf);
    qp.lg[k].setConstant(-kInf);
    qp.ug[k].setConstant(kInf);
  }
  RiccatiIpmSolver solver;
  const OcpQpSolution sol = solver.Solve(qp);
  ASSERT_EQ(sol.status, QpStatus::kSolved) << QpStatusName(sol.status);
  EXPECT_EQ(solver.last_structure().eliminated_inputs, 4);
  EXPECT_EQ(solver.last_structure().substituted_states, 2);
  EXPECT_EQ(solver.last_structure().a_cols, 4);
  // Weights span 0.02 .. 1.8e8: the dense LU loses ~cond digits, so 1e-7.
  ExpectSameSolution(sol, DenseSolve(qp, {}), 1e-7);
}

// x' = x + u, x0 = 0, cost 1/2 (x1 - 3)^2 + 1/2 0.1 u^2, u <= 1: the bound
// is active, u = 1, x1 = 1, pi = dV/dx1 = -2, lam_ubu = -(R u + pi) = 1.9.
TEST(RiccatiIpmTest, BoxConstrainedScalarAnalytic) {
  OcpQp qp;
  qp.Resize(1, 1, 1, 0);
  qp.A[0](0, 0) = 1.0;
  qp.B[0](0, 0) = 1.0;
  qp.R[0](0, 0) = 0.1;
  qp.Q[1](0, 0) = 1.0;
  qp.q[1](0) = -3.0;
  qp.ubu[0](0) = 1.0;
  qp.lbu[0](0) = -5.0;
  qp.Validate();
  RiccatiIpmSolver solver;
  const OcpQpSolution sol = solver.Solve(qp);
  ASSERT_EQ(sol.status, QpStatus::kSolved);
  // Tolerance 1e-8 on the residuals: the answer is exact to ~1e-8.
  EXPECT_NEAR(sol.u[0](0), 1.0, 1e-7);
  EXPECT_NEAR(sol.x[1](0), 1.0, 1e-7);
  EXPECT_NEAR(sol.pi[0](0), -2.0, 1e-7);
  EXPECT_NEAR(sol.lam_ubu[0](0), 1.9, 1e-7);
  EXPECT_NEAR(sol.lam_lbu[0](0), 0.0, 1e-7);

  // A state bound instead: x1 >= 4 with u free pushes u to 4,
  // u stationarity gives pi = -R u = -0.4, x1 stationarity
  // lam_lbx = (x1 - 3) - pi = 1.4.
  qp.ubu[0](0) = kInf;
  qp.lbu[0](0) = -kInf;
  qp.lbx[1](0) = 4.0;
  const OcpQpSolution s2 = solver.Solve(qp);
  ASSERT_EQ(s2.status, QpStatus::kSolved);
  EXPECT_NEAR(s2.u[0](0), 4.0, 1e-7);
  EXPECT_NEAR(s2.pi[0](0), -0.4, 1e-7);
  EXPECT_NEAR(s2.lam_lbx[1](0), 1.4, 1e-7);
}

// The sides whose slack is (numerically) zero in `sol`.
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

TEST(RiccatiIpmTest, MpcShapedSolvesWithSmallKkt) {
  for (int m : {2, 7}) {
    for (uint64_t seed : {11u, 12u, 13u}) {
      const OcpQp qp = MakeMpcShapedQp(m, 50, seed);
      qp.Validate();
      RiccatiIpmSolver solver;
      const OcpQpSolution sol = solver.Solve(qp);
      ASSERT_EQ(sol.status, QpStatus::kSolved)
          << "m=" << m << " seed=" << seed << " " << QpStatusName(sol.status);
      ExpectKktSmall(qp, sol);
      std::cout << "m=" << m << " seed=" << seed
                << " iterations=" << sol.iterations << "\n";
    }
  }
}

// With the active set the IPM found fixed as equalities, the dense KKT
// solve must reproduce its answer; together with the sign of the
// multipliers (checked by ComputeKktResiduals) this certifies optimality
// independently of the Riccati code.
TEST(RiccatiIpmTest, MpcShapedMatchesDenseActiveSetSolve) {
  for (uint64_t seed : {21u, 22u}) {
    const OcpQp qp = MakeMpcShapedQp(2, 12, seed);
    RiccatiIpmSolver solver;
    const OcpQpSolution sol = solver.Solve(qp);
    ASSERT_EQ(sol.status, QpStatus::kSolved);
    const std::vector<ActiveRow> act = ActiveSet(qp, sol);
    EXPECT_GT(act.size(), 0u) << "the test problem should activate bounds";
    const DenseResult ref = DenseSolve(qp, act);
    // Relative to the largest entry; rank-deficient active sets are solved
    // in the least-squares sense so only x and u are compared.
    EXPECT_LE(MaxDiff(sol.x, ref.x), 1e-6 * std::max(1.0, MaxAbs(ref.x)));
    EXPECT_LE(MaxDiff(sol.u, ref.u), 1e-6 * std::max(1.0, MaxAbs(ref.u)));
  }
}

TEST(RiccatiIpmTest, InfeasibleBoundsReported) {
  RiccatiIpmSolver solver;
  // Unreachable terminal state: x' = x + u, |u| <= 1, x_N >= N + 10.
  OcpQp qp;
  qp.Resize(5, 1, 1, 0);
  for (int k = 0; k < 5; ++k) {
    qp.A[k](0, 0) = 1.0;
    qp.B[k](0, 0) = 1.0;
    qp.R[k](0, 0) = 1.0;
    qp.lbu[k](0) = -1.0;
    qp.ubu[k](0) = 1.0;
  }
  qp.Q[5](0, 0) = 1.0;
  qp.lbx[5](0) = 15.0;
  OcpQpSolution sol = solver.Solve(qp);
  EXPECT_EQ(sol.status, QpStatus::kInfeasible) << QpStatusName(sol.status);

  // Box against a general row: u in [0, 1] but 2 u >= 3.
  OcpQp g;
  g.Resize(2, 1, 1, 1);
  for (int k = 0; k < 2; ++k) {
    g.A[k](0, 0) = 1.0;
    g.B[k](0, 0) = 1.0;
    g.R[k](0, 0) = 1.0;
    g.lbu[k](0) = 0.0;
    g.ubu[k](0) = 1.0;
  }
  g.Q[2](0, 0) = 1.0;
  g.D[1](0, 0) = 2.0;
  g.lg[1](0) = 3.0;
  sol = solver.Solve(g);
  EXPECT_EQ(sol.status, QpStatus::kInfeasible) << QpStatusName(sol.status);

  // lb > ub (an unvalidated problem).
  OcpQp c = g;
  c.lg[1](0) = -kInf;
  c.lbu[0](0) = 2.0;
  sol = solver.Solve(c);
  EXPECT_EQ(sol.status, QpStatus::kInfeasible);

  // MPC-shaped: the end effector must jump far away within 2 ms.
  OcpQp mpc = MakeMpcShapedQp(2, 50, 5);
  for (int k = 2; k <= mpc.N; ++k) mpc.ug[k].tail(2).array() -= 2.0;
  sol = solver.Solve(mpc);
  EXPECT_EQ(sol.status, QpStatus::kInfeasible) << QpStatusName(sol.status);
  EXPECT_LE(sol.iterations, QpSolverOptions().max_iterations);
}

TEST(RiccatiIpmTest, NanInputIsNumericalError) {
  RiccatiIpmSolver solver;
  OcpQp qp = MakeMpcShapedQp(2, 10, 3);
  qp.Q[4](0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver.Solve(qp).status, QpStatus::kNumericalError);
  OcpQp q2 = MakeMpcShapedQp(2, 10, 3);
  q2.x0(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver.Solve(q2).status, QpStatus::kNumericalError);
  OcpQp q3 = MakeMpcShapedQp(2, 10, 3);
  q3.lbu[2](0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver.Solve(q3).status, QpStatus::kNumericalError);
  // The solver still works afterwards.
  EXPECT_EQ(solver.Solve(MakeMpcShapedQp(2, 10, 3)).status, QpStatus::kSolved);
}

double ThreadCpuUs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct LoopStats {
  std::vector<double> solve_us;
  std::vector<double> iterations;
  int solved = 0;
};

// Closed-loop MPC: solve, apply u_0 to the plant, move the reference by a
// stage, repeat. Cold and warm solvers run side by side on the same states.
LoopStats RunClosedLoop(int m, int steps, uint64_t seed, bool warm,
                        double* max_x_diff_vs_cold = nullptr,
                        double* max_obj_rel_diff = nullptr,
                        bool close_warm_start = true) {
  MpcShapedQpGenerator gen(m, 50, seed);
  QpSolverOptions o;
  o.warm_start = warm;
  o.close_warm_start = close_warm_start;
  RiccatiIpmSolver solver(o), cold([&] {
    QpSolverOptions c = o;
    c.warm_start = false;
    return c;
  }());
  LoopStats st;
  Eigen::VectorXd x = gen.initial_state();
  for (int s = 0; s < steps; ++s) {
    const OcpQp qp = gen.Make(s, x);
    // Thread CPU time: the test machine is shared, wall time is not ours.
    const double t0 = ThreadCpuUs();
    const OcpQpSolution sol = solver.Solve(qp);
    st.solve_us.push_back(ThreadCpuUs() - t0);
    st.iterations.push_back(sol.iterations);
    if (sol.status == QpStatus::kSolved) ++st.solved;
    if (max_x_diff_vs_cold != nullptr && s % 5 == 0) {
      const OcpQpSolution ref = cold.Solve(qp);
      *max_x_diff_vs_cold = std::max(
          *max_x_diff_vs_cold, (sol.u[0] - ref.u[0]).cwiseAbs().maxCoeff());
      *max_obj_rel_diff =
          std::max(*max_obj_rel_diff, std::abs(sol.objective - ref.objective) /
                                          std::abs(ref.objective));
    }
    x = gen.Step(x, sol.u[0]);
  }
  return st;
}

void Print(const char* label, int m, const LoopStats& st) {
  std::cout << label << " m=" << m << " solved " << st.solved << "/"
            << st.solve_us.size() << " median " << Median(st.solve_us)
            << " us, max "
            << *std::max_element(st.solve_us.begin(), st.solve_us.end())
            << " us, iterations median " << Median(st.iterations) << " max "
            << *std::max_element(st.iterations.begin(), st.iterations.end())
            << "\n";
}

TEST(RiccatiIpmTest, WarmStartOnShiftedProblemConverges) {
  for (int m : {2, 7}) {
    double du0 = 0.0, dobj = 0.0;
    const LoopStats warm = RunClosedLoop(m, 40, 31, true, &du0, &dobj);
    const LoopStats cold = RunClosedLoop(m, 40, 31, false);
    Print("warm", m, warm);
    Print("cold", m, cold);
    std::cout << "warm vs cold: max |du_0| " << du0 << " Nm, max objective "
              << "rel. diff " << dobj << "\n";
    EXPECT_EQ(warm.solved, 40);
    EXPECT_EQ(cold.solved, 40);
    // Both stop at the same optimum up to the tolerance: at mu = 1e-8
    // (objective scaled by 1/1.8e8) the barrier moves dtau_0, whose
    // curvature is ~5e-7 scaled, by up to ~1e-8 / 5e-7 = 0.02 Nm, and the
    // objective (~2e7) by ~n_bounds * mu / sigma ~ 1e-7 relative.
    EXPECT_LE(du0, 0.05);
    EXPECT_LE(dobj, 1e-6);
    double sw = 0, sc = 0;
    for (double v : warm.iterations) sw += v;
    for (double v : cold.iterations) sc += v;
    // Iteration counts are deterministic (not timings): warm start must not
    // cost iterations, else options.warm_start would be pointless.
    EXPECT_LE(sw, sc);
    RecordProperty("warm_mean_iterations_m" + std::to_string(m),
                   std::to_string(sw / 40));
    RecordProperty("cold_mean_iterations_m" + std::to_string(m),
                   std::to_string(sc / 40));
  }
}

// The close warm start (small multipliers kept, slack floors capped by
// complementarity, fallback to conservative floors when it stalls) against
// conservative floors only, on the generator's closed loop, whose QPs move
// more per step than the MPC's (the close start pays off on the MPC's own
// loops: mpc_test). Here it must reach the same optimum and its fallback
// must bound what a stalled close start costs: measured 1.09x the
// conservative iterations at m = 7 (0.70x at m = 2); without the fallback
// 1.49x. Iteration counts are deterministic.
TEST(RiccatiIpmTest, CloseWarmStartFallbackBoundsItsCost) {
  for (int m : {2, 7}) {
    double du_close = 0, dobj_close = 0, du_cons = 0, dobj_cons = 0;
    const LoopStats close =
        RunClosedLoop(m, 100, 41, true, &du_close, &dobj_close, true);
    const LoopStats cons =
        RunClosedLoop(m, 100, 41, true, &du_cons, &dobj_cons, false);
    Print("close", m, close);
    Print("conservative", m, cons);
    std::cout << "vs cold: close |du_0| " << du_close << " obj " << dobj_close
              << ", conservative |du_0| " << du_cons << " obj " << dobj_cons
              << "\n";
    EXPECT_EQ(close.solved, 100);
    EXPECT_EQ(cons.solved, 100);
    // The first input against cold solves of the same QPs, as in the test
    // above. (Not the objective's relative difference: along this loop one
    // QP's objective is small enough that both warm starts differ from its
    // cold solve by ~4e-5 relative, within the tolerance's duality gap.)
    EXPECT_LE(du_close, 0.05);
    double s_close = 0, s_cons = 0;
    for (double v : close.iterations) s_close += v;
    for (double v : cons.iterations) s_cons += v;
    EXPECT_LE(s_close, 1.2 * s_cons) << "m=" << m;
    RecordProperty("close_mean_iterations_m" + std::to_string(m),
                   std::to_string(s_close / 100));
    RecordProperty("conservative_mean_iterations_m" + std::to_string(m),
                   std::to_string(s_cons / 100));
  }
}

TEST(RiccatiIpmTest, ClosedLoopSequenceAllSolved) {
  for (int m : {2, 7}) {
    const LoopStats st = RunClosedLoop(m, 200, 41, true, nullptr);
    Print("closed-loop", m, st);
    EXPECT_EQ(st.solved, 200);
    RecordProperty("median_solve_us_m" + std::to_string(m),
                   std::to_string(Median(st.solve_us)));
  }
}

// The fixed-size kernels (2- and 7-joint MPC shapes) against the
// dynamic-size ones on the same QPs: the same algorithm with products
// summed in another order, so the answers agree to rounding, and each path
// is deterministic (the same QP twice gives bit-identical output).
TEST(RiccatiIpmTest, FixedKernelsMatchDynamicKernels) {
  for (int m : {2, 7}) {
    for (uint64_t seed : {51u, 52u}) {
      const OcpQp qp = MakeMpcShapedQp(m, 50, seed);
      RiccatiIpmSolver fixed, dynamic;
      dynamic.set_fixed_kernels(false);
      const OcpQpSolution a = fixed.Solve(qp);
      const OcpQpSolution b = dynamic.Solve(qp);
      EXPECT_EQ(fixed.last_structure().fixed_kernel_nx, 3 * m);
      EXPECT_EQ(dynamic.last_structure().fixed_kernel_nx, 0);
      // The 7-joint kernel skips B's identity rows (tau_prev' = a).
      EXPECT_EQ(fixed.last_structure().identity_b_rows, m == 7 ? 7 : 0);
      EXPECT_EQ(dynamic.last_structure().identity_b_rows, 0);
      ASSERT_EQ(a.status, QpStatus::kSolved);
      ASSERT_EQ(b.status, QpStatus::kSolved);
      EXPECT_EQ(a.iterations, b.iterations) << "m=" << m << " seed=" << seed;
      const double ps = std::max(1.0, MaxAbs(b.pi));
      ExpectSameAnswer(a, b, 1e-9, 1e-9, "m=" + std::to_string(m));
      EXPECT_LE(MaxDiff(a.pi, b.pi), 1e-7 * ps) << "m=" << m;
      RiccatiIpmSolver again;
      const OcpQpSolution c = again.Solve(qp);
      for (int k = 0; k <= qp.N; ++k) {
        EXPECT_TRUE(c.x[k] == a.x[k]) << "not deterministic, k=" << k;
      }
      EXPECT_EQ(c.objective, a.objective);
    }
  }
}

// B's torque-history rows no longer the identity (an extra coupling of
// tau_prev_1 into tau_prev_0, the same in A's substituted column so the
// substitution still holds): the 7-joint fixed kernel must fall back to the
// full B'P and still agree with the dynamic kernels.
TEST(RiccatiIpmTest, FixedKernelWithoutIdentityRowsMatchesDynamic) {
  const int m = 7;
  OcpQp qp = MakeMpcShapedQp(m, 50, 71u);
  for (int k = 0; k < qp.N; ++k) {
    qp.B[k](2 * m, 1) = 0.5;          // row tau_prev_0, column dtau_1
    qp.A[k](2 * m, 2 * m + 1) = 0.5;  // row tau_prev_0, column tau_prev_1
  }
  qp.Validate();
  RiccatiIpmSolver fixed, dynamic;
  dynamic.set_fixed_kernels(false);
  const OcpQpSolution a = fixed.Solve(qp);
  const OcpQpSolution b = dynamic.Solve(qp);
  EXPECT_EQ(fixed.last_structure().fixed_kernel_nx, 3 * m);
  EXPECT_EQ(fixed.last_structure().substituted_states, m);
  EXPECT_EQ(fixed.last_structure().identity_b_rows, 0);
  ASSERT_EQ(a.status, QpStatus::kSolved) << QpStatusName(a.status);
  ASSERT_EQ(b.status, QpStatus::kSolved) << QpStatusName(b.status);
  ExpectKktSmall(qp, a);
  ExpectSameAnswer(a, b, 1e-9, 1e-9, "m=" + std::to_string(m));
}

// Residuals scaled by (1 - alpha) after each step against residuals
// recomputed from the iterate every iteration: the same iterates up to
// rounding, so the same iteration counts and answers, cold and warm. The
// rounding differs more than between the kernels (the scaled residuals are
// the Newton systems' right-hand sides) and these QPs leave u ill-determined
// at the 1e-8 tolerance (both paths are ~1 away from a 1e-11 solution, by
// the same amount to six digits), hence u to 1e-7 relative here.
TEST(RiccatiIpmTest, ScaledResidualsMatchRecomputedResiduals) {
  for (int m : {2, 7}) {
    for (uint64_t seed : {81u, 82u}) {
      const OcpQp qp = MakeMpcShapedQp(m, 50, seed);
      RiccatiIpmSolver scaled, exact;
      exact.set_exact_residuals(true);
      for (int pass = 0; pass < 2; ++pass) {  // cold, then warm-started
        const OcpQpSolution a = scaled.Solve(qp);
        const OcpQpSolution b = exact.Solve(qp);
        ASSERT_EQ(a.status, QpStatus::kSolved) << "m=" << m;
        ASSERT_EQ(b.status, QpStatus::kSolved) << "m=" << m;
        EXPECT_EQ(scaled.last_structure().warm_started, pass == 1);
        EXPECT_EQ(a.iterations, b.iterations)
            << "m=" << m << " seed=" << seed << " pass=" << pass;
        ExpectKktSmall(qp, a);
        ExpectKktSmall(qp, b);
        ExpectSameAnswer(a, b, 1e-8, 1e-7, "m=" + std::to_string(m));
      }
    }
  }
}

// Stage-invariant A, B and costs share one reduced copy; a QP where one
// stage differs must not reuse the others' copy.
TEST(RiccatiIpmTest, StageThatDiffersIsNotShared) {
  for (int m : {2, 7}) {
    OcpQp qp = MakeMpcShapedQp(m, 20, 61u);
    qp.A[7].topLeftCorner(2 * m, 2 * m) *= 1.01;
    qp.B[12].topRows(2 * m) *= 0.99;
    qp.Q[3].diagonal().head(m) *= 2.0;
    RiccatiIpmSolver solver;
    const OcpQpSolution sol = solver.Solve(qp);
    ASSERT_EQ(sol.status, QpStatus::kSolved) << "m=" << m;
    ExpectKktSmall(qp, sol);
    RiccatiIpmSolver dynamic;
    dynamic.set_fixed_kernels(false);
    const OcpQpSolution ref = dynamic.Solve(qp);
    ASSERT_EQ(ref.status, QpStatus::kSolved);
    EXPECT_LE(MaxDiff(sol.u, ref.u), 1e-9 * std::max(1.0, MaxAbs(ref.u)));
  }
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

// Work buffers and detected structure kept from the previous solve (same
// row count, stages shared with the one before) must give exactly what a
// fresh solver gives, both when the structure is unchanged and when it
// changes between solves (rows dropped, an eliminated input coupled into
// the dynamics at one stage, a stage that no longer equals its neighbour).
TEST(RiccatiIpmTest, ReusedStateMatchesFreshSolverAcrossStructureChanges) {
  QpSolverOptions cold;
  cold.warm_start = false;
  for (int m : {2, 7}) {
    const OcpQp base = MakeMpcShapedQp(m, 50, 91u);
    std::vector<OcpQp> qps;
    qps.push_back(base);
    OcpQp fewer_rows = base;  // fewer rows: the row count changes
    for (int k = 5; k < 15; ++k) {
      fewer_rows.lbx[k].setConstant(-kInf);
      fewer_rows.ubx[k].setConstant(kInf);
    }
    qps.push_back(fewer_rows);
    OcpQp one_side = base;  // same row count, one side of some rows gone
    for (int k = 20; k < 30; ++k) one_side.ubu[k].setConstant(kInf);
    qps.push_back(one_side);
    // An input with a zero B column (eliminated) entering one stage's B.
    OcpQp coupled = base;
    int zero_col = -1;
    for (int i = 0; i < base.nu && zero_col < 0; ++i) {
      if (base.B[0].col(i).isZero(0.0)) zero_col = i;
    }
    ASSERT_GE(zero_col, 0) << "m=" << m;  // the MPC shape has one
    coupled.B[17](0, zero_col) = 1e-3;
    qps.push_back(coupled);
    OcpQp stage_differs = base;
    stage_differs.A[33].topLeftCorner(2 * m, 2 * m) *= 1.01;
    qps.push_back(stage_differs);
    qps.push_back(base);  // back to the first structure

    RiccatiIpmSolver reused(cold);
    std::vector<int> eliminated;
    for (size_t q = 0; q < qps.size(); ++q) {
      for (int pass = 0; pass < 2; ++pass) {  // changed, then unchanged
        const OcpQpSolution a = reused.Solve(qps[q]);
        eliminated.push_back(reused.last_structure().eliminated_inputs);
        RiccatiIpmSolver fresh(cold);
        const OcpQpSolution b = fresh.Solve(qps[q]);
        ASSERT_EQ(a.status, QpStatus::kSolved) << "m=" << m << " qp=" << q;
        EXPECT_EQ(reused.last_structure().eliminated_inputs,
                  fresh.last_structure().eliminated_inputs);
        EXPECT_EQ(reused.last_structure().substituted_states,
                  fresh.last_structure().substituted_states);
        EXPECT_EQ(reused.last_structure().fixed_kernel_nx,
                  fresh.last_structure().fixed_kernel_nx);
        ExpectBitIdentical(a, b,
                           "m=" + std::to_string(m) +
                               " qp=" + std::to_string(q) +
                               " pass=" + std::to_string(pass));
        ExpectKktSmall(qps[q], a);
      }
    }
    // The coupled input is no longer eliminated: the change was detected.
    EXPECT_LT(eliminated[6], eliminated[0]) << "m=" << m;
    EXPECT_EQ(eliminated.back(), eliminated[0]);
  }
}

// A warm solve of a QP with the structure of the previous one allocates
// only the returned solution: no more than copying that solution does;
// into an existing solution, nothing.
TEST(RiccatiIpmTest, WarmSolveAllocatesOnlyTheSolution) {
#ifndef ORTHOLAB_COUNTS_MALLOC
  GTEST_SKIP() << "malloc is counted on glibc only, without a sanitizer";
#endif
  for (int m : {2, 7}) {
    const OcpQp qp = MakeMpcShapedQp(m, 50, 101u);
    RiccatiIpmSolver solver;
    ASSERT_EQ(solver.Solve(qp).status, QpStatus::kSolved);
    ASSERT_EQ(solver.Solve(qp).status, QpStatus::kSolved);
    const long before = g_allocations.load();
    const OcpQpSolution sol = solver.Solve(qp);
    const long solve_allocations = g_allocations.load() - before;
    ASSERT_EQ(sol.status, QpStatus::kSolved);
    EXPECT_TRUE(solver.last_structure().warm_started);
    const long before_copy = g_allocations.load();
    const OcpQpSolution copy = sol;
    const long copy_allocations = g_allocations.load() - before_copy;
    std::cout << "m=" << m << ": solve " << solve_allocations
              << " allocations, copy of the solution " << copy_allocations
              << "\n";
    EXPECT_LE(solve_allocations, copy_allocations) << "m=" << m;
    EXPECT_EQ(copy.iterations, sol.iterations);
    // Into a solution of the same shape (as the MPC solves): nothing, and
    // the same answer as Solve from the same history (a twin solver).
    RiccatiIpmSolver twin;
    for (int i = 0; i < 3; ++i) twin.Solve(qp);
    OcpQpSolution into = sol;
    const long before_into = g_allocations.load();
    solver.SolveInto(qp, &into);
    const long into_allocations = g_allocations.load() - before_into;
    ASSERT_EQ(into.status, QpStatus::kSolved);
    EXPECT_EQ(into_allocations, 0) << "m=" << m;
    const OcpQpSolution ref = twin.Solve(qp);
    EXPECT_EQ(into.objective, ref.objective) << "m=" << m;
    EXPECT_EQ(MaxDiff(into.u, ref.u), 0.0) << "m=" << m;
  }
}

}  // namespace
}  // namespace ortholab

namespace ortholab {
namespace {

// A soft constraint's slack carries a penalty far above the tracking
// weights (the MPC's L2 weight is 1e12 against 1e8); an unused slack of
// that weight must not change how well the rest of the QP is solved.
TEST(RiccatiIpmTest, HeavySlackPenaltyKeepsTheTrackingAccuracy) {
  for (int m : {2, 7}) {
    const OcpQp qp = MakeMpcShapedQp(m, 50, 11u);
    OcpQp soft = qp;
    soft.nu = qp.nu + 1;
    for (int k = 0; k <= qp.N; ++k) {
      soft.R[k] = Eigen::MatrixXd::Zero(soft.nu, soft.nu);
      soft.R[k].topLeftCorner(qp.nu, qp.nu) = qp.R[k];
      soft.R[k](qp.nu, qp.nu) = 1e12;
      soft.S[k] = Eigen::MatrixXd::Zero(soft.nu, qp.nx);
      soft.S[k].topRows(qp.nu) = qp.S[k];
      soft.r[k] = Eigen::VectorXd::Zero(soft.nu);
      soft.r[k].head(qp.nu) = qp.r[k];
      soft.r[k](qp.nu) = 1e9;  // exact L1 penalty on a slack >= 0
      soft.lbu[k] = Eigen::VectorXd::Zero(soft.nu);
      soft.ubu[k] = Eigen::VectorXd::Constant(
          soft.nu, std::numeric_limits<double>::infinity());
      soft.lbu[k].head(qp.nu) = qp.lbu[k];
      soft.ubu[k].head(qp.nu) = qp.ubu[k];
      if (qp.ng > 0) {
        soft.D[k] = Eigen::MatrixXd::Zero(qp.ng, soft.nu);
        soft.D[k].leftCols(qp.nu) = qp.D[k];
      }
      if (k < qp.N) {
        soft.B[k] = Eigen::MatrixXd::Zero(qp.nx, soft.nu);
        soft.B[k].leftCols(qp.nu) = qp.B[k];
      }
    }
    soft.Validate();
    RiccatiIpmSolver plain_solver, soft_solver;
    const OcpQpSolution plain = plain_solver.Solve(qp);
    const OcpQpSolution with_slack = soft_solver.Solve(soft);
    ASSERT_EQ(plain.status, QpStatus::kSolved);
    ASSERT_EQ(with_slack.status, QpStatus::kSolved);
    double slack = 0.0;
    for (int k = 0; k < qp.N; ++k) {
      slack = std::max(slack, with_slack.u[k](qp.nu));
    }
    // The slack stays at zero and the optimum is the same. (x and u are
    // compared through the objective: with torque weights 0.02 against state
    // weights 1e8 the cost is nearly flat along some directions, so two
    // correct solves differ there.) Measured: 1.4e-9 and 9.8e-9 relative;
    // with the objective scaled by the slack's weight instead, 5.6e-4 and
    // 1.2e-4 with slacks of order 1e-3.
    EXPECT_LT(slack, 1e-6) << "m=" << m;
    EXPECT_LT(std::fabs(with_slack.objective - plain.objective),
              1e-7 * std::max(1.0, std::fabs(plain.objective)))
        << "m=" << m;
  }
}

}  // namespace
}  // namespace ortholab
