// What a sweep is: axes of values over dotted spec paths, combined as a
// Cartesian grid, paired (zip) lists and seeded random samples. Variants are
// generated one at a time from their index, so 10,000 of them cost no memory.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "experiment/uncertainty.h"

namespace ortholab {

// ParseSweep and AddShellAxis reject sweeps with more variants than this.
inline constexpr int64_t kMaxSweepVariants = 10'000'000;

// One swept path and its values, in order.
struct SweepAxis {
  std::string path;
  std::vector<Json> values;
};

// Random samples of several paths at once: `samples` variants, each path
// drawn independently, uniform in [min, max] or log-uniform (min > 0).
struct RandomParam {
  std::string path;
  double min = 0.0, max = 1.0;
  bool log = false;
  bool integer = false;  // round to the nearest integer (e.g. a horizon)
};
struct RandomSpec {
  std::vector<RandomParam> params;
  int samples = 0;
  uint64_t seed = 1;
};

struct SweepSpec {
  // Cartesian product; the first axis varies slowest.
  std::vector<SweepAxis> grid;
  // Paired: all the same length, one more grid axis.
  std::vector<SweepAxis> zip;
  // One more grid axis of `samples` draws.
  RandomSpec random;
  // The file's `uncertainty` block (no fields: none): the innermost axis,
  // `draws` variants per point of the axes above, each holding draw k of
  // every field (experiment/uncertainty.h), drawn around that point's spec.
  UncertaintyBlock uncertainty;
  // Number of variants: product of grid sizes x zip length x samples x
  // draws (each factor 1 when absent). At least one axis must be present.
  int64_t size() const;
  // Every swept path, in column order: grid axes, zip axes, random params,
  // uncertainty fields.
  std::vector<std::string> paths() const;
};

// One variant's swept values, in paths() order. Index order is nested
// loops: grid axes (first slowest), zip, random samples, then the draws
// (fastest), so variant i is draw i % draws of its grid point. With an
// uncertainty block `resolved_base` is required: the draws' nominal values
// are those of the base with the variant's axis values set (a relative
// draw scales the grid point's value; an axis may set a list whose entries
// are drawn). Throws the block's InputError for a path that point lacks
// (or a draw that is no finite number); with `draw_error`, sets it to the
// error's text instead and gives null for every drawn value: that variant
// is an `error` result, not the end of its sweep.
std::vector<Json> VariantValues(const SweepSpec& spec, int64_t index,
                                const Json& resolved_base = Json(),
                                std::string* draw_error = nullptr);

// Parses the `sweep` object of an experiment (or of a sweep file):
//   {"grid": {"controller.kd": [400, 800] | {"linspace": [a, b, n]} |
//                                 {"logspace": [a, b, n]} | {"values": [...]}},
//    "zip": {same forms, all of one length},
//    "random": {"samples": N, "seed": S,
//               "params": {"controller.xi1": {"uniform": [a, b]} |
//                                            {"loguniform": [a, b]},
//                          ... optional "integer": true}}}
// Errors name `file` and the JSON path (sweep.grid.controller.kd ...): empty
// or reversed ranges (a > b, n < 1; n = 1 needs a == b), log ranges with
// a <= 0, zip lists of unequal length, a path on two axes, unknown keys, no
// axis at all, random without samples >= 1 or params, more than
// kMaxSweepVariants variants.
// Grid axes come in path order (nlohmann::json sorts object keys), not file
// order; shell --grid axes keep their command-line order after them.
// Generated values: the ends are a and b exactly, interior points are rounded
// to 15 significant digits (0.3, not 0.30000000000000004), and integral values
// are JSON integers (50, for a horizon). Random draws are splitmix64, keyed by
// (seed, sample index, param index) only, so the same on every machine and in
// every shard; "integer" rounds them.
SweepSpec ParseSweep(const Json& sweep, const std::string& file,
                     const std::string& path);

// The shell form of one axis: "PATH=A:B:N" (N values from A to B inclusive),
// "PATH=A:B:N:log" (the same, log-spaced), "PATH=v1,v2,..." (explicit; each
// value read as JSON when it parses, else as a string). `origin` names the
// option in errors ("--grid"). Appends to `spec->grid` (or `spec->zip`).
void AddShellAxis(const std::string& text, const std::string& origin, bool zip,
                  SweepSpec* spec);

// Adds an `uncertainty` block (read from `file`, at JSON path "uncertainty")
// to `spec` as its innermost axis (see VariantValues). InputError for the
// block's own errors (ParseUncertainty), a block without `draws`, a path
// already on another axis, more than kMaxSweepVariants variants, and a
// path that is no numeric field of the first variant's spec.
void AddUncertainty(const Json& block, const std::string& file,
                    const Json& resolved_base, SweepSpec* spec);

// Checks every path against the resolved base spec (must exist; numeric
// fields get numbers; swept names pass CheckRunName): InputError naming
// `origin` and the path, listing the keys that exist there.
void ValidateSweepPaths(const SweepSpec& spec, const Json& resolved_base,
                        const std::string& origin);

// A stable id of a variant: 16 hex digits of FNV-1a 64 over the dump of its
// resolved spec (so the id names exactly what ran, on any machine).
std::string VariantId(const Json& resolved_spec);

// The n values of linspace [a, b, n] (log: logspace) exactly as an axis
// holds them (integral values as integers). std::invalid_argument when
// [a, b, n] is not a range.
std::vector<Json> SpacedValues(double a, double b, int64_t n, bool log);

}  // namespace ortholab
