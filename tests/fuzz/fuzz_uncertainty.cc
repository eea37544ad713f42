// Fuzz target: an `uncertainty` block (experiment/uncertainty.h), read and
// drawn against a fixed resolved spec. Properties: bad input is an
// InputError; an accepted block's draws are finite, inside the bounds of
// bounded distributions, one of a choice's values, and the same when drawn
// again.
#include <cmath>
#include <string>

#include "core/input.h"
#include "experiment/uncertainty.h"
#include "fuzz_util.h"

namespace {
const ortholab::Json& Spec() {
  static const ortholab::Json spec = ortholab::Json::parse(R"({
    "name": "exp", "duration": 2.0,
    "controller": {"type": "mpc", "kd": 800.0, "horizon": 50,
                   "w_q": [100.0, -200.0, 0.0], "qp_solver": "riccati",
                   "output_max_m": [null, 0.5], "gains": {"a": 1e300}},
    "sensors": {"seed": 1, "noise": [{"channel": "q1", "std": 1e-5}]},
    "environment": {"initial": [{"value": 4.0}, {"value": true}]}})");
  return spec;
}

void CheckNumber(const ortholab::UncertainField& f, const ortholab::Json& v) {
  using ortholab::Distribution;
  using ortholab::fuzz::Require;
  Require(v.is_number(), "a numeric draw is a number");
  const double x = v.get<double>();
  Require(std::isfinite(x), "a draw is finite");
  const bool bounded = f.distribution == Distribution::kUniform ||
                       f.distribution == Distribution::kLogUniform ||
                       f.distribution == Distribution::kTruncatedNormal;
  if (bounded && !f.integer)
    Require(x >= f.lo && x <= f.hi, "a bounded draw is inside its bounds");
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ortholab;
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::ExpectOnlyInputErrors([&] {
    const Json doc = ParseJsonText(text, "fuzz_uncertainty.json");
    const UncertaintyBlock b =
        ParseUncertainty(doc, "fuzz_uncertainty.json", "uncertainty");
    CheckUncertaintyPaths(b, Spec());
    for (int64_t index : {int64_t{0}, int64_t{1}, int64_t{1} << 62}) {
      const auto draw = UncertaintyDraw(b, Spec(), index);
      fuzz::Require(draw == UncertaintyDraw(b, Spec(), index),
                    "a draw is the same when drawn again");
      fuzz::Require(draw.size() == b.fields.size(), "one value per field");
      for (size_t i = 0; i < draw.size(); ++i) {
        const UncertainField& f = b.fields[i];
        const Json& v = draw[i].second;
        if (f.distribution == Distribution::kChoice) {
          bool found = false;
          for (const Json& c : f.choices) found |= c == v;
          fuzz::Require(found, "a choice draws one of its values");
        } else if (v.is_array()) {
          for (const Json& x : v) CheckNumber(f, x);
        } else {
          CheckNumber(f, v);
        }
      }
    }
  });
  return 0;
}
