#include "qp/ipm_options.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace ortholab {
namespace {

[[noreturn]] void Fail(const char* field, const char* expected, double got) {
  std::ostringstream s;
  s << "IpmOptions." << field << ": expected " << expected << ", got " << got;
  throw std::invalid_argument(s.str());
}

void CheckPositive(const char* field, double v) {
  if (!(v > 0.0) || !std::isfinite(v)) {
    Fail(field, "a positive finite value", v);
  }
}

void CheckFraction(const char* field, double v) {
  if (!(v > 0.0 && v <= 1.0)) Fail(field, "a value in (0, 1]", v);
}

}  // namespace

IpmOptions IpmOptions::Preset(IpmMode mode) {
  IpmOptions o;
  if (mode == IpmMode::kRobust) {
    o.step_to_boundary = 0.95;
    o.close_min_step = 0.3;
    o.close_max_iterations = 5;
  }
  return o;
}

void IpmOptions::Validate() const {
  CheckFraction("step_to_boundary", step_to_boundary);
  CheckPositive("large_multiplier", large_multiplier);
  CheckPositive("close_slack_floor", close_slack_floor);
  CheckPositive("close_multiplier_floor", close_multiplier_floor);
  CheckPositive("close_complementarity", close_complementarity);
  CheckFraction("close_min_step", close_min_step);
  if (close_max_iterations < 1) {
    Fail("close_max_iterations", ">= 1", close_max_iterations);
  }
  CheckPositive("slack_floor", slack_floor);
  CheckPositive("multiplier_floor", multiplier_floor);
  CheckFraction("deep_complementarity", deep_complementarity);
}

}  // namespace ortholab
