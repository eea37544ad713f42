// Fuzz target: a sweep file with shell axes, read as `sweep` reads it. The
// bytes up to a line "#args" are the sweep file; each later line is
// "grid AXIS", "zip AXIS" or "set PATH=VALUE" (at most 8). Every accepted
// plan's first variants are built and parsed as the sweep runner does.
// Property: bad input is an InputError.
#include <sstream>
#include <string>
#include <vector>

#include "experiment/spec.h"
#include "fuzz_util.h"
#include "sweep/sweep_runner.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ortholab;
  fuzz::CopyShippedExperiments();
  std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> grid, zip, sets;
  size_t cut = text.find("\n#args\n");
  if (cut != std::string::npos) {
    std::istringstream lines(text.substr(cut + 7));
    std::string line;
    for (int n = 0; n < 8 && std::getline(lines, line); ++n) {
      if (line.rfind("grid ", 0) == 0) grid.push_back(line.substr(5));
      if (line.rfind("zip ", 0) == 0) zip.push_back(line.substr(4));
      if (line.rfind("set ", 0) == 0) sets.push_back(line.substr(4));
    }
    text.resize(cut);
  }
  const std::string path = fuzz::WriteInput(
      "experiments/paper_b/fuzz_sweep.json",
      reinterpret_cast<const uint8_t*>(text.data()), text.size());
  fuzz::ExpectOnlyInputErrors([&] {
    SweepPlan plan = LoadSweepPlan(path, grid, zip, sets);
    const int64_t n = plan.sweep.size();
    for (int64_t i = 0; i < n && i < 3; ++i) {
      Json doc = VariantDocument(plan, i);
      ParseExperiment(doc, path);
    }
  });
  return 0;
}
