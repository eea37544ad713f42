// Builds a QpSolver by name, for configs that select the MPC's QP backend.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "qp/ocp_qp.h"

namespace ortholab {

// "riccati" (RiccatiIpmSolver) or "alglib" (AlglibQpSolver, sparse IPM).
// Throws std::invalid_argument for any other name, listing the valid ones,
// and whatever the solver's constructor throws for bad options.
std::unique_ptr<QpSolver> MakeQpSolver(const std::string& name,
                                       const QpSolverOptions& options);

// The names MakeQpSolver accepts, in a fixed order.
std::vector<std::string> QpSolverNames();

}  // namespace ortholab
