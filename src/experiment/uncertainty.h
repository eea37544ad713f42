// The `uncertainty` block: distributions over numeric spec fields, drawn
// `draws` times with one seeded stream per field (docs/robust.md,
// "Uncertainty"):
//   "uncertainty": {"seed": 7, "draws": 8, "parameters": {
//     "PATH": {"uniform": [LO, HI]} | {"log_uniform": [LO, HI]} |
//             {"normal": {"mean": M, "sd": S}} |
//             {"normal": {"mean": M, "sd": S, "bounds": [LO, HI]}} |
//             {"choice": [V1, V2, ...]} | {"relative": [LO, HI]},
//             optional "integer": true (rounds a numeric draw)}}
// Draws are a pure function of (seed, field path, draw index): the same on
// every machine, shard and call order, and adding a field leaves the others'
// draws unchanged.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/json_reader.h"

namespace ortholab {

enum class Distribution {
  kUniform,          // [lo, hi]
  kLogUniform,       // [lo, hi], lo > 0: uniform in log
  kNormal,           // mean, sd
  kTruncatedNormal,  // mean, sd, bounds [lo, hi]
  kChoice,           // one of `choices`, each with probability 1/n
  kRelative,         // nominal * (1 + u), u uniform in [lo, hi]
};

// One parameter of the block.
struct UncertainField {
  std::string path;       // dotted spec path ("controller.inner.w_q")
  std::string json_path;  // where it is declared, for errors
  Distribution distribution = Distribution::kUniform;
  double lo = 0.0, hi = 0.0;  // range, or the truncated normal's bounds
  double mean = 0.0, sd = 1.0;
  std::vector<Json> choices;
  bool integer = false;  // round numeric draws to the nearest integer
};

struct UncertaintyBlock {
  uint64_t seed = 1;
  int draws = 0;  // draws per evaluation / sweep (0: none given)
  // In path order (nlohmann::json sorts object keys), as a sweep's grid.
  std::vector<UncertainField> fields;
  std::string file;  // where the block was read, for errors at draw time
};

// Reads the block at `json_path` (as the caller names it, e.g.
// "uncertainty"). InputError(file, path, expected) for: unknown keys or
// distributions, not exactly one distribution, LO >= HI, sd <= 0,
// log_uniform with LO <= 0, truncated bounds that hold no probability mass
// in double precision, an empty choice, draws < 0, a bad seed, no
// parameters.
UncertaintyBlock ParseUncertainty(const Json& block, const std::string& file,
                                  const std::string& json_path);

// Checks every field against a resolved spec: the path exists and is a
// number (or a list of numbers: each element is drawn, its own stream);
// a choice's values have the kind of the field. InputError naming the
// block's file and the field's declaration.
void CheckUncertaintyPaths(const UncertaintyBlock& block,
                           const Json& resolved_spec);

// Draw `index` (0-based) as (spec path, value) overrides, in the block's
// order; `resolved_spec` gives the nominal values for "relative" and the
// shape of per-joint arrays (each element its own stream keyed by
// "PATH.I"). Throws CheckUncertaintyPaths' errors.
std::vector<std::pair<std::string, Json>> UncertaintyDraw(
    const UncertaintyBlock& block, const Json& resolved_spec, int64_t index);

// The standard normal's inverse CDF for p in (0, 1) (Acklam's rational
// approximation, one Halley step on erfc): portable arithmetic, relative
// error about 1e-15.
double NormalQuantile(double p);

}  // namespace ortholab
