// The optimal-control-shaped QP the MPC solves every step, kept in its
// sparse stage form (HPIPM's OCP QP) so a Riccati recursion can solve it in
// O(N (nx + nu)^3) instead of condensing it into one dense matrix.
//
//   min  sum_{k=0}^{N-1} [ 1/2 x_k' Q_k x_k + u_k' S_k x_k + 1/2 u_k' R_k u_k
//                          + q_k' x_k + r_k' u_k ]
//        + 1/2 x_N' Q_N x_N + q_N' x_N
//   s.t. x_0 = x0                                  (fixed, not a variable)
//        x_{k+1} = A_k x_k + B_k u_k + b_k          k = 0..N-1
//        lbu_k <= u_k <= ubu_k                      k = 0..N-1
//        lbx_k <= x_k <= ubx_k                      k = 1..N
//        lg_k <= C_k x_k + D_k u_k + E s_k <= ug_k  k = 0..N-1
//        lg_N <= C_N x_N <= ug_N
//        s_k >= 0                                   k = 0..N-1
//
// s_k are the slacks of the soft constraints (the role of hpipm's idxs,
// Zl/Zu and zl/zu, with one slack relaxing the rows listed for it): slack
// j adds + s_j to each of soft[j].lower_rows (the row's lower bound is
// relaxed) and - s_j to each of soft[j].upper_rows, at the same rows in
// every stage k < N, and costs 1/2 Z_j s_j^2 + z_j s_j per stage. E is
// that +-1 pattern; the terminal stage has no slack.
//
// Every stage has the same nx, nu and number of general rows ng (the
// terminal stage has no u, D_N is unused). Bounds may be +-infinity
// (std::numeric_limits<double>::infinity()); a row with both bounds
// infinite is ignored. Index k of the per-stage vectors: 0..N (N+1 entries)
// for x-related data, 0..N-1 used for u-related data (entry N ignored).
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

namespace ortholab {

struct OcpQpSoftConstraint {
  std::vector<int> lower_rows;  // general rows r with g_r + s >= lg_r
  std::vector<int> upper_rows;  // general rows r with g_r - s <= ug_r
  double Z = 0.0;               // quadratic weight, >= 0
  double z = 0.0;               // linear weight, finite
};

// What changed since the previous Solve by the same solver: a caller that
// solves a sequence of QPs of one shape (the MPC re-linearises A, B and
// moves b, q, r and x0 every step) declares the rest unchanged, and a
// solver may keep what it derived from it (the Riccati solver: the
// compressed Hessians and base Hessians, the inequality rows). Declaring a
// changed part unchanged gives a wrong answer; the default is "all changed",
// and the dynamics and the vectors x0, b, q, r are always read.
struct OcpQpChanges {
  bool hessian = true;      // Q, R, S and the soft constraints' Z
  bool constraints = true;  // C, D, the bounds, the soft constraints' rows
  // A promise about this QP alone: A[k] and B[k] are bitwise A[0] and B[0]
  // at every stage (the MPC's one linearisation over its horizon), so a
  // solver may read stage 0's and share it (the Riccati solver otherwise
  // compares every stage with the one before). Validate checks it.
  bool same_dynamics = false;
};

struct OcpQp {
  int N = 0;   // horizon (number of stages with an input)
  int nx = 0;  // state size
  int nu = 0;  // input size
  int ng = 0;  // general constraint rows per stage (0 allowed)

  Eigen::VectorXd x0;  // nx

  // Dynamics, k = 0..N-1 (size N).
  std::vector<Eigen::MatrixXd> A, B;  // nx x nx, nx x nu
  std::vector<Eigen::VectorXd> b;     // nx

  // Cost, k = 0..N (size N+1; R, S, r unused at k = N).
  std::vector<Eigen::MatrixXd> Q, R, S;  // nx x nx, nu x nu, nu x nx
  std::vector<Eigen::VectorXd> q, r;     // nx, nu

  // Box bounds (size N+1; lbx/ubx at k = 0 ignored, lbu/ubu at k = N
  // ignored).
  std::vector<Eigen::VectorXd> lbx, ubx, lbu, ubu;

  // General constraints (size N+1; D at k = N ignored). Empty matrices when
  // ng == 0.
  std::vector<Eigen::MatrixXd> C, D;  // ng x nx, ng x nu
  std::vector<Eigen::VectorXd> lg, ug;

  // Soft constraints, one slack each (empty: every row is hard).
  std::vector<OcpQpSoftConstraint> soft;
  int ns() const { return static_cast<int>(soft.size()); }

  OcpQpChanges changed;  // a hint to the solver, see OcpQpChanges

  // Allocates every member for the given sizes: zero matrices, zero
  // vectors, infinite bounds, no soft constraint.
  void Resize(int N, int nx, int nu, int ng);
  // Throws std::invalid_argument ("OcpQp.B[3]: expected 6x2, got 6x3") when a
  // member has the wrong shape, a lower bound exceeds its upper bound, a
  // soft constraint names a row outside 0..ng-1 or has a weight out of
  // range, or changed.same_dynamics is set and a stage's A or B is not
  // bitwise stage 0's.
  void Validate() const;
};

enum class QpStatus {
  kSolved,          // KKT residuals below tolerance
  kMaxIterations,   // stopped at the iteration limit, not converged
  kInfeasible,      // the constraints admit no point (detected or certified)
  kNumericalError,  // factorisation failed / NaN
};
const char* QpStatusName(QpStatus s);

struct OcpQpSolution {
  std::vector<Eigen::VectorXd> x;  // N+1 states (x[0] = x0)
  std::vector<Eigen::VectorXd> u;  // N inputs
  // Multipliers of the dynamics (N), and of the inequalities as
  // lower/upper pairs (>= 0) per stage, laid out like the bounds.
  std::vector<Eigen::VectorXd> pi;
  std::vector<Eigen::VectorXd> lam_lbx, lam_ubx, lam_lbu, lam_ubu, lam_lg,
      lam_ug;
  // Slacks of the soft constraints (N vectors of ns) and the multipliers
  // of s >= 0; empty vectors when there is no soft constraint.
  std::vector<Eigen::VectorXd> s, lam_s;
  QpStatus status = QpStatus::kNumericalError;
  int iterations = 0;
  double objective = 0.0;  // cost at (x, u), in the problem's own units
};

// Infinity-norm KKT residuals of a candidate solution of `qp`, in the
// problem's own (unscaled) units: stationarity of the Lagrangian, dynamics,
// bound violation and complementarity (of the slacks too). Used by tests
// and by callers that want to check any solver's answer.
struct KktResiduals {
  double stationarity = 0.0;
  double equality = 0.0;
  double inequality = 0.0;       // max violation of any bound (>= 0)
  double complementarity = 0.0;  // max |lam * slack|
  double dual_sign = 0.0;        // max negative multiplier magnitude
};
KktResiduals ComputeKktResiduals(const OcpQp& qp, const OcpQpSolution& sol);

// Objective value of (x, u) for `qp`.
// Objective of (x, u) without the slacks' cost.
double OcpQpObjective(const OcpQp& qp, const std::vector<Eigen::VectorXd>& x,
                      const std::vector<Eigen::VectorXd>& u);

// The equivalent QP without soft constraints: the slacks appended to the
// inputs (u = [u; s], their weights in R and r, s >= 0 as an input box,
// E in D), and a solution of `qp` in that layout. Solvers without native
// soft constraints solve the packed QP; SplitPackedSolution undoes it.
OcpQp PackSoftConstraints(const OcpQp& qp);
OcpQpSolution PackSolution(const OcpQp& qp, const OcpQpSolution& sol);
// A solution of PackSoftConstraints(qp) back in the layout of `qp`.
void SplitPackedSolution(const OcpQp& qp, OcpQpSolution* sol);

struct QpSolverOptions {
  int max_iterations = 50;
  double tolerance = 1e-8;  // on the scaled KKT residuals
  bool warm_start = true;   // use the previous solution when shapes match
  // Warm starts begin close to the previous solution and fall back to
  // conservative floors when that stalls (riccati_ipm; see Solve); false:
  // conservative floors only.
  bool close_warm_start = true;
  // After convergence, the exact solution for the active set the iterate
  // suggests (riccati_ipm: active sides held at their bounds, the other
  // rows dropped, a few active-set rounds), kept only when it is feasible
  // and its multipliers are non-negative to the tolerance. It pins the
  // inputs along the cost's flat directions, which the barrier's last push
  // otherwise moves: one to four factorisations and vector passes.
  bool polish = false;
};

// A solver of OcpQp. One instance per controller (it keeps workspace and the
// previous solution for warm starts); not thread-safe, no global state.
class QpSolver {
 public:
  virtual ~QpSolver() = default;
  virtual std::string name() const = 0;
  // Solves `qp` (validated by the caller). Never throws for a numerical
  // failure: it is reported in OcpQpSolution::status.
  virtual OcpQpSolution Solve(const OcpQp& qp) = 0;
  // The same into *out, reusing its storage where the solver can (the
  // Riccati solver then allocates nothing in a warm solve of a QP shaped
  // like the last one).
  virtual void SolveInto(const OcpQp& qp, OcpQpSolution* out) {
    *out = Solve(qp);
  }
  // Forgets the warm start and what it kept from earlier QPs (see
  // OcpQpChanges).
  virtual void Reset() = 0;
};

}  // namespace ortholab
