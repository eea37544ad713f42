// Reference QP backend: the OcpQp flattened into one sparse QP over
// z = [u_0, x_1, u_1, x_2, ..., u_{N-1}, x_N] and solved by ALGLIB's minqp
// interior-point methods (libalglib-dev 3.19). Slower than the Riccati
// solver, but an independent implementation to check it against.
#pragma once

#include <string>

#include "qp/ocp_qp.h"

namespace ortholab {

// ALGLIB's two interior-point variants. Both get the same sparse problem
// data; they differ in the linear algebra of the Newton step.
enum class AlglibQpAlgorithm {
  kSparseIpm,  // sparse (N+M)x(N+M) factorisation
  kDenseIpm,   // dense Cholesky on the n x n condensed system
};
const char* AlglibQpAlgorithmName(AlglibQpAlgorithm a);

class AlglibQpSolver : public QpSolver {
 public:
  // options.tolerance is ALGLIB's IPM stopping tolerance (on its scaled
  // residuals). options.max_iterations and options.warm_start are not used:
  // ALGLIB's IPMs take no iteration limit and no starting point.
  explicit AlglibQpSolver(
      const QpSolverOptions& options,
      AlglibQpAlgorithm algorithm = AlglibQpAlgorithm::kSparseIpm);

  std::string name() const override { return "alglib"; }
  OcpQpSolution Solve(const OcpQp& qp) override;
  void Reset() override {}  // nothing kept between solves

  AlglibQpAlgorithm algorithm() const { return algorithm_; }

 private:
  QpSolverOptions options_;
  AlglibQpAlgorithm algorithm_;
};

}  // namespace ortholab
