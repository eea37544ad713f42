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
// primal-dual active-set rounds (up to twelve from a seeded set, the
// finish, which also tries the last answer's set unshifted): a dropped row
// the answer violates is held, a held side with a negative multiplier is
// dropped, and the LQ problem is solved again from the same iterate.
//
// Held sides are not eliminated but weighted (hold weight W, the target
// their bound), so the Riccati factorisation, its vector passes and the
// eliminated inputs' Schur complement apply as they are (a state or
// general row held exactly would need a constrained recursion). A held side
// then misses its bound by lam / W; a vector pass on the same
// factorisation with each target moved past its bound by that miss (a
// refinement pass) shrinks it by about W over the row's curvature. A
// round whose held sides all end within the refinement's stop after the
// first solve (the MPC's multipliers are 1e-10 .. 1e-6, its misses under
// 1e-11) takes that solve's answer.
//
// A round's cost beyond its factored stages: the gradient and backward
// vector pass only at and below the highest stage whose rows changed (the
// stages above keep theirs), and, when the set changed only at the
// horizon's first stages, a local round (kLocalStages below).
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "qp/riccati_ipm_impl.h"

namespace ortholab {
namespace {

// The held sides (PolishWork::side), riccati::HeldSide's values.
constexpr signed char kNoSide = riccati::kHeldNone;
constexpr signed char kLower = riccati::kHeldLower;
constexpr signed char kUpper = riccati::kHeldUpper;

// Factorisations per polish: the first set and the active-set rounds.
constexpr int kPolishRounds = 4;
// Factorisations per active-set finish (a seeded polish). In a closed
// loop's start and reversals the seeded set is a few sides off (stale
// shifted sides to drop, new ones at the first stages and the horizon's
// end to hold) and the rounds converge in 2 .. 8 (bench mpc's start-up
// QPs: with 4 rounds 22 % / 32 % of them finished, with 8 98.6 / 98.8 %,
// with 12 98.6 / 99.6 %, 16 no more); each round costs one factorisation
// and the interior point plus polish a failed finish leaves costs 3 .. 12.
constexpr int kFinishRounds = 12;
// The hold weight W (scaled units, where the largest state weight is 1).
// On the MPC's QPs 1e2 .. 1e4 give the same answers; from 1e6 on the
// sweep's rounding (eps W, where a held input box couples the torque state
// and the increment) lost positive definiteness on QPs of the test
// generator, at 1e10 on the MPC's.
constexpr double kHoldWeight = 1e4;
// Refinement passes per factorisation, until every held side is within
// kMissFraction * tol of its bound (none when the first solve is: on bench
// mpc's closed-loop QPs every first solve's miss is under 1e-11). Moving
// the first targets by the last answer's shifted multipliers cut those
// misses tenfold but raised the 7-joint p99 from 0.69 to 1.07 ms (
// bench mpc under load; not studied further), so the targets are the
// bounds.
constexpr int kRefinements = 3;
// Stages at the horizon's end whose held sides a finish takes from the
// last answer's set unshifted. There the active set follows the terminal
// stage, not the trajectory: in the MPC's starts and reversals the
// shifted set's tail is a few sides off (the last stage's sides repeated
// into the one before, stale sides of the last answer's end) and each
// round that fixes a side there factors the whole horizon. On bench mpc's
// 500 closed-loop QPs at 7 joints (finishes 497, rounds 630 for each):
// stages factored 29804 with none, 28420 with 5, 28382 with 10 and 28312
// with 20, 30 or 40 (from 10 to 20 only one start-up QP changes, 287 ->
// 254 stages). On the test generator's loops
// (LocalRoundsKeepTheBitsAndStopTheirPassEarly) 20 finishes 10 of their
// 240 QPs, 10 finishes 22: a longer unshifted tail is a guess that holds
// for the MPC's terminal stage, not in general.
constexpr int kLastTailStages = 10;
constexpr double kMissFraction = 1e-3;
// A round whose set changed only at stages <= k (the closed loop's start:
// torque increments saturated over the horizon's first stages) checks the
// rows up to stage k + kLocalStages first and, when one fails, takes the
// next set from them alone (the later rows' checks wait for a round that
// passes there). The forward pass and the checks beyond are the rounds'
// cost that does not shrink with the factored stages. On bench mpc's
// 7-joint QPs (one run each, under machine noise of about 5 %) the p99 was
// 502 / 502 / 501 / 532 / 516 us with 1 / 2 / 4 / 8 / 16 stages.
constexpr int kLocalStages = 4;
// A held side's multiplier W (target - y) carries y's rounding times W:
// at y's last bit (W eps |y| = 1.1e-12 .. 4.4e-12 for the MPC's scaled
// bounds of +-1) its sign is noise. A seeded set's held side counts as
// non-negative down to -kSignUlps W eps max(1, |bound|) (8.9e-12 at
// |bound| <= 1, three orders below the tolerance; at most the tolerance). With
// 0 instead, a side held at its bound with -2.2e-12 was dropped, violated its
// bound when free, held again and the finish stopped at the repeated set (bench
// mpc's 7-joint QP 143: 11 rounds, then the interior point, 1.1 ms).
constexpr double kSignUlps = 4.0;
// A run of held sides (one input's bound over consecutive stages) that a
// round extends by one stage, its answer less far past the bound than the
// round before at the stage before, is extended along the line through the
// two distances (ExtendGrowingRuns): the closed loop's start grows the run
// of a saturated torque increment at the horizon's end downwards a stage
// per round (bench mpc's 7-joint QP 3: distances 1.72, 1.38, 0.98, 0.52,
// 0.03 at stages 43 .. 39), and each such round factors the horizon below
// it again. On bench mpc's 7-joint QPs the margin kRunMargin (in steps of
// the line) 0.5 left QP 2's next stage (line 0.40, answer 0.44 past), 0
// held QP 3's stage 38 (line 0.05, not violated): the p99 was 434-454 /
// 445-448 / 470-474 us with 0.5 / 0.25 / 0.
constexpr double kRunMargin = 0.25;
// The most stages ExtendGrowingRuns holds beyond a newly held side.
constexpr int kMaxRunExtension = 4;

}  // namespace

void RiccatiIpmSolver::Impl::SeedPolishSides() {
  const size_t n = ineq_.rows.size();
  polish_.side.assign(n, kNoSide);
  for (size_t e = 0; e < n; ++e) {
    const Row& row = ineq_.rows[e];
    const bool lower = row.has_lo && it_.lam_lo[e] > 0.0;
    const bool upper = row.has_up && it_.lam_up[e] > 0.0;
    polish_.side[e] =
        riccati::HeldSideOf(lower, upper, it_.lam_lo[e], it_.lam_up[e]);
  }
}

void RiccatiIpmSolver::Impl::ExtendGrowingRuns() {
  const std::vector<Row>& rows = ineq_.rows;
  // The same row (kind and index) at another stage: -1 when that stage
  // has none.
  auto same_row_at = [&](size_t e, int stage) -> long {
    if (stage < 0 || stage > dim_.N) return -1;
    for (int f = ineq_.stage_begin[stage]; f < ineq_.stage_begin[stage + 1];
         ++f) {
      if (rows[f].kind == rows[e].kind && rows[f].index == rows[e].index) {
        return f;
      }
    }
    return -1;
  };
  const size_t n = rows.size();
  for (size_t e = 0; e < n; ++e) {
    const double v0 = polish_.grow[e];
    if (!(v0 > 0.0)) continue;
    const signed char side = polish_.side[e];
    for (const int dir : {-1, 1}) {
      // The run grows towards dir: its neighbour on the other side was
      // newly held the round before, on the same side and further past it.
      const long before = same_row_at(e, rows[e].stage - dir);
      if (before < 0 || polish_.side[before] != side) continue;
      const double v1 = polish_.grown[before];
      if (!(v1 > v0)) continue;
      const double step = v1 - v0;
      // The line through the two distances: the stages j = 1, 2, .. on
      // whose extrapolated distance v0 - j step is above kRunMargin step.
      // A run the line does not end within kMaxRunExtension stages is left
      // to the rounds (the line is a guess).
      const double reach = v0 / step - kRunMargin;
      if (!(reach <= kMaxRunExtension + 1)) continue;
      for (int j = 1; j < reach; ++j) {
        const long next = same_row_at(e, rows[e].stage + j * dir);
        if (next < 0 || polish_.side[next] != kNoSide) break;
        if (side == kLower ? !rows[next].has_lo : !rows[next].has_up) break;
        polish_.side[next] = side;
        ++structure_.polish_extended_sides;
      }
    }
  }
}

bool RiccatiIpmSolver::Impl::Polish(double tol, bool seeded) {
  const size_t n = ineq_.rows.size();
  const double hold = kHoldWeight;
  polish_.side.resize(n);
  polish_.target.resize(n);
  polish_.value.resize(n);
  polish_.net.resize(n);
  polish_.grow.assign(n, 0.0);
  polish_.grown.assign(n, 0.0);
  // net: the multipliers' terms the gradient takes out again, where the
  // residuals have them (the interior point's, ComputeResiduals; the
  // finish's have none, ComputeFinishResiduals).
  for (size_t e = 0; e < n; ++e) {
    const Row& row = ineq_.rows[e];
    polish_.value[e] = RowValue(row);
    polish_.net[e] = seeded ? 0.0
                            : (row.has_lo ? it_.lam_lo[e] : 0.0) -
                                  (row.has_up ? it_.lam_up[e] : 0.0);
  }
  for (size_t e = 0; e < n && !seeded; ++e) {
    const Row& row = ineq_.rows[e];
    const bool lower = row.has_lo && it_.lam_lo[e] > tol * it_.t_lo[e];
    const bool upper = row.has_up && it_.lam_up[e] > tol * it_.t_up[e];
    polish_.side[e] =
        riccati::HeldSideOf(lower, upper, it_.lam_lo[e], it_.lam_up[e]);
  }
  // One Newton step from the iterate solves the LQ problem: the gradient
  // without the multipliers' terms plus each held side's W (a'z - target),
  // weight W on held sides and 0 on dropped rows. Then the checks (a held
  // side's miss only when `strict`) and the next round's set; the polished
  // slacks and multipliers go to step_.t_lo .. step_.lam_up (a missing side's
  // stay zero, as TakeStep's sums expect). NaN fails every check.
  double miss = 0.0;  // the largest distance of a held side to its bound
  // A seeded set (the last answer's) is held to non-negative multipliers:
  // along the cost's flat directions a stale set whose multipliers are
  // -tol .. 0 is an answer tenths of a N m from the optimum.
  const double dual_tol = seeded ? 0.0 : tol;
  const double sign_ulps =
      seeded && opt_.sign_tolerance
          ? kSignUlps * hold * std::numeric_limits<double>::epsilon()
          : 0.0;
  // Between rounds only the stages at and below the last one whose held set
  // changed are factored again (FactorAll(top)); `factored` says the
  // factors of the stages above are this polish's.
  bool factored = false;
  // Likewise the gradient and backward vector pass: after this polish's
  // first pass, only at and below the highest stage whose factor or row
  // weight rho changed (a stage's vectors are a function of those and the
  // stage above's).
  bool passed_once = false;
  // The rows' checks, of rows begin .. end - 1 (a stage's rows are
  // contiguous); false when one fails (and polish_.side is the next set).
  auto check_rows = [&](size_t begin, size_t end, bool strict) {
    bool ok = true;
    for (size_t e = begin; e < end; ++e) {
      const Row& row = ineq_.rows[e];
      const int k = row.stage;
      const double y =
          polish_.value[e] +
          RowDot(row, step_.x[k], k < dim_.N ? step_.u[k] : tmp_.u);
      const signed char side = polish_.side[e];
      double lam_l = 0.0, lam_u = 0.0, bound = 0.0;
      if (side == kLower) {
        bound = row.lo;
        lam_l = hold * (polish_.target[e] - y);
        miss = std::max(miss, std::abs(y - row.lo));
      }
      if (side == kUpper) {
        bound = row.up;
        lam_u = hold * (y - polish_.target[e]);
        miss = std::max(miss, std::abs(y - row.up));
      }
      // (Never more than the unseeded polish's tol.)
      const double sign_tol =
          dual_tol + std::min(tol, sign_ulps * std::max(1.0, std::abs(bound)));
      if (!(std::min(lam_l, lam_u) >= -sign_tol)) {
        ok = false;
        polish_.side[e] = kNoSide;
      }
      const bool check = strict || side == kNoSide;
      step_.t_lo[e] = step_.lam_lo[e] = step_.t_up[e] = step_.lam_up[e] = 0.0;
      if (row.has_lo) {
        if (check && !(y >= row.lo - tol)) {
          ok = false;
          polish_.side[e] = kLower;
          if (side == kNoSide) polish_.grow[e] = row.lo - y;
        }
        step_.t_lo[e] = std::max(y - row.lo, 0.0);
        step_.lam_lo[e] = lam_l;
      }
      if (row.has_up) {
        if (check && !(y <= row.up + tol)) {
          ok = false;
          polish_.side[e] = kUpper;
          if (side == kNoSide) polish_.grow[e] = y - row.up;
        }
        step_.t_up[e] = std::max(row.up - y, 0.0);
        step_.lam_up[e] = lam_u;
      }
    }
    return ok;
  };
  auto solve = [&](bool factor, bool strict) {
    int top = factored && opt_.reuse_rounds ? -1 : dim_.N;
    int vector_top = passed_once && opt_.reuse_rounds ? -1 : dim_.N;
    // The highest stage whose w or rho changed (tracked after the first
    // pass only: before it every stage's vectors are computed anyway).
    int change_top = -1;
    const bool track = passed_once && opt_.reuse_rounds;
    for (size_t e = 0; e < n; ++e) {
      const Row& row = ineq_.rows[e];
      const signed char side = polish_.side[e];
      double rho = polish_.net[e];
      if (side != kNoSide) rho += hold * (polish_.value[e] - polish_.target[e]);
      const double w = side == kNoSide ? 0.0 : hold;
      if (w != fac_.w[e]) top = std::max(top, row.stage);
      // Not `==`: a NaN rho is a change.
      if (track && (w != fac_.w[e] || !(rho == vec_.rho[e]))) {
        change_top = std::max(change_top, row.stage);
      }
      fac_.w[e] = w;
      vec_.rho[e] = rho;
    }
    vector_top = std::max(vector_top, change_top);
    // A local round: the set changed only at stages <= change_top and the
    // rows from window + 1 on are checked only when those up to it pass.
    const int window = change_top + kLocalStages;
    const bool local = factor && passed_once && opt_.reuse_rounds &&
                       opt_.local_rounds && change_top >= 0 &&
                       window < dim_.N - 1;
    if (factor) {
      ++structure_.polish_rounds;
      if (top >= 0) {
        structure_.polish_factored_stages +=
            std::min(top, dim_.N - 1) + 1 + (top >= dim_.N ? 1 : 0);
        factored = FactorAll(top);
        if (!factored) return false;
        vector_top = std::max(vector_top, top);
      }
    }
    if (vector_top >= 0) {
      GradientFromRho(vector_top);
      SolveVector(vector_top);
    }
    passed_once = true;
    // pi only for the answer taken (PiSteps below).
    miss = 0.0;
    size_t checked = 0;
    if (local) {
      ForwardStages(0, window + 1);
      checked = ineq_.stage_begin[window + 1];
      if (!check_rows(0, checked, strict)) {
        ++structure_.polish_local_rounds;
        return false;
      }
      ForwardStages(window + 1, dim_.N);
    } else {
      Forward(false);
    }
    bool ok = check_rows(checked, n, strict);
    for (int k = 0; k < dim_.N && ok; ++k) {
      ok = step_.x[k + 1].allFinite() && step_.u[k].allFinite();
    }
    return ok;
  };
  // One active-set round from the held set in polish_.side: the LQ
  // problem solved, then refinement passes; on failure polish_.side is the
  // next round's set.
  auto round_from_side = [&] {
    polish_.grow.swap(polish_.grown);
    std::fill(polish_.grow.begin(), polish_.grow.end(), 0.0);
    for (size_t e = 0; e < n; ++e) {
      const signed char side = polish_.side[e];
      polish_.target[e] = side == kLower   ? ineq_.rows[e].lo
                          : side == kUpper ? ineq_.rows[e].up
                                           : 0.0;
    }
    if (!solve(true, false)) return false;
    // Held sides all within kMissFraction * tol of their bounds: the strict
    // checks would pass as well (|y - bound| <= tol, lo <= up), so this is
    // the answer a refinement pass would only move below that miss.
    if (miss <= kMissFraction * tol) return true;
    bool passed = false;
    for (int pass = 1; pass <= kRefinements; ++pass) {
      for (size_t e = 0; e < n; ++e) {
        // The target that puts the side on its bound with the multiplier
        // the last pass implied.
        if (polish_.side[e] == kLower) {
          polish_.target[e] = ineq_.rows[e].lo + step_.lam_lo[e] / hold;
        }
        if (polish_.side[e] == kUpper) {
          polish_.target[e] = ineq_.rows[e].up - step_.lam_up[e] / hold;
        }
      }
      passed = solve(false, true);
      if (!passed || miss <= kMissFraction * tol) break;
    }
    return passed;
  };
  // A finish also tries the last answer's held set as it was, unshifted
  // (polish_.last): where the active set stays at the same stages of the
  // horizon (a steady phase: sides at the horizon's first stages and its
  // end), the shifted set is a few sides off at both ends and the rounds
  // need 4-5 factorisations to find what the last set already is. It goes
  // first when it was the answer last time, else after the shifted set's
  // first round; either way the rounds from the first set are the same as
  // without it (the same sets, budget and repeated-set stop), so an answer
  // they find has the same bits. That first set is the shifted one with
  // its last kLastTailStages stages from the last set.
  if (polish_.last.size() == n) {
    // Rows rebuilt since (new bounds) may have lost a side.
    for (size_t e = 0; e < n; ++e) {
      const Row& row = ineq_.rows[e];
      signed char& side = polish_.last[e];
      if ((side == kLower && !row.has_lo) || (side == kUpper && !row.has_up)) {
        side = kNoSide;
      }
    }
  }
  // The finish's first set takes its last kLastTailStages stages from the
  // last answer's held set as it was (polish_.last), the stages before
  // from the shifted set.
  if (seeded && opt_.reuse_rounds && opt_.try_last_set &&
      polish_.last.size() == n) {
    const int first = std::max(dim_.N - kLastTailStages, 0);
    std::copy(polish_.last.begin() + ineq_.stage_begin[first],
              polish_.last.end(),
              polish_.side.begin() + ineq_.stage_begin[first]);
  }
  const bool candidate = seeded && opt_.reuse_rounds && opt_.try_last_set &&
                         polish_.last.size() == n &&
                         !std::equal(polish_.last.begin(), polish_.last.end(),
                                     polish_.side.begin());
  bool ok = false, from_last = false;
  // The last set is another chain of rounds: the rounds' record of newly
  // held sides (polish_.grow) is theirs alone.
  std::vector<double>& grow_kept = tmp_.grow_kept;
  auto try_last = [&] {
    polish_.chain.assign(polish_.side.begin(), polish_.side.end());
    grow_kept.assign(polish_.grow.begin(), polish_.grow.end());
    std::copy(polish_.last.begin(), polish_.last.end(), polish_.side.begin());
    ok = from_last = round_from_side();
    if (!ok) {
      std::copy(polish_.chain.begin(), polish_.chain.end(),
                polish_.side.begin());
      polish_.grow.swap(grow_kept);
    }
  };
  if (candidate && polish_.prefer_last) try_last();
  const int rounds = seeded ? kFinishRounds : kPolishRounds;
  polish_.history.resize(static_cast<size_t>(rounds) * n);
  for (int round = 0; round < rounds && !ok; ++round) {
    // Everything a round computes follows from the held set it starts
    // from (the iterate is the same): a set seen before would repeat that
    // round's failure and its successors', so the rounds stop here.
    signed char* set = polish_.history.data() + round * n;
    std::copy(polish_.side.begin(), polish_.side.end(), set);
    bool repeated = false;
    for (int r = 0; r < round && opt_.reuse_rounds && !repeated; ++r) {
      repeated = std::equal(set, set + n, polish_.history.data() + r * n);
    }
    if (repeated) break;
    ok = round_from_side();
    if (!ok && opt_.extend_runs) ExtendGrowingRuns();
    if (!ok && round == 0 && candidate && !polish_.prefer_last) try_last();
  }
  if (seeded) polish_.prefer_last = ok && from_last;
  if (!ok) return false;
  PiSteps();
  for (int k = 0; k < dim_.N; ++k) {
    if (!step_.pi[k].allFinite()) return false;
  }
  // The finish's pi step is pi itself (its residuals have no pi terms).
  for (int k = 0; k < dim_.N; ++k) {
    it_.x[k + 1] += step_.x[k + 1];
    it_.u[k] += step_.u[k];
    if (seeded) {
      it_.pi[k] = step_.pi[k];
    } else {
      it_.pi[k] += step_.pi[k];
    }
  }
  for (size_t e = 0; e < n; ++e) {
    step_.lam_lo[e] = std::max(step_.lam_lo[e], 0.0);
    step_.lam_up[e] = std::max(step_.lam_up[e], 0.0);
  }
  // The held set of this answer, for the next finish.
  polish_.last.assign(polish_.side.begin(), polish_.side.end());
  it_.t_lo.swap(step_.t_lo);
  it_.t_up.swap(step_.t_up);
  it_.lam_lo.swap(step_.lam_lo);
  it_.lam_up.swap(step_.lam_up);
  return true;
}

}  // namespace ortholab
