// File helpers with the guarantees results need: a result file is either
// absent or complete (written under a temporary name, then renamed).
#pragma once

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "core/input.h"

namespace ortholab {

// Writes `content` to `path` atomically: PATH.tmp.<pid>.<n>, then rename,
// so a reader (or a rerun after kill -9) sees the old file, no file, or the
// whole new one. Not fsynced: an OS crash may lose it. Throws
// std::runtime_error on failure (the temporary is removed).
void WriteFileAtomic(const std::string& path, const std::string& content);

// The same for content too large to build in memory: stream into stream(),
// then Commit(). Destroyed without Commit(), it removes the temporary.
class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(const std::string& path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  std::ostream& stream() { return out_; }
  void Commit();  // throws std::runtime_error

 private:
  std::string path_, tmp_;
  std::ofstream out_;
  bool committed_ = false;
};

// True when an executable named `program` is in a folder of $PATH.
bool ProgramOnPath(const std::string& program);

// JSON with two-space indent and a final newline; keys sorted (nlohmann's
// default object is ordered by key), so equal documents give equal bytes.
std::string DumpJson(const nlohmann::json& doc);

}  // namespace ortholab
