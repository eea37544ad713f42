// A hand-made result.json that readers accept: the checksums the run-folder
// writer adds (report/result.h), for tests of tables, checks and reports
// that need no real run.
#pragma once

#include <filesystem>
#include <string>

#include "core/files.h"
#include "report/result.h"
#include "test_util.h"

namespace ortholab::testing {

// `result` with a "spec" (when it has none: {"name": its experiment}),
// spec_fnv1a64 and content_fnv1a64 set.
inline Json SealResult(Json result) {
  if (!result.contains("spec"))
    result["spec"] = {{"name", result.value("experiment", "")}};
  result["spec_fnv1a64"] = SpecChecksum(result["spec"]);
  result.erase("content_fnv1a64");
  result["content_fnv1a64"] = ResultContentChecksum(result);
  return result;
}

// Writes SealResult(result) to DIR/result.json; returns the file.
inline std::string WriteSealedResult(const std::string& dir,
                                     const Json& result) {
  std::filesystem::create_directories(dir);
  const std::string file =
      (std::filesystem::path(dir) / "result.json").string();
  std::ofstream(file, std::ios::binary) << DumpJson(SealResult(result));
  return file;
}

}  // namespace ortholab::testing
