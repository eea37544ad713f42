// Tuning of the Riccati interior-point solver (the role of hpipm's
// ipm_arg): step lengths, the floors of the two warm starts and when the
// close one gives up. Named presets play the part of
// ipm_arg_set_default(mode); IpmOptions{} is the kDefault preset.
#pragma once

namespace ortholab {

enum class IpmMode {
  // The values the shipped results are produced with.
  kDefault,
  // Shorter steps from the boundary and an earlier fall-back from the close
  // warm start to the conservative one: more iterations, less sensitivity
  // to a warm start that is far from the new answer.
  kRobust,
};

struct IpmOptions {
  // Fraction of the distance to the boundary one step may cover.
  double step_to_boundary = 0.995;
  // Scaled multipliers beyond this trigger the infeasibility certificate
  // check; a feasible, scaled problem keeps them orders of magnitude lower.
  double large_multiplier = 1e7;
  // The close warm start: slacks raised to min(close_slack_floor,
  // close_complementarity / lam), multipliers to close_multiplier_floor.
  double close_slack_floor = 1e-2;
  double close_multiplier_floor = 1e-10;
  double close_complementarity = 1e-10;
  // The close start gives up after a step shorter than close_min_step or
  // after close_max_iterations iterations, and the solve restarts from the
  // conservative floors.
  double close_min_step = 0.1;
  int close_max_iterations = 10;
  // The conservative warm start's floors.
  double slack_floor = 1e-1;
  double multiplier_floor = 1e-3;
  // After the close start gave up for lack of iterations, complementarity
  // is driven this much below the tolerance, so that the next close start
  // begins from a deeper point.
  double deep_complementarity = 1e-2;

  static IpmOptions Preset(IpmMode mode);
  // Throws std::invalid_argument naming the field, e.g.
  // "IpmOptions.step_to_boundary: expected a value in (0, 1], got 1.5".
  void Validate() const;
};

}  // namespace ortholab
