// Fuzz target: CSV, as a trace (`metrics`, report) and as a reference signal
// (a spec's {"type": "csv"}). Properties: a malformed trace is a
// std::runtime_error (the documented error of ReadTraceCsv); a reference is
// an InputError or loads, and a loaded reference is finite everywhere.
#include <cmath>
#include <sstream>
#include <string>

#include "experiment/signal.h"
#include "fuzz_util.h"
#include "metrics/trace_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ortholab;
  std::string text(reinterpret_cast<const char*>(data), size);
  try {
    std::istringstream in(text);
    TraceTable table = ParseTraceCsv(in, "fuzz.csv");
    fuzz::Require(!table.columns.empty(), "a loaded trace has columns");
    for (const auto& col : table.values)
      fuzz::Require(static_cast<int>(col.size()) == table.Rows(),
                    "every column has every row");
  } catch (const std::runtime_error&) {
  }

  fuzz::WriteInput("ref.csv", data, size);
  const Json doc = {{"type", "csv"}, {"file", "ref.csv"}, {"column", "y"}};
  fuzz::ExpectOnlyInputErrors([&] {
    JsonReader r(doc, "fuzz_spec.json", "reference");
    SignalSpec s = ParseSignal(r, fuzz::ScratchDir());
    for (size_t i = 0; i < s.times_s.size() && i < 64; ++i) {
      fuzz::Require(std::isfinite(EvaluateSignal(s, s.times_s[i])),
                    "a loaded reference is finite at its samples");
    }
    fuzz::Require(std::isfinite(EvaluateSignal(s, 1e9)),
                  "a loaded reference is finite past its end");
  });
  return 0;
}
