#include "qp/alglib_qp.h"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <vector>

#include "core/error.h"
#include "core/text.h"
#include "qp/alglib_backend.h"

namespace ortholab {
namespace {

// Where each stage's variables sit in z = [u_0, x_1, u_1, ..., u_{N-1}, x_N].
struct Layout {
  int nx, nu;
  int U(int k) const { return k * (nx + nu); }       // k = 0..N-1
  int X(int k) const { return k * (nx + nu) - nx; }  // k = 1..N
};

// A sparse matrix as (row, col, value) triplets, in insertion order.
struct Triplets {
  std::vector<int> row, col;
  std::vector<double> val;
  void Add(int r, int c, double v) {
    row.push_back(r);
    col.push_back(c);
    val.push_back(v);
  }
  OrtholabAlglibSparse View() const {
    return {static_cast<int>(val.size()), row.data(), col.data(), val.data()};
  }
};

// One general row of the flattened problem: lo <= a' z <= hi, from row i of
// stage k of the OcpQp.
struct GeneralRow {
  int k, i;
};

// ALGLIB's termination codes (minqpreport in optimization.h).
QpStatus MapTermination(int code) {
  if (code >= 1 && code <= 4) return QpStatus::kSolved;
  if (code == 5) return QpStatus::kMaxIterations;
  // -3: inconsistent constraints; -2: the IPM cannot find a primal/dual
  // feasible point (infeasible or unbounded; unbounded needs a
  // non-convex or rank-deficient cost, which an MPC cost is not).
  if (code == -3 || code == -2) return QpStatus::kInfeasible;
  // 7 (tolerance tighter than the attainable accuracy) is decided by the
  // caller from the residuals; -4 unbounded, -5 wrong solver, -9 bad
  // scale: none is a solved problem.
  return QpStatus::kNumericalError;
}

// ALGLIB's code 7 ("stopping conditions too stringent, X is the best point
// found") comes back on badly scaled problems whose answer is nevertheless
// accurate to rounding. Accept it when the unscaled KKT residuals, relative
// to the size of the cost gradient and of the variables, are within
// 100 x tolerance: ALGLIB tests its own scaled residuals, which differ from
// these by the variable scales, so an exact match is not expected.
bool AcceptableAtStall(const OcpQp& qp, const OcpQpSolution& sol,
                       double tolerance) {
  double grad = 1.0, size = 1.0;
  for (int k = 0; k <= qp.N; ++k) {
    size = std::max(size, sol.x[k].cwiseAbs().maxCoeff());
    grad = std::max({grad, (qp.Q[k] * sol.x[k]).cwiseAbs().maxCoeff(),
                     qp.q[k].cwiseAbs().maxCoeff()});
    if (k < qp.N && qp.nu > 0) {
      size = std::max(size, sol.u[k].cwiseAbs().maxCoeff());
      grad = std::max({grad, (qp.R[k] * sol.u[k]).cwiseAbs().maxCoeff(),
                       qp.r[k].cwiseAbs().maxCoeff()});
    }
  }
  const KktResiduals r = ComputeKktResiduals(qp, sol);
  const double tol = 100.0 * tolerance;
  return r.stationarity <= tol * grad && r.equality <= tol * size &&
         r.inequality <= tol * size && r.complementarity <= tol * grad * size;
}

}  // namespace

struct AlglibBackend {
  void* lib = nullptr;
  OrtholabAlglibSolve solve = nullptr;
  ~AlglibBackend() {
    if (lib) dlclose(lib);
  }
};

std::vector<std::string> ModulePathsBesideThisBinary(
    const std::string& file_name) {
  // Beside the binary holding this code, then the loader's search path.
  std::vector<std::string> paths;
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&ModulePathsBesideThisBinary), &info) !=
          0 &&
      info.dli_fname != nullptr) {
    // Canonical: an executable started as /proc/self/exe (bench's
    // children) is named so by dladdr.
    std::error_code ec;
    std::filesystem::path file = std::filesystem::canonical(info.dli_fname, ec);
    if (ec) file = info.dli_fname;
    const std::filesystem::path dir = file.parent_path();
    // The Python package's extension: BUILD/python/ortholab in a build
    // tree, P/LIBDIR/python3/dist-packages/ortholab installed.
    for (const std::filesystem::path& d :
         {dir, dir / "..", dir / ".." / ORTHOLAB_INSTALL_LIBDIR,
          dir / ".." / "..", dir / ".." / ".." / ".."})
      paths.push_back((d / file_name).lexically_normal().string());
  }
  paths.push_back(file_name);
  return paths;
}

std::vector<std::string> AlglibModulePaths() {
  return ModulePathsBesideThisBinary(ORTHOLAB_ALGLIB_MODULE);
}

std::shared_ptr<const AlglibBackend> LoadAlglibBackend(
    const std::vector<std::string>& paths) {
  std::string why;
  for (const std::string& path : paths) {
    auto b = std::make_shared<AlglibBackend>();
    b->lib = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (b->lib == nullptr) {
      const char* e = dlerror();
      why += (why.empty() ? "" : "; ") +
             (e ? std::string(e) : path + ": not found");
      continue;
    }
    b->solve = reinterpret_cast<OrtholabAlglibSolve>(
        dlsym(b->lib, ORTHOLAB_ALGLIB_ENTRY));
    if (b->solve != nullptr) return b;
    why += (why.empty() ? "" : "; ") + path +
           " has no " ORTHOLAB_ALGLIB_ENTRY " (a module of another ortholab)";
  }
  throw InputError("", "qp_solver",
                   "the \"alglib\" QP solver is a reference backend loaded "
                   "on demand, and no " ORTHOLAB_ALGLIB_MODULE
                   " could be loaded (" +
                       why +
                       "): build ortholab with libalglib-dev installed "
                       "(target ortholab_alglib), or use \"riccati\"");
}

std::string AlglibModuleFile() {
  const std::shared_ptr<const AlglibBackend> b =
      LoadAlglibBackend(AlglibModulePaths());
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(b->solve), &info) == 0 ||
      info.dli_fname == nullptr)
    throw InputError("", "qp_solver",
                     "the loaded " ORTHOLAB_ALGLIB_MODULE
                     " does not say which file it is (dladdr)");
  return info.dli_fname;
}

const char* AlglibQpAlgorithmName(AlglibQpAlgorithm a) {
  return EnumName(a, {"sparse_ipm", "dense_ipm"}, "unknown");
}

AlglibQpSolver::AlglibQpSolver(const QpSolverOptions& options,
                               AlglibQpAlgorithm algorithm)
    : options_(options), algorithm_(algorithm) {
  if (!(options.tolerance > 0.0) || !std::isfinite(options.tolerance)) {
    throw std::invalid_argument(
        "AlglibQpSolver: tolerance: expected a finite value > 0, got " +
        std::to_string(options.tolerance));
  }
  backend_ = LoadAlglibBackend(AlglibModulePaths());
}

OcpQpSolution AlglibQpSolver::Solve(const OcpQp& qp) {
  if (qp.ns() > 0) {  // ALGLIB sees the slacks as inputs
    OcpQpSolution sol = Solve(PackSoftConstraints(qp));
    SplitPackedSolution(qp, &sol);
    return sol;
  }
  const int N = qp.N, nx = qp.nx, nu = qp.nu, ng = qp.ng;
  const Layout at{nx, nu};
  const int n = N * (nx + nu);

  OcpQpSolution sol;
  sol.x.assign(N + 1, Eigen::VectorXd::Zero(nx));
  sol.x[0] = qp.x0;
  sol.u.assign(N, Eigen::VectorXd::Zero(nu));
  sol.pi.assign(N, Eigen::VectorXd::Zero(nx));
  sol.lam_lbx.assign(N + 1, Eigen::VectorXd::Zero(nx));
  sol.lam_ubx = sol.lam_lbx;
  sol.lam_lbu.assign(N, Eigen::VectorXd::Zero(nu));
  sol.lam_ubu = sol.lam_lbu;
  sol.lam_lg.assign(N + 1, Eigen::VectorXd::Zero(ng));
  sol.lam_ug = sol.lam_lg;

  // General rows that involve z. A row of stage 0 with D_0(i, :) = 0 is the
  // constant C_0 x_0: decided here rather than passed as an all-zero row.
  std::vector<GeneralRow> rows;
  for (int k = 0; k <= N; ++k) {
    for (int i = 0; i < ng; ++i) {
      if (std::isinf(qp.lg[k](i)) && std::isinf(qp.ug[k](i))) continue;
      if (k == 0 && (nu == 0 || qp.D[0].row(i).cwiseAbs().maxCoeff() == 0.0)) {
        const double g = qp.C[0].row(i).dot(qp.x0);
        if (g < qp.lg[0](i) || g > qp.ug[0](i)) {
          sol.status = QpStatus::kInfeasible;
          sol.objective = OcpQpObjective(qp, sol.x, sol.u);
          return sol;
        }
        continue;
      }
      rows.push_back({k, i});
    }
  }
  const int m_dyn = N * nx;
  const int m = m_dyn + static_cast<int>(rows.size());

  // Quadratic term, upper triangle only: x_k precedes u_k in z, so the
  // cross term u_k' S_k x_k goes in as S_k' at (x_k, u_k).
  Triplets H;
  auto set_upper = [&H](int row0, int col0, const Eigen::MatrixXd& blk,
                        bool diagonal_block) {
    for (int i = 0; i < blk.rows(); ++i) {
      for (int j = diagonal_block ? i : 0; j < blk.cols(); ++j) {
        if (blk(i, j) != 0.0) H.Add(row0 + i, col0 + j, blk(i, j));
      }
    }
  };
  Eigen::VectorXd c = Eigen::VectorXd::Zero(n);
  for (int k = 0; k <= N; ++k) {
    if (k < N) {
      set_upper(at.U(k), at.U(k), qp.R[k], true);
      c.segment(at.U(k), nu) = qp.r[k];
      if (k == 0) {
        c.segment(at.U(0), nu) += qp.S[0] * qp.x0;
      } else {
        set_upper(at.X(k), at.U(k), qp.S[k].transpose(), false);
      }
    }
    if (k >= 1) {
      set_upper(at.X(k), at.X(k), qp.Q[k], true);
      c.segment(at.X(k), nx) = qp.q[k];
    }
  }

  // Box bounds.
  std::vector<double> bndl(n), bndu(n);
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < nu; ++i) {
      bndl[at.U(k) + i] = qp.lbu[k](i);
      bndu[at.U(k) + i] = qp.ubu[k](i);
    }
    for (int i = 0; i < nx; ++i) {
      bndl[at.X(k + 1) + i] = qp.lbx[k + 1](i);
      bndu[at.X(k + 1) + i] = qp.ubx[k + 1](i);
    }
  }

  // Linear rows: dynamics A_k x_k + B_k u_k - x_{k+1} = -b_k (- A_0 x_0)
  // as equalities, so ALGLIB's multiplier of row (k, i) is pi_k(i) in the
  // convention of ocp_qp.cc; then the general rows.
  Triplets A;
  std::vector<double> al(std::max(m, 1)), au(std::max(m, 1));
  for (int k = 0; k < N; ++k) {
    const Eigen::VectorXd rhs =
        k == 0 ? Eigen::VectorXd(-qp.b[0] - qp.A[0] * qp.x0)
               : Eigen::VectorXd(-qp.b[k]);
    for (int i = 0; i < nx; ++i) {
      const int row = k * nx + i;
      if (k >= 1) {
        for (int j = 0; j < nx; ++j) {
          if (qp.A[k](i, j) != 0.0) A.Add(row, at.X(k) + j, qp.A[k](i, j));
        }
      }
      for (int j = 0; j < nu; ++j) {
        if (qp.B[k](i, j) != 0.0) A.Add(row, at.U(k) + j, qp.B[k](i, j));
      }
      A.Add(row, at.X(k + 1) + i, -1.0);
      al[row] = rhs(i);
      au[row] = rhs(i);
    }
  }
  for (size_t r = 0; r < rows.size(); ++r) {
    const int k = rows[r].k, i = rows[r].i, row = m_dyn + static_cast<int>(r);
    double shift = 0.0;  // constant part C_0 x_0 of a stage-0 row
    if (k == 0) {
      shift = qp.C[0].row(i).dot(qp.x0);
    } else {
      for (int j = 0; j < nx; ++j) {
        if (qp.C[k](i, j) != 0.0) A.Add(row, at.X(k) + j, qp.C[k](i, j));
      }
    }
    if (k < N) {
      for (int j = 0; j < nu; ++j) {
        if (qp.D[k](i, j) != 0.0) A.Add(row, at.U(k) + j, qp.D[k](i, j));
      }
    }
    al[row] = qp.lg[k](i) - shift;  // -inf stays -inf
    au[row] = qp.ug[k](i) - shift;
  }

  const int dense = algorithm_ == AlglibQpAlgorithm::kDenseIpm ? 1 : 0;
  const OrtholabAlglibProblem problem{
      n,        m,         H.View(),  c.data(), bndl.data(),       bndu.data(),
      A.View(), al.data(), au.data(), dense,    options_.tolerance};
  std::vector<double> z(n), lagbc(n), laglc(std::max(m, 1));
  OrtholabAlglibResult result{z.data(), lagbc.data(), laglc.data(), 0, 0, 0};
  const int failed = backend_->solve(&problem, &result);
  ORTHOLAB_CHECK(failed != 2,
                 "the ALGLIB backend failed (wrong sizes or out "
                 "of memory)");
  if (failed == 1) {
    // Cholesky failure on a non-convex cost and similar: a solver status,
    // never an exception (QpSolver contract).
    sol.status = QpStatus::kNumericalError;
    sol.objective = OcpQpObjective(qp, sol.x, sol.u);
    return sol;
  }
  const int code = result.termination;
  sol.status = MapTermination(code);
  sol.iterations = result.iterations;
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < nu; ++i) sol.u[k](i) = z[at.U(k) + i];
    for (int i = 0; i < nx; ++i) sol.x[k + 1](i) = z[at.X(k + 1) + i];
  }

  // ALGLIB: c + H z + lagbc + A' laglc = 0, lag > 0 at an upper bound and
  // < 0 at a lower one; split into the >= 0 lower/upper pairs.
  if (result.have_lag) {
    for (int k = 0; k < N; ++k) {
      for (int i = 0; i < nu; ++i) {
        const double l = lagbc[at.U(k) + i];
        sol.lam_ubu[k](i) = std::max(l, 0.0);
        sol.lam_lbu[k](i) = std::max(-l, 0.0);
      }
      for (int i = 0; i < nx; ++i) {
        const double l = lagbc[at.X(k + 1) + i];
        sol.lam_ubx[k + 1](i) = std::max(l, 0.0);
        sol.lam_lbx[k + 1](i) = std::max(-l, 0.0);
        sol.pi[k](i) = laglc[k * nx + i];
      }
    }
    for (size_t r = 0; r < rows.size(); ++r) {
      const double l = laglc[m_dyn + static_cast<int>(r)];
      sol.lam_ug[rows[r].k](rows[r].i) = std::max(l, 0.0);
      sol.lam_lg[rows[r].k](rows[r].i) = std::max(-l, 0.0);
    }
  }
  if (code == 7 && AcceptableAtStall(qp, sol, options_.tolerance)) {
    sol.status = QpStatus::kSolved;
  }
  sol.objective = OcpQpObjective(qp, sol.x, sol.u);
  return sol;
}

}  // namespace ortholab
