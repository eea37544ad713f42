// What cli_test.cc and cli_sweep_test.cc (the ortholab binary end to end)
// share.
#pragma once

namespace ortholab::testing {

// The shipped experiment the CLI tests run.
inline constexpr char kExperiment[] = "experiments/spring_1dof_impedance.json";

}  // namespace ortholab::testing
