// The exact active-set polish of the Riccati solver (QpSolverOptions::
// polish; riccati_ipm_impl.h), after the idea of OSQP's solution
// polishing. At convergence the barrier still pushes on every row, and
// along the cost's flat directions (an MPC's fast torque changes) forces
// of 1e-10 .. 1e-8 move the inputs by tenths of their range. The polish
// solves the LQ problem in which a set of sides holds at its bounds and
// every other row is dropped (no barrier), and keeps that answer only when
// it is feasible on the dropped rows and the multipliers it implies on the
// held sides are non-negative, both to the tolerance; otherwise the IPM's
// iterate stands.
//
// The set: first the sides whose barrier weight lam / t exceeds the
// tolerance (the multipliers of the MPC's active sides are themselves only
// 1e-10 .. 1e-6, so OSQP's lam > t misses most of them), then up to three
// primal-dual active-set rounds: a dropped row the answer violates is
// held, a held side with a negative multiplier is dropped, and the LQ
// problem is solved again from the same iterate.
//
// Held sides are not eliminated but weighted (hold weight W, the target
// their bound), so the Riccati factorisation, its vector passes and the
// eliminated inputs' Schur complement apply as they are (a state or
// general row held exactly would need a constrained recursion). A held side
// then misses its bound by lam / W; a vector pass on the same
// factorisation with each target moved past its bound by that miss (a
// refinement pass) shrinks it by about W over the row's curvature.
#include <algorithm>
#include <cmath>
#include <vector>

#include "qp/riccati_ipm_impl.h"

namespace ortholab {
namespace {

enum PolishSide : signed char { kNoSide = 0, kLower = 1, kUpper = 2 };

// Factorisations per polish: the first set and the active-set rounds.
constexpr int kPolishRounds = 4;
// The hold weight W (scaled units, where the largest state weight is 1).
// On the MPC's QPs 1e2 .. 1e4 give the same answers; from 1e6 on the
// sweep's rounding (eps W, where a held input box couples the torque state
// and the increment) lost positive definiteness on QPs of the test
// generator, at 1e10 on the MPC's.
constexpr double kHoldWeight = 1e4;
// Refinement passes per factorisation, until every held side is within
// kMissFraction * tol of its bound.
constexpr int kRefinements = 3;
constexpr double kMissFraction = 1e-3;

}  // namespace

void RiccatiIpmSolver::Impl::Polish(double tol) {
  const size_t n = rows_.size();
  const double hold = kHoldWeight;
  polish_side_.resize(n);
  polish_target_.resize(n);
  for (size_t e = 0; e < n; ++e) {
    const Row& row = rows_[e];
    const bool lower = row.has_lo && ll_[e] > tol * tl_[e];
    const bool upper = row.has_up && lu_[e] > tol * tu_[e];
    signed char side = kNoSide;
    if (lower && (!upper || ll_[e] >= lu_[e])) {
      side = kLower;
    } else if (upper) {
      side = kUpper;
    }
    polish_side_[e] = side;
  }
  // One Newton step from the iterate solves the LQ problem: the gradient
  // without the multipliers' terms plus each held side's W (a'z - target),
  // weight W on held sides and 0 on dropped rows. Then the checks (a held
  // side's miss only when `strict`) and the next round's set; the polished
  // slacks and multipliers go to dtl_ .. dlu_ (a missing side's stay zero,
  // as TakeStep's sums expect). NaN fails every check.
  double miss = 0.0;  // the largest distance of a held side to its bound
  auto solve = [&](bool factor, bool strict) {
    for (size_t e = 0; e < n; ++e) {
      const Row& row = rows_[e];
      const signed char side = polish_side_[e];
      double rho = (row.has_lo ? ll_[e] : 0.0) - (row.has_up ? lu_[e] : 0.0);
      if (side != kNoSide) rho += hold * (RowValue(row) - polish_target_[e]);
      w_[e] = side == kNoSide ? 0.0 : hold;
      rho_[e] = rho;
    }
    if (factor && !FactorAll()) return false;
    GradientFromRho();
    SolveVector();
    Forward();
    bool ok = true;
    miss = 0.0;
    for (size_t e = 0; e < n; ++e) {
      const Row& row = rows_[e];
      const int k = row.stage;
      const double y =
          RowValue(row) + RowDot(row, dx_[k], k < N_ ? du_[k] : tmpu_);
      const signed char side = polish_side_[e];
      double lam_l = 0.0, lam_u = 0.0;
      if (side == kLower) {
        lam_l = hold * (polish_target_[e] - y);
        miss = std::max(miss, std::abs(y - row.lo));
      }
      if (side == kUpper) {
        lam_u = hold * (y - polish_target_[e]);
        miss = std::max(miss, std::abs(y - row.up));
      }
      if (!(std::min(lam_l, lam_u) >= -tol)) {
        ok = false;
        polish_side_[e] = kNoSide;
      }
      const bool check = strict || side == kNoSide;
      dtl_[e] = dll_[e] = dtu_[e] = dlu_[e] = 0.0;
      if (row.has_lo) {
        if (check && !(y >= row.lo - tol)) {
          ok = false;
          polish_side_[e] = kLower;
        }
        dtl_[e] = std::max(y - row.lo, 0.0);
        dll_[e] = lam_l;
      }
      if (row.has_up) {
        if (check && !(y <= row.up + tol)) {
          ok = false;
          polish_side_[e] = kUpper;
        }
        dtu_[e] = std::max(row.up - y, 0.0);
        dlu_[e] = lam_u;
      }
    }
    for (int k = 0; k < N_ && ok; ++k) {
      ok = dx_[k + 1].allFinite() && du_[k].allFinite() && pin_[k].allFinite();
    }
    return ok;
  };
  bool ok = false;
  for (int round = 0; round < kPolishRounds && !ok; ++round) {
    for (size_t e = 0; e < n; ++e) {
      const signed char side = polish_side_[e];
      polish_target_[e] = side == kLower   ? rows_[e].lo
                          : side == kUpper ? rows_[e].up
                                           : 0.0;
    }
    if (!solve(true, false)) continue;
    for (int pass = 1; pass <= kRefinements; ++pass) {
      for (size_t e = 0; e < n; ++e) {
        // The target that puts the side on its bound with the multiplier
        // the last pass implied.
        if (polish_side_[e] == kLower) {
          polish_target_[e] = rows_[e].lo + dll_[e] / hold;
        }
        if (polish_side_[e] == kUpper) {
          polish_target_[e] = rows_[e].up - dlu_[e] / hold;
        }
      }
      ok = solve(false, true);
      if (!ok || miss <= kMissFraction * tol) break;
    }
  }
  if (!ok) return;
  for (int k = 0; k < N_; ++k) {
    x_[k + 1] += dx_[k + 1];
    u_[k] += du_[k];
    pi_[k] += pin_[k];
  }
  for (size_t e = 0; e < n; ++e) {
    dll_[e] = std::max(dll_[e], 0.0);
    dlu_[e] = std::max(dlu_[e], 0.0);
  }
  tl_.swap(dtl_);
  tu_.swap(dtu_);
  ll_.swap(dll_);
  lu_.swap(dlu_);
}

}  // namespace ortholab
