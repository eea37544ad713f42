// Fuzz target: a result.json as `table`, `check` and `report` read it back
// (CollectResults, then the table of every default metric and a few dotted
// keys). Property: a malformed result is an InputError naming it.
#include <string>
#include <vector>

#include "fuzz_util.h"
#include "report/results_dir.h"
#include "report/table.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ortholab;
  fuzz::WriteInput("results/run/result.json", data, size);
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
  });
  return 0;
}
