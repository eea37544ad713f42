// Fuzz target: an experiment spec with --set overrides, read as `run` reads
// it. The bytes up to a line "#set" are the spec file; each later line is one
// PATH=VALUE override (at most 8). Properties: bad input is an InputError;
// an accepted spec's resolved form parses again to itself.
#include <sstream>
#include <string>
#include <vector>

#include "experiment/spec.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ortholab;
  fuzz::CopyShippedExperiments();
  std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> sets;
  size_t cut = text.find("\n#set\n");
  if (cut != std::string::npos) {
    std::istringstream lines(text.substr(cut + 6));
    std::string line;
    while (sets.size() < 8 && std::getline(lines, line)) sets.push_back(line);
    text.resize(cut);
  }
  const std::string path = fuzz::WriteInput(
      "experiments/paper_a/fuzz_spec.json",
      reinterpret_cast<const uint8_t*>(text.data()), text.size());
  fuzz::ExpectOnlyInputErrors([&] {
    ExperimentSpec spec = LoadExperiment(path, sets);
    const Json resolved = ExperimentToJson(spec);
    ExperimentSpec again = ParseExperiment(resolved, path);
    fuzz::Require(ExperimentToJson(again) == resolved,
                  "the resolved spec parses to itself");
  });
  return 0;
}
