// The merge (MergeSweeps) of sweep/sweep_runner.h.
#include "sweep/sweep_merge.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/input.h"
#include "core/text.h"
#include "report/identity.h"
#include "report/result.h"
#include "report/results_dir.h"
#include "report/results_store.h"
#include "sweep/sweep_plan_io.h"
#include "sweep/sweep_runner.h"

namespace ortholab {

using internal::ExistingPlanIdentity;
using internal::MissingVariants;
using internal::PlanClash;
using internal::PlanPath;
using internal::PlanReader;
using internal::PlanRow;
using internal::ResultPath;

namespace fs = std::filesystem;

// Rows a merge of stores puts per transaction.
constexpr int64_t kMergeRowsPerCommit = 1000;

namespace {

// Refuses results of one merge built from different inputs: every input an
// identity names (a file, a plugin, the build, MuJoCo) has one value across
// all results, and the results of one variant have one identity.
class SameInputs {
 public:
  void Add(const Json& result, const std::string& dir, const std::string& id) {
    const Json identity = result.value("identity", Json());
    if (auto it = variants_.find(id); it != variants_.end()) {
      if (it->second.first != identity) {
        const std::vector<std::string> why =
            IdentityDifferences(it->second.first, identity);
        Refuse(dir, it->second.second, "variant " + id + ": " + why.front());
      }
    } else {
      variants_.emplace(id, std::make_pair(identity, dir));
    }
    if (!identity.is_object()) {
      Input("the identity (a result of an older ortholab has none)", nullptr,
            dir);
      return;
    }
    for (const char* kind : {"files", "plugins"}) {
      const Json& map = identity.value(kind, Json::object());
      if (!map.is_object()) continue;
      for (auto it = map.begin(); it != map.end(); ++it)
        Input((kind[0] == 'p' ? "plugin " : "") + it.key(), *it, dir);
    }
    Input("the ortholab build", identity.value("ortholab", Json()), dir);
    Input("the MuJoCo version", identity.value("mujoco", Json()), dir);
  }

 private:
  void Input(const std::string& name, const Json& value,
             const std::string& dir) {
    auto [it, added] = inputs_.emplace(name, std::make_pair(value, dir));
    if (!added && it->second.first != value)
      Refuse(dir, it->second.second, name + " differs");
  }
  [[noreturn]] static void Refuse(const std::string& dir,
                                  const std::string& other,
                                  const std::string& what) {
    throw InputError(dir, "",
                     "built from different inputs than " + other + " (" + what +
                         "): the shards of one sweep must run on the same "
                         "files and build; rerun the stale one, nothing was "
                         "merged");
  }
  std::map<std::string, std::pair<Json, std::string>> inputs_;    // name
  std::map<std::string, std::pair<Json, std::string>> variants_;  // id
};

std::string WithoutTrailingSlashes(std::string path) {
  while (path.size() > 1 && path.back() == '/') path.pop_back();
  return path;
}

// The merged summary pair written when `summaries` says so for a plan of
// `size` variants, else removed (stale once the merge adds rows).
bool FinishSummary(const std::string& dest, SummaryPolicy summaries,
                   int64_t size) {
  if (!WritesSummaries(summaries, size)) {
    RemoveSummaries(dest);
    return false;
  }
  WriteSweepSummary(dest);
  return true;
}

// Copies the variants `source` picks (input index per plan row, -1: none)
// into `dest`, then the plan and the summary (per `summaries`).
bool WriteMerged(const std::vector<std::string>& inputs,
                 const std::vector<int>& source, const std::string& plan_text,
                 bool plan_present, SummaryPolicy summaries,
                 const std::string& dest) {
  RemoveOrphanTemporaries(dest);
  PlanReader plan(inputs[0]);
  size_t k = 0;
  for (PlanRow row; plan.Next(&row); ++k) {
    if (source[k] < 0) continue;
    CopyRunFolder((fs::path(inputs[source[k]]) / row.id).string(),
                  (fs::path(dest) / row.id).string());
  }
  if (!plan_present) WriteFileAtomic(PlanPath(dest), plan_text);
  return FinishSummary(dest, summaries, static_cast<int64_t>(k));
}

}  // namespace

namespace {

// Every check of a merge of run folders: which input gives each plan row
// (-1: kept in out_dir).
std::vector<int> CheckFolders(const std::vector<std::string>& inputs,
                              const std::string& out_dir) {
  std::vector<int> source;
  std::vector<std::string> missing;
  {
    PlanReader plan(inputs[0]);
    SameInputs same;
    for (PlanRow row; plan.Next(&row);) {
      int from = -1;
      const std::string at_dest = (fs::path(out_dir) / row.id).string();
      const Json kept = ReadCompleteRunById(at_dest, row.id);
      const bool present = !kept.is_null();
      if (present) same.Add(kept, at_dest, row.id);
      for (size_t i = 0; i < inputs.size(); ++i) {
        const std::string dir = (fs::path(inputs[i]) / row.id).string();
        const Json r = ReadCompleteRunById(dir, row.id);
        if (r.is_null()) continue;
        same.Add(r, dir, row.id);
        if (!present && from < 0) from = static_cast<int>(i);
      }
      if (!present && from < 0) missing.push_back(row.id);
      source.push_back(from);
    }
  }
  if (!missing.empty())
    MissingVariants(out_dir, missing,
                    "run the missing shards first; nothing was merged");
  return source;
}

// What a merge of shard stores takes from where: the first store's meta
// and, per plan index, the input holding it (-1: kept in out_dir).
struct StoreSources {
  std::map<std::string, std::string> meta;
  std::vector<int32_t> source;
};

std::string MetaValue(const std::map<std::string, std::string>& meta,
                      const char* key) {
  auto it = meta.find(key);
  return it == meta.end() ? std::string() : it->second;
}

std::string StorePathOf(const std::string& dir) {
  return (fs::path(dir) / kStoreFileName).string();
}

// Every check of a merge of shard stores, before anything is written: one
// plan (meta plan_identity, plan_size, paths) in every store and in
// out_dir's, every row verified (report/results_dir.h), results built from
// the same inputs (SameInputs), a row of every plan index somewhere. Reads
// each store's rows once; memory: an int per plan index and SameInputs'.
StoreSources CheckStores(const std::vector<std::string>& inputs,
                         const std::string& out_dir) {
  StoreSources in;
  for (const std::string& dir : inputs) {
    if (!ResultsStore::Exists(dir))
      throw InputError(dir, "",
                       "no results store (" + std::string(kStoreFileName) +
                           "), unlike the other shards: merge shards of one "
                           "sweep run by one ortholab version");
  }
  in.meta = ResultsStore::OpenReadOnly(inputs[0]).Meta();
  int64_t size = -1;
  try {
    size = std::stoll(MetaValue(in.meta, "plan_size"));
  } catch (const std::exception&) {
  }
  if (size < 0)
    throw InputError(StorePathOf(inputs[0]), "meta.plan_size",
                     "expected the plan's variant count, got " +
                         QuoteForMessage(MetaValue(in.meta, "plan_size")));
  for (const std::string& dir : inputs) {
    const std::map<std::string, std::string> meta =
        ResultsStore::OpenReadOnly(dir).Meta();
    for (const char* key : {"plan_identity", "plan_size", "paths"}) {
      if (MetaValue(meta, key) != MetaValue(in.meta, key))
        throw InputError(StorePathOf(dir), std::string("meta.") + key,
                         "a store of another sweep than " +
                             StorePathOf(inputs[0]) +
                             " (the shards of one sweep share one plan); "
                             "nothing was merged");
    }
  }
  in.source.assign(static_cast<size_t>(size), -1);
  std::vector<bool> kept(static_cast<size_t>(size), false);
  SameInputs same;
  // Each row's plan index, checked to be in the plan.
  auto index_of = [size](const std::string& dir, const StoredRun& row) {
    if (row.index < 0 || row.index >= size)
      throw InputError(
          StorePathOf(dir), "runs.idx",
          "variant " + row.id + " at index " + std::to_string(row.index) +
              " is outside the plan of " + std::to_string(size) + " variants");
    return static_cast<size_t>(row.index);
  };
  auto where = [](const std::string& dir, const StoredRun& row) {
    return StorePathOf(dir) + " (variant " + row.id + ")";
  };
  if (ResultsStore::Exists(out_dir)) {
    // A row kept in out_dir only when it verifies with its trace's checksum
    // (as a kept run folder): else the inputs' copy replaces it.
    const ResultsStore dest = ResultsStore::OpenReadOnly(out_dir);
    if (MetaValue(dest.Meta(), "plan_identity") !=
        MetaValue(in.meta, "plan_identity"))
      PlanClash(out_dir, false);
    VerifyOptions full;
    full.trace_checksum = true;
    dest.ForEach([&](const StoredRun& row) {
      Json result;
      std::string why;
      if (!VerifyResultText(row.result, (fs::path(out_dir) / row.id).string(),
                            &result, &why, full) ||
          result.value("spec_fnv1a64", Json()) != row.id)
        return;
      kept[index_of(out_dir, row)] = true;
      same.Add(result, where(out_dir, row), row.id);
    });
  }
  for (size_t i = 0; i < inputs.size(); ++i) {
    ForEachVerifiedStoreRun(inputs[i], {},
                            [&](const StoredRun& row, Json&& result) {
                              const size_t k = index_of(inputs[i], row);
                              same.Add(result, where(inputs[i], row), row.id);
                              if (!kept[k] && in.source[k] < 0)
                                in.source[k] = static_cast<int32_t>(i);
                            });
  }
  std::vector<std::string> missing;
  for (size_t k = 0; k < in.source.size(); ++k) {
    if (!kept[k] && in.source[k] < 0)
      missing.push_back("plan index " + std::to_string(k));
  }
  if (!missing.empty())
    MissingVariants(out_dir, missing,
                    "run the missing shards first; nothing was merged");
  return in;
}

// The rows `in` picks into dest's store (with their variant folders: a
// trace, or today's run folder with --layout folders), then the plan and
// the summary (per `summaries`).
bool WriteMergedStores(const std::vector<std::string>& inputs,
                       const StoreSources& in, const std::string& plan_text,
                       bool plan_present, SummaryPolicy summaries,
                       const std::string& dest) {
  RemoveOrphanTemporaries(dest);
  {
    Json meta = Json::object();
    for (const auto& [key, value] : in.meta) {
      if (key != "store_schema" && key != "result_schema") meta[key] = value;
    }
    meta["shard"] = "0/1";
    ResultsStore out = ResultsStore::OpenForWriting(dest, meta);
    for (size_t i = 0; i < inputs.size(); ++i) {
      ResultsStore::OpenReadOnly(inputs[i]).ForEach([&](const StoredRun& run) {
        if (in.source[static_cast<size_t>(run.index)] !=
            static_cast<int32_t>(i))
          return;
        const std::string from = (fs::path(inputs[i]) / run.id).string();
        const std::string to = (fs::path(dest) / run.id).string();
        std::error_code ec;
        if (fs::is_regular_file(ResultPath(inputs[i], run.id), ec))
          CopyRunFolder(from, to);
        else if (run.folder)
          CopyRunTrace(Json::parse(run.result), from, to);
        out.Put(run);
        if (out.pending() >= kMergeRowsPerCommit) out.Commit();
      });
    }
    out.Commit();
  }
  if (!plan_present) WriteFileAtomic(PlanPath(dest), plan_text);
  return FinishSummary(dest, summaries, static_cast<int64_t>(in.source.size()));
}

// The staging folders (PREFIX + 6 characters of mkdtemp) of earlier merges
// into the same folder that were killed before their rename: hidden, so no
// reader lists them, and removed here so they do not pile up.
void RemoveStaleStaging(const fs::path& parent, const std::string& prefix) {
  std::error_code ec;
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end;
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() != prefix.size() + 6 || name.rfind(prefix, 0) != 0 ||
        !it->is_directory(ec) || it->is_symlink(ec))
      continue;
    std::error_code rm;
    fs::remove_all(it->path(), rm);
    if (rm)
      throw std::runtime_error("cannot remove the stale " +
                               it->path().string() + ": " + rm.message());
  }
}

}  // namespace

void MergeSweeps(const std::vector<std::string>& inputs,
                 const std::string& out_dir) {
  MergeSweeps(inputs, out_dir, SummaryPolicy::kAuto);
}

bool MergeSweeps(const std::vector<std::string>& inputs,
                 const std::string& out_dir_arg, SummaryPolicy summaries) {
  if (inputs.empty())
    throw InputError("", "merge", "expected at least one input folder");
  const std::string out_dir = WithoutTrailingSlashes(out_dir_arg);
  // Every check before anything is written: one plan, a complete result of
  // every variant somewhere.
  const std::string plan_text = ReadTextFile(PlanPath(inputs[0]));
  PlanReader(inputs[0]).head();  // throws when it is not a plan
  const std::string identity = ExistingPlanIdentity(inputs[0]).value_or("");
  for (size_t i = 1; i < inputs.size(); ++i) {
    ReadTextFile(PlanPath(inputs[i]));  // a missing plan names its file
    if (ExistingPlanIdentity(inputs[i]).value_or("") != identity) {
      throw InputError(PlanPath(inputs[i]), "",
                       "a different sweep than " + PlanPath(inputs[0]) +
                           " (the shards of one sweep share one plan)");
    }
  }
  const std::optional<std::string> dest_plan = ExistingPlanIdentity(out_dir);
  if (dest_plan && *dest_plan != identity) PlanClash(out_dir, false);
  // Shard stores (a sweep with a results store) or run folders (a sweep
  // of --layout folders by an older ortholab, or one without a store).
  std::function<bool(const std::string&, bool)> write;
  if (std::any_of(inputs.begin(), inputs.end(), ResultsStore::Exists)) {
    auto stores = std::make_shared<StoreSources>(CheckStores(inputs, out_dir));
    write = [&inputs, &plan_text, stores, summaries](const std::string& dest,
                                                     bool plan_present) {
      return WriteMergedStores(inputs, *stores, plan_text, plan_present,
                               summaries, dest);
    };
  } else {
    auto source =
        std::make_shared<std::vector<int>>(CheckFolders(inputs, out_dir));
    write = [&inputs, &plan_text, source, summaries](const std::string& dest,
                                                     bool plan_present) {
      return WriteMerged(inputs, *source, plan_text, plan_present, summaries,
                         dest);
    };
  }
  std::error_code ec;
  if (fs::exists(fs::symlink_status(out_dir, ec))) {
    // Into an existing folder (or in place): only complete run folders are
    // added, each in the run-folder order, then the plan and the summary.
    return write(out_dir, dest_plan.has_value());
  }
  // Into a new folder: built beside it and renamed into place at the end,
  // so a failed merge leaves nothing.
  fs::path parent = fs::path(out_dir).parent_path();
  if (parent.empty()) parent = ".";
  fs::create_directories(parent, ec);
  if (ec)
    throw std::runtime_error("cannot create " + parent.string() + ": " +
                             ec.message());
  const std::string prefix =
      "." + fs::path(out_dir).filename().string() + ".merge.";
  RemoveStaleStaging(parent, prefix);
  std::string staging = (parent / (prefix + "XXXXXX")).string();
  if (::mkdtemp(staging.data()) == nullptr)
    throw std::runtime_error("cannot create a folder in " + parent.string() +
                             ": " + std::strerror(errno));
  // mkdtemp makes it 0700; a merged folder gets the mode mkdir would give.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::chmod(staging.c_str(), 0777 & ~mask);
  try {
    const bool summarised = write(staging, false);
    if (std::rename(staging.c_str(), out_dir.c_str()) != 0)
      throw std::runtime_error("cannot rename into " + out_dir + ": " +
                               std::strerror(errno));
    return summarised;
  } catch (...) {
    fs::remove_all(staging, ec);
    throw;
  }
}

}  // namespace ortholab
