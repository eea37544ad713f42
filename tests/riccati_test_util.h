// Shared references for the Riccati solver's tests: a dense KKT solve,
// random LQ problems, KKT checks relative to the problem's scale and
// solution comparisons.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "qp/ocp_qp.h"

namespace ortholab {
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
DenseResult DenseSolve(const OcpQp& qp, const std::vector<ActiveRow>& active);

double MaxAbs(const std::vector<Eigen::VectorXd>& v);
double MaxDiff(const std::vector<Eigen::VectorXd>& a,
               const std::vector<Eigen::VectorXd>& b);

// Two answers to the same QP agree: x and u to the given tolerances
// relative to b's largest entry (at least 1), the objective to 1e-12.
void ExpectSameAnswer(const OcpQpSolution& a, const OcpQpSolution& b,
                      double x_rel, double u_rel, const std::string& what);
// Every vector of the two solutions, the objective and the iteration count
// bit for bit.
void ExpectBitIdentical(const OcpQpSolution& a, const OcpQpSolution& b,
                        const std::string& what);

Eigen::MatrixXd RandomSpd(int n, std::mt19937_64* rng, double shift);
// A random unconstrained LQ problem (dense A, B, S: no structure to find).
OcpQp RandomLq(int N, int nx, int nu, uint64_t seed);

// Relative KKT residuals: each divided by the size of the terms it sums.
struct Scale {
  double gradient, state;
};
Scale ProblemScale(const OcpQp& qp, const OcpQpSolution& sol);
void ExpectSameSolution(const OcpQpSolution& sol, const DenseResult& ref,
                        double rel);
// The sides whose slack is (numerically) zero in `sol`.
std::vector<ActiveRow> ActiveSet(const OcpQp& qp, const OcpQpSolution& sol);
// KKT residuals relative to the problem's scale (see the definition).
void ExpectKktSmall(const OcpQp& qp, const OcpQpSolution& sol);

}  // namespace ortholab
