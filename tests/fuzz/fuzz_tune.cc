// Fuzz target: a tune file (`ortholab tune TUNE.json`), and each of its
// lines as an objective and as a constraint. Property: bad input is an
// InputError; what parses has finite numbers and a positive tolerance.
#include <cmath>
#include <sstream>
#include <string>

#include "fuzz_util.h"
#include "sweep/tune.h"

namespace {
void CheckTerms(const std::vector<ortholab::ObjectiveTerm>& terms) {
  for (const auto& t : terms) {
    ortholab::fuzz::Require(!t.key.empty(), "a term has a key");
    ortholab::fuzz::Require(std::isfinite(t.weight) &&
                                std::isfinite(t.target) && t.scale > 0 &&
                                std::isfinite(t.scale),
                            "a term's numbers are finite, its TOL > 0");
    ortholab::TermValue(t, 1.5);  // may overflow; tune scores that a failure
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ortholab;
  const std::string path = fuzz::WriteInput("tune.json", data, size);
  fuzz::ExpectOnlyInputErrors([&] { ReadTuneFile(path); });
  std::istringstream lines(
      std::string(reinterpret_cast<const char*>(data), size));
  for (std::string line; std::getline(lines, line);) {
    fuzz::ExpectOnlyInputErrors([&] { CheckTerms(ParseObjective(line)); });
    fuzz::ExpectOnlyInputErrors([&] {
      const TuneConstraint c = ParseTuneConstraint(line);
      fuzz::Require(std::isfinite(c.bound), "a bound is finite");
      fuzz::Require(IsTuneAggregate(c.aggregate), "a known aggregate");
      CheckTerms(c.terms);
    });
  }
  return 0;
}
