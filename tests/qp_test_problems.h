// Small QPs with a known answer shared by the OcpQp and solver tests: the
// scalar one-step problem and a random equality-only LQ with its dense KKT
// solution (written independently of the stage form).
#pragma once

#include <random>

#include "qp/ocp_qp.h"

namespace ortholab {

// x1 = x0 + u0, f = 1/2 u0^2 + 1/2 x1^2, x0 = 1; unconstrained optimum
// u0 = -1/2, x1 = 1/2, pi0 = 1/2. `ng` general rows, zero and unbounded,
// for the test to fill in.
OcpQp ScalarTestQp(int ng = 0);

// A solution with every vector allocated (zeros) for `qp`'s shapes.
OcpQpSolution ZeroSolution(const OcpQp& qp);

// Equality-only LQ with every cost term (each stage's [Q S'; S R] is
// M M' + I), random q, r, B, b and A scaled by a_scale, all N(0, 1) from
// one distribution over `rng`.
OcpQp RandomCoupledLq(int N, int nx, int nu, double a_scale, std::mt19937* rng);

// The optimum of an equality-only `qp` (no inequalities) from one dense KKT
// system over z = [u_0, x_1, u_1, ..., x_N] and pi, with the Lagrangian
// f + pi'(A x + B u + b - x_next) of ocp_qp.cc: x, u and pi filled, the
// inequality multipliers zero.
OcpQpSolution DenseKktSolution(const OcpQp& qp);

}  // namespace ortholab
