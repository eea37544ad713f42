#include "report/summary_folder.h"

#include <stdlib.h>

#include <filesystem>
#include <map>

#include "core/error.h"
#include "core/files.h"
#include "report/results_store.h"

namespace ortholab {

namespace fs = std::filesystem;

bool IsStoreOnlySweep(const std::string& dir) {
  std::error_code ec;
  return !fs::is_regular_file(fs::path(dir) / "summary.json", ec) &&
         fs::is_regular_file(fs::path(dir) / "sweep.json", ec) &&
         ResultsStore::Exists(dir);
}

SummaryFolder::SummaryFolder(const std::string& dir, const SummaryWriter& write)
    : path_(dir) {
  if (!IsStoreOnlySweep(dir)) return;
  ORTHOLAB_CHECK(static_cast<bool>(write),
                 "a store-only sweep's summary needs its writer");
  {
    const ResultsStore store = ResultsStore::OpenReadOnly(dir);
    const std::map<std::string, std::string> meta = store.Meta();
    auto size = meta.find("plan_size");
    // A shard's store, or a sweep still running or killed: no summary yet,
    // its rows are read as runs. A tampered row (its params, status,
    // metrics) is refused here; a complete store's rows are verified by
    // the writer before it exports them (SummaryWriter), once.
    if (size == meta.end() || store.Count() < std::stoll(size->second)) {
      store.VerifyRows();
      return;
    }
  }
  std::string tmp =
      (fs::temp_directory_path() / "ortholab-summary-XXXXXX").string();
  if (::mkdtemp(tmp.data()) == nullptr)
    throw WriteError("cannot create a temporary folder for the summary");
  temporary_ = tmp;
  try {
    write(dir, tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(temporary_, ec);
    throw;
  }
  path_ = tmp;
}

SummaryFolder::~SummaryFolder() {
  std::error_code ec;
  if (!temporary_.empty()) fs::remove_all(temporary_, ec);
}

bool SummaryFolder::has_summary() const {
  std::error_code ec;
  return fs::is_regular_file(fs::path(path_) / "summary.json", ec);
}

}  // namespace ortholab
