// Fuzz target: a result.json as `table`, `check` and `report` read it back
// (CollectResults, then the table of every default metric and a few dotted
// keys). Property: a malformed or unverified result is an InputError naming
// it.
//
// So that mutations reach past the checksum, an input whose first byte is
// odd is sealed by the harness when it parses as a JSON object: its
// spec_fnv1a64 and content_fnv1a64 are computed (a "spec" added when it has
// none), and when its second byte is odd too it names a trace.csv made of
// the input's bytes ({"bytes", "fnv1a64"}), which is then changed by one
// byte in every other such input. Properties of a sealed input: a verified
// record equals the sealed document; a changed trace is refused when traces
// are verified.
#include <string>
#include <vector>

#include "core/files.h"
#include "core/input.h"
#include "fuzz_util.h"
#include "report/result.h"
#include "report/results_dir.h"
#include "report/table.h"

namespace {

using ortholab::Json;

// The sealed document of `text`, or null when it is not a JSON object.
Json Seal(const std::string& text, bool with_trace, const std::string& trace) {
  Json doc;
  try {
    doc = ortholab::ParseJsonText(text, "fuzz");
  } catch (const ortholab::InputError&) {
    return nullptr;
  }
  if (!doc.is_object()) return nullptr;
  if (!doc.contains("spec")) doc["spec"] = Json::object();
  doc["spec_fnv1a64"] = ortholab::SpecChecksum(doc["spec"]);
  doc.erase("trace_csv");
  if (with_trace)
    doc["trace_csv"] = {{"bytes", trace.size()},
                        {"fnv1a64", ortholab::Fnv1a64Hex(trace)}};
  doc.erase("content_fnv1a64");
  doc["content_fnv1a64"] = ortholab::ResultContentChecksum(doc);
  return doc;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ortholab;
  const std::string text(reinterpret_cast<const char*>(data), size);
  const bool seal = size > 0 && (data[0] & 1);
  const bool with_trace = seal && size > 1 && (data[1] & 1);
  const bool change_trace = with_trace && size > 2 && (data[2] & 1);
  const std::string dir = fuzz::ScratchDir() + "/results/run";
  std::error_code ec;
  std::filesystem::remove(dir + "/trace.csv", ec);
  Json sealed = seal ? Seal(text, with_trace, text) : Json(nullptr);
  if (sealed.is_null()) {
    fuzz::WriteInput("results/run/result.json", data, size);
  } else {
    const std::string out = DumpJson(sealed);
    fuzz::WriteInput("results/run/result.json",
                     reinterpret_cast<const uint8_t*>(out.data()), out.size());
    if (with_trace) {
      std::string trace = text;
      if (change_trace) trace[trace.size() - 1] ^= 1;
      fuzz::WriteInput("results/run/trace.csv",
                       reinterpret_cast<const uint8_t*>(trace.data()),
                       trace.size());
    }
  }
  fuzz::ExpectOnlyInputErrors([&] {
    std::vector<ResultRecord> records =
        CollectResults({fuzz::ScratchDir() + "/results"});
    for (const char* key : {"ah", "windows.after_step.ah", "stats.0",
                            "spec.controller.kd", "status"}) {
      for (const auto& r : records) FindResultValue(r.result, key);
    }
    for (TableFormat f :
         {TableFormat::kMarkdown, TableFormat::kCsv, TableFormat::kLatex})
      ResultsTable(records, {}, f);
    // What was accepted is exactly what the harness sealed.
    if (!sealed.is_null() && records.size() == 1 && records[0].result != sealed)
      std::abort();
  });
  if (change_trace && !sealed.is_null()) {
    CollectOptions traces;
    traces.verify_traces = true;
    try {
      CollectResults({fuzz::ScratchDir() + "/results"}, traces);
      std::abort();  // a changed trace was believed
    } catch (const InputError&) {
    }
  }
  return 0;
}
