#include "qp/qp_solver.h"

#include <stdexcept>

#include "qp/alglib_qp.h"
#include "qp/riccati_ipm.h"

namespace ortholab {

std::vector<std::string> QpSolverNames() { return {"riccati", "alglib"}; }

std::unique_ptr<QpSolver> MakeQpSolver(const std::string& name,
                                       const QpSolverOptions& options) {
  if (name == "riccati") return std::make_unique<RiccatiIpmSolver>(options);
  if (name == "alglib") return std::make_unique<AlglibQpSolver>(options);
  std::string valid;
  for (const std::string& n : QpSolverNames()) {
    valid += (valid.empty() ? "" : ", ") + ("\"" + n + "\"");
  }
  throw std::invalid_argument("unknown QP solver \"" + name +
                              "\": expected one of " + valid);
}

}  // namespace ortholab
