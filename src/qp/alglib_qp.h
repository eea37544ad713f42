// Reference QP backend: the OcpQp flattened into one sparse QP over
// z = [u_0, x_1, u_1, x_2, ..., u_{N-1}, x_N] and solved by ALGLIB's minqp
// interior-point methods (libalglib-dev 3.19). Slower than the Riccati
// solver, but an independent implementation to check it against. ALGLIB
// itself is in the module libortholab_alglib.so (qp/alglib_backend.h),
// loaded when a solver is made: libortholab does not link it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "qp/ocp_qp.h"

namespace ortholab {

// ALGLIB's two interior-point variants. Both get the same sparse problem
// data; they differ in the linear algebra of the Newton step.
enum class AlglibQpAlgorithm {
  kSparseIpm,  // sparse (N+M)x(N+M) factorisation
  kDenseIpm,   // dense Cholesky on the n x n condensed system
};
const char* AlglibQpAlgorithmName(AlglibQpAlgorithm a);

// The loaded ALGLIB module (dlclose'd with its last solver).
struct AlglibBackend;

// Where the module is looked for, in order, from the folder D of the binary
// holding this code (libortholab.so, or the executable or a test binary,
// which link this code statically): D itself (libortholab.so in a prefix's
// lib/, the executable in the build tree), D/.. (a test binary in
// build/tests/), D/../LIBDIR (the installed executable in P/bin/, the
// module in P/lib/), D/../.. and D/../../.. (the Python package's extension
// in BUILD/python/ortholab, or installed in P/LIBDIR/python3/dist-packages/
// ortholab), then by name on the loader's search path (RUNPATH,
// LD_LIBRARY_PATH): the module is found wherever this code is linked.
std::vector<std::string> AlglibModulePaths();

// The same search for any module `file_name` loaded on demand (the Python
// controller module, controllers/python_module.h).
std::vector<std::string> ModulePathsBesideThisBinary(
    const std::string& file_name);

// Loads the first of `paths` that is the module of this interface version.
// Throws InputError (path "qp_solver", relative to the controller's spec)
// naming each path and why it failed when none is.
std::shared_ptr<const AlglibBackend> LoadAlglibBackend(
    const std::vector<std::string>& paths);

// The file of the module LoadAlglibBackend(AlglibModulePaths()) loads, as
// the loader reports it (part of the identity of a run that solves with
// "alglib"). Throws LoadAlglibBackend's InputError when none loads.
std::string AlglibModuleFile();

class AlglibQpSolver : public QpSolver {
 public:
  // options.tolerance is ALGLIB's IPM stopping tolerance (on its scaled
  // residuals). options.max_iterations and options.warm_start are not used:
  // ALGLIB's IPMs take no iteration limit and no starting point. Loads the
  // module (LoadAlglibBackend's InputError).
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
  std::shared_ptr<const AlglibBackend> backend_;
};

}  // namespace ortholab
