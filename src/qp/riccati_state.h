// The Riccati interior-point solver's state, grouped as hpipm groups its
// OCP QP IPM (dimensions, the QP as stored, iterate, residuals, workspace):
//   Dims            the problem's and the reduced Newton system's sizes
//   SoftData        the soft constraints as extra inputs
//   StageMatrices   compressed copies of A, B, Q, R, S and the cost scale
//   Reduction       eliminated / kept / substituted inputs, the reduced A, B
//                   and the base Hessians of the Newton system
//   Inequalities    the rows lo <= a'z <= up and their coefficients
//   Iterate         primal, dual and slack variables (also used for a step)
//   Residuals       the KKT residuals at the iterate and their maxima
//   Factorisation   the Riccati factors of the Newton system
//   VectorPass      right-hand sides and the backward / forward vectors
//   Scratch, PolishWork, Caches, Options: work and bookkeeping
// Everything is in the solver's scaled units (objective times sigma, general
// rows normalised). Sizes in comments: "k <= N: nx" is one vector of nx
// entries per stage k = 0..N; "per row" is one entry per Inequalities row.
#pragma once

#include <Eigen/Dense>
#include <limits>
#include <utility>
#include <vector>

#include "qp/ipm_options.h"
#include "qp/kernel_isa.h"
#include "qp/ocp_qp.h"
#include "qp/sparse_matrix.h"

namespace ortholab {
namespace riccati {

constexpr double kInf = std::numeric_limits<double>::infinity();

enum RowKind { kBoxX = 0, kBoxU = 1, kGeneral = 2 };

struct Row {
  int stage = 0;
  int kind = kBoxX;
  int index = 0;
  bool has_lo = false, has_up = false;
  double lo = 0.0, up = 0.0;     // scaled bounds on the scaled row value
  double scale = 1.0;            // row normalisation: scaled row = scale * row
  int elim_slot = -1;            // box on an eliminated input: its slot
  int oz_begin = 0, oz_end = 0;  // coefficients over z = [x; u]
  int oz_mid = 0;                // general rows: the first over u
  int rz_begin = 0, rz_end = 0;  // coefficients over w = [x; a_kept]
};

// Sizes (hpipm's d_ocp_qp_dim); the same at every stage.
struct Dims {
  int N = 0;      // stages: x_0 .. x_N, u_0 .. u_{N-1}
  int nx = 0;     // states
  int nu_in = 0;  // the problem's inputs
  int ns = 0;     // soft-constraint slacks, inputs nu_in .. nu-1
  int nu = 0;     // the solver's inputs: nu_in + ns
  int ng = 0;     // general rows C x + D u
  // The reduced Newton system (DetectStructure).
  int nu_kept = 0;  // inputs left in the sweep (kept)
  int nu_elim = 0;  // inputs removed by the diagonal Schur complement
  int nw = 0;       // nx + nu_kept: the sweep's stage vector w = [x; a]
  // The non-zero block of the reduced A: rows a_row0 .. a_row0+a_rows-1,
  // columns a_col0 .. a_col0+a_cols-1 (all zero when A is zero).
  int a_row0 = 0, a_rows = 0, a_col0 = 0, a_cols = 0;
  // First of the reduced B's nu_kept identity rows that the sweep skips
  // (A zero there); -1 when there are none or the kernel does not use them.
  int id_row0 = -1;
};
// The problem's own sizes agree (horizon, states, inputs, slacks, general
// rows): an iterate of one shape is one of the other's.
inline bool SameProblemShape(const Dims& a, const Dims& b) {
  return a.N == b.N && a.nx == b.nx && a.nu_in == b.nu_in && a.ns == b.ns &&
         a.ng == b.ng;
}
// Sizes not yet seen (what caches and allocations start from).
inline constexpr Dims kNoDims{-1, -1, -1, -1, -1, -1, -1,
                              -1, -1, -1, -1, -1, -1, -1};

// Soft constraints as the solver sees them: slack j is input nu_in + j.
struct SoftData {
  std::vector<double> Z;            // per slack: quadratic weight
  Eigen::MatrixXd coef;             // ng x ns: +-1 row coefficients
  std::vector<Eigen::VectorXd> r1;  // k < N: [r_k; z], nu (with slacks)
  OcpQp packed;                     // the QP with slacks as inputs
  bool packed_valid = false;        // packed is for this solve's QP
};

// Compressed copies of the stage matrices (B, R, S over inputs and
// slacks). A stage equal to the previous one shares its copy: a, b, q, r, s
// are indices into pool (q: k <= N; the others k < N).
struct StageMatrices {
  std::vector<SparseMatrix> pool;
  int used = 0;           // entries of pool in use
  int hessian_count = 0;  // the first entries: Q, R, S (kept across solves)
  std::vector<int> a, b, q, r, s;
  double sigma = 1.0;  // objective scale: the solver minimises sigma f
  const SparseMatrix& A(int k) const { return pool[a[k]]; }
  const SparseMatrix& B(int k) const { return pool[b[k]]; }
  const SparseMatrix& Q(int k) const { return pool[q[k]]; }
  const SparseMatrix& R(int k) const { return pool[r[k]]; }
  const SparseMatrix& S(int k) const { return pool[s[k]]; }
};

// The structure exploited (riccati_ipm.h) and the reduced problem the
// Newton system is written in: w = [x; a_kept], a = u - F x.
struct Reduction {
  std::vector<int> kept;        // nu_kept: inputs in the sweep
  std::vector<int> elim;        // nu_elim: inputs eliminated
  std::vector<int> kept_pos;    // nu: input -> position in kept, or -1
  std::vector<int> elim_slot;   // nu: input -> position in elim, or -1
  std::vector<int> subs_state;  // nu: input -> substituted state, or -1
  std::vector<std::pair<int, int>> subs;  // (input i, state j): u_i = a_i - x_j
  std::vector<int> input_of_state;        // nx: state j -> input i, or -1
  // Per distinct (A, B) pair, ab[k] (k < N) indexes stage k's: the reduced
  // A (nx x nx, substituted columns zero) and B (nx x nu_kept).
  std::vector<Eigen::MatrixXd> At, Br;
  std::vector<int> ab;
  // Scaled base Hessians in w, nw x nw, per distinct stage cost; h0[k]
  // (k <= N) indexes stage k's.
  std::vector<Eigen::MatrixXd> H0;
  std::vector<int> h0;
  std::vector<Eigen::VectorXd> hv0;  // k < N: eliminated R diagonal, nu_elim
  // Eliminated inputs' S rows (scaled), sparse: per stage k < N, slot s owns
  // entries sv_ptr[k][s] .. sv_ptr[k][s+1] of sv_idx[k] (state) and
  // sv_val[k].
  std::vector<std::vector<int>> sv_ptr, sv_idx;
  std::vector<std::vector<double>> sv_val;
  int kernel = 0;  // the Newton kernel's id (riccati_kernels.h)
};

// The inequality rows, stage by stage: stage k owns rows stage_begin[k] ..
// stage_begin[k+1]-1 (stage_begin has N+2 entries). Row::oz_* index z_idx /
// z_val (coefficients over z = [x; u], u indices offset by nx), Row::rz_*
// index w_idx / w_val (over w = [x; a_kept], a indices offset by nx).
struct Inequalities {
  std::vector<Row> rows;
  std::vector<int> stage_begin;
  std::vector<int> z_idx, w_idx;
  std::vector<double> z_val, w_val;
  int n_sides = 0;  // finite sides over all rows
};

// Primal, dual and slack variables (hpipm's d_ocp_qp_sol); the step of the
// iterate has the same shape. Per row, a missing side's entries are zero.
struct Iterate {
  std::vector<Eigen::VectorXd> x;      // k <= N: nx
  std::vector<Eigen::VectorXd> u;      // k < N: nu (inputs, then slacks)
  std::vector<Eigen::VectorXd> pi;     // k < N: nx, dynamics multipliers
  std::vector<double> t_lo, t_up;      // per row: slacks of each side
  std::vector<double> lam_lo, lam_up;  // per row: their multipliers
  // Stage vectors zeroed at their sizes (rows: BuildRows).
  void Resize(const Dims& d);
};

// KKT residuals at the iterate (hpipm's d_ocp_qp_res) and their maxima.
struct Residuals {
  std::vector<Eigen::VectorXd> rx;    // k <= N: nx, stationarity in x
  std::vector<Eigen::VectorXd> ru;    // k < N: nu, stationarity in u
  std::vector<Eigen::VectorXd> rdyn;  // k < N: nx, b + A x + B u - x_{k+1}
  std::vector<double> r_lo, r_up;  // per row: a'z - lo - t_lo, up - a'z - t_up
  // Maxima: of |rx| and |ru| (stat), |rdyn| (eq), |r_lo| and |r_up| (ineq).
  double stat = 0, eq = 0, ineq = 0;
  double mu = 0;        // mean complementarity lam t
  double comp_max = 0;  // largest lam t
  double lam_max = 0;   // largest multiplier
  bool scaled = false;  // scaled by TakeStep, not recomputed from the iterate
  // Stage vectors zeroed at their sizes (rows: BuildRows).
  void Resize(const Dims& d);
};

// The Riccati factorisation of the Newton system (FactorAll).
struct Factorisation {
  std::vector<double> w;            // per row: lam_lo / t_lo + lam_up / t_up
  std::vector<Eigen::VectorXd> hv;  // k < N: nu_elim, eliminated Hessian
  std::vector<Eigen::MatrixXd> P;   // k <= N: nx x nx, cost-to-go Hessian
  std::vector<Eigen::MatrixXd> SL;  // k <= N: nw x nu_kept, [S'; L]
  Eigen::MatrixXd hk;               // nw x nw: the stage being factored
  // Stage vectors zeroed at their sizes (rows: BuildRows).
  void Resize(const Dims& d);
};

// Right-hand sides and the vector passes on a factorisation.
struct VectorPass {
  std::vector<double> rho;           // per row: the gradient's row weight
  std::vector<double> rc_lo, rc_up;  // per row: complementarity targets
  std::vector<Eigen::VectorXd> gu;   // k < N: nu, gradient in u
  std::vector<Eigen::VectorXd> gw;   // k <= N: nw, gradient in w
  std::vector<Eigen::VectorXd> p;    // k <= N: nx, cost-to-go gradient
  std::vector<Eigen::VectorXd> rht;  // k < N: nu_kept, L^{-1} rhs
  std::vector<Eigen::VectorXd> prd;  // k < N: nx, P_{k+1} rdyn_k
  std::vector<Eigen::VectorXd> da;   // k < N: nu_kept, step of a
  // Stage vectors zeroed at their sizes (rows: BuildRows).
  void Resize(const Dims& d);
};

struct Scratch {
  Eigen::VectorXd x;       // nx
  Eigen::VectorXd u;       // nu; also the absent u of stage N in row passes
  Eigen::MatrixXd qt, st;  // BuildBaseHessians: nx x nx, nu_in x nx
  std::vector<char> skip_bd, skip_ab;  // DetectStructure: k < N
  std::vector<double> grow_kept;       // Polish: polish_.grow while
                                       // the last set is tried
};

// The polish (riccati_polish.cc): per row the side held and its target.
struct PolishWork {
  std::vector<signed char> side;
  std::vector<double> target;
  // Per row, fixed while the polish runs (the iterate does not move): the
  // row value a'z at the iterate and lam_lo - lam_up (a missing side's 0).
  std::vector<double> value, net;
  // The held sets the rounds of one polish started from, one after another
  // (rounds x rows).
  std::vector<signed char> history;
  // The held set of the last polished answer (empty: none), the finish's
  // second candidate set; prefer_last: it was the last finish's answer.
  std::vector<signed char> last;
  bool prefer_last = false;
  std::vector<signed char> chain;  // the rounds' set while `last` is tried
  // Per row, how far past its bound the answer was when a round newly held
  // it (0: not newly held), for this round and the one before
  // (riccati_polish.cc, ExtendGrowingRuns).
  std::vector<double> grow, grown;
};

// What is kept from one solve to the next while qp.changed allows it
// (OcpQpChanges): the compressed Q, R, S and sigma (hessian); the rows and
// whether they were feasible; the base Hessians (base). Each is valid for
// the dimensions and structure saved here.
struct Caches {
  bool hessian = false, rows = false, base = false;
  bool rows_feasible = false;
  Dims dim = kNoDims;  // N, nx, nu_in, ns, ng saved
  std::vector<int> elim, kept;
  std::vector<std::pair<int, int>> subs;
};

// --- finish: the last exact answer, kept in the solver's own units ---
// The iterate an accepted polish left (x, u, pi and per row lam_lo, lam_up,
// scaled as everything here; the slacks ride along unread), with the sigma
// and sizes it was solved for. in_rows: its rows are Inequalities::rows as
// they stand (the warm start then shifts it by next_row); false when it was
// written out as a solution because the rows were rebuilt, or used.
struct ExactAnswer {
  Iterate it;
  double sigma = 1.0;
  Dims dim = kNoDims;
  bool in_rows = false;
  // Per row: the row with the same kind and index one stage later (the
  // last stage's rows, and the inputs' at N - 1, their own), or -1; valid
  // while next_valid (the rows stand).
  std::vector<int> next_row;
  std::vector<int> slot;  // (stage, kind, index) -> row: building next_row
  // Per row, with next_row: which sides it and its next row have
  // (kShift* bits), and the factors of the round trip: the next row's
  // multipliers out (g, for sigma g_sigma) and in (f, for f_sigma).
  std::vector<unsigned char> flags;
  std::vector<double> f, g;
  double f_sigma = 0.0, g_sigma = 0.0;  // 0: not computed
  bool next_valid = false;
};
enum ShiftFlag : unsigned char {
  kShiftLo = 1,      // the row has a lower side
  kShiftUp = 2,      // an upper side (a slack's s >= 0 has none)
  kShiftFromLo = 4,  // the next row's lower multiplier is written out
  kShiftFromUp = 8,  // its upper one
  kShiftSlack = 16,  // a slack's s >= 0
};
// PolishWork::side's values (riccati_polish.cc's sides), which the
// finish's start sets in its shift.
enum HeldSide : signed char { kHeldNone = 0, kHeldLower = 1, kHeldUpper = 2 };
// The side a row holds when its lower and / or upper side qualifies (the
// lower one when both do and its multiplier is the larger or equal).
inline signed char HeldSideOf(bool lower, bool upper, double lam_lo,
                              double lam_up) {
  return lower && (!upper || lam_lo >= lam_up) ? kHeldLower
         : upper                               ? kHeldUpper
                                               : kHeldNone;
}

struct Options {
  QpSolverOptions qp;
  IpmOptions ipm;
  bool fixed_kernels = true;     // RiccatiIpmSolver::set_fixed_kernels
  bool exact_residuals = false;  // RiccatiIpmSolver::set_exact_residuals
  bool reuse_rounds = true;      // RiccatiIpmSolver::set_reuse_rounds
  bool local_rounds = true;      // RiccatiIpmSolver::set_local_rounds
  bool try_last_set = true;      // RiccatiIpmSolver::set_try_last_set
  bool extend_runs = true;       // RiccatiIpmSolver::set_extend_runs
  bool sign_tolerance = true;    // RiccatiIpmSolver::set_sign_tolerance
  // The dense kernels' instruction-set path (RiccatiIpmSolver::
  // set_kernel_isa; ActiveKernelIsa() by default).
  KernelIsa isa = KernelIsa::kPortable;
};

}  // namespace riccati
}  // namespace ortholab
