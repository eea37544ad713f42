// A primal-dual interior-point solver (Mehrotra predictor-corrector) for
// OcpQp whose Newton systems are solved by a Riccati recursion over the
// stages, never by a dense KKT matrix.
//
// Structure it detects at solve time (and only uses when present, so any
// OcpQp stays correct):
//  - "eliminated" inputs: zero column in every B and D, no R coupling to
//    other inputs (only to x through S), and at most a box bound. They are
//    removed per stage by a diagonal Schur complement before the sweep.
//  - "substituted" states: a column j of every A equal to a column i of B
//    (an input integrator such as tau_prev' = tau_prev + dtau). With
//    u_i = a_i - x_j the column of A vanishes, which shrinks A' P A.
//  - the bounding box of the non-zero part of the resulting A, and the
//    rows of the reduced B outside it when they are the identity (the
//    torque history tau' = a): B' P then skips them.
// Soft constraints (OcpQp::soft) are read as given: each slack is one more
// input of the Newton system (its weights on R's diagonal, its +-1 row
// coefficients), in the same arithmetic as a QP with the slacks packed into
// its inputs (PackSoftConstraints). Objective and general rows are scaled
// internally; everything returned is in the problem's own units.
#pragma once

#include <memory>
#include <string>

#include "qp/ipm_options.h"
#include "qp/kernel_isa.h"
#include "qp/ocp_qp.h"

namespace ortholab {

class RiccatiIpmSolver : public QpSolver {
 public:
  // What the last Solve found to exploit (for tests and benchmarks).
  struct Structure {
    int eliminated_inputs = 0;
    int substituted_states = 0;
    int a_rows = 0;  // rows / columns of the non-zero block of A after
    int a_cols = 0;  // substitution
    // Rows of the reduced B that are the identity (A zero there) and that
    // the sweep skips (only kernels marked for it in riccati_kernels.h); 0
    // when none or unused.
    int identity_b_rows = 0;
    bool warm_started = false;
    // The answer came from the active-set finish of the last exact answer's
    // active set (QpSolverOptions::polish), without interior-point
    // iterations.
    bool active_set_finish = false;
    // The last solve's polish and finish: active-set rounds that solved the
    // LQ problem, and the stages they factored (N + 1 for a full sweep;
    // a round whose held set changed only at stages <= k factors k + 1).
    int polish_rounds = 0;
    int polish_factored_stages = 0;
    // Of those rounds, the local ones that stopped at their first stages'
    // rows (set_local_rounds).
    int polish_local_rounds = 0;
    // Sides the rounds held beyond those their answers violated, along
    // growing runs (set_extend_runs).
    int polish_extended_sides = 0;
    // nx of the fixed-size Newton kernel chosen for the problem's
    // dimensions (riccati_kernels.h), 0 for the dynamic-size one.
    int fixed_kernel_nx = 0;
    // The dense work done, summed over the solver's life (never reset, so
    // a benchmark takes differences around a solve): stages the backward
    // sweeps factored, and the vector passes (backward, forward, the step
    // of pi; the forward ones over all N stages).
    long long factored_stages_total = 0;
    long long backward_passes_total = 0;
    // Stages of those backward passes (a polish round's pass starts at the
    // highest stage whose factor or gradient changed).
    long long backward_stages_total = 0;
    long long forward_passes_total = 0;
    // Stages of those forward passes (a polish round may stop its pass
    // early, riccati_polish.cc).
    long long forward_stages_total = 0;
    long long pi_passes_total = 0;
  };

  // Throws std::invalid_argument for max_iterations < 1, a tolerance that
  // is not positive and finite, or tuning that IpmOptions::Validate
  // rejects.
  explicit RiccatiIpmSolver(const QpSolverOptions& options = {},
                            const IpmOptions& ipm = {});
  ~RiccatiIpmSolver() override;
  RiccatiIpmSolver(const RiccatiIpmSolver&) = delete;
  RiccatiIpmSolver& operator=(const RiccatiIpmSolver&) = delete;

  std::string name() const override { return "riccati_ipm"; }
  OcpQpSolution Solve(const OcpQp& qp) override;
  void SolveInto(const OcpQp& qp, OcpQpSolution* out) override;
  void Reset() override;

  const Structure& last_structure() const;
  // Fixed-size kernels for the dimensions that have one (default on); off
  // forces the dynamic-size kernel (tests compare the two on the same QP).
  void set_fixed_kernels(bool enabled);
  // Residuals recomputed from the iterate every iteration (default off:
  // after a step they are scaled by (1 - alpha), recomputed only at the
  // start and to confirm convergence); tests compare the two.
  void set_exact_residuals(bool enabled);
  // Polish rounds reuse what the earlier rounds of the same polish found
  // (default on, the same bits as without): a round factors, and runs its
  // gradient and backward vector pass on, only the stages at and below the
  // last one whose held set changed, and a held set that an earlier round
  // started from ends the rounds (a round is a function of its set, so
  // they would repeat). Off: every round factors every stage, and all
  // rounds run (tests compare the two).
  void set_reuse_rounds(bool enabled);
  // With reuse rounds, a round whose held set changed only at the
  // horizon's first stages checks the rows there first and takes the next
  // set from them when one fails (riccati_polish.cc, kLocalStages; default
  // on). The answer is the same optimum, checked on every row; the rounds
  // to it may differ (on the tests' closed loops the answers are the same
  // bits). Off: every round checks every row.
  void set_local_rounds(bool enabled);
  // The active-set finish also tries the last polished answer's held set
  // unshifted, first when it was the last finish's answer, and takes the
  // horizon's last stages of its first set from it (default on; with
  // reuse rounds only). Off: only the shifted set and its rounds (tests
  // compare the two).
  void set_try_last_set(bool enabled);
  // A round that newly holds a side next to one the round before newly
  // held, the answer less far past it, holds the sides further along that
  // run as well while the distance extrapolated along the line through
  // the two stays above a quarter of its step, up to 4 stages
  // (riccati_polish.cc, ExtendGrowingRuns; default on). A run of held
  // input bounds that grows by a stage per round otherwise factors the
  // horizon below it once per stage. Off: each round holds only the sides
  // its answer violated (tests compare the two).
  void set_extend_runs(bool enabled);
  // A seeded set's (the finish's) held side counts as non-negative when
  // its multiplier W (target - y) is above minus its rounding at y's last
  // bits (riccati_polish.cc, kSignUlps; default on). Off: above 0, so a
  // side on its bound can drop on the sign of its rounding (tests compare
  // the two).
  void set_sign_tolerance(bool enabled);
  // The dense kernels' instruction-set path (kernel_isa.h; default
  // ActiveKernelIsa()). Throws std::invalid_argument for kAvx2Fma on a CPU
  // without AVX2 and FMA.
  void set_kernel_isa(KernelIsa isa);
  KernelIsa kernel_isa() const;
  // For benchmarks of the factorisation alone: one full backward sweep on
  // the last solve's data and barrier weights (riccati_factor.cc). Its
  // factors are those the solve's last factorisation left (a sweep is a
  // function of them). False before any solve or when a pivot fails.
  bool FactorLastSolve();

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ortholab
