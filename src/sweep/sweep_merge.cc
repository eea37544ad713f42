// The merge (MergeSweeps) of sweep/sweep_runner.h.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/input.h"
#include "report/identity.h"
#include "report/result.h"
#include "report/results_dir.h"
#include "sweep/sweep_plan_io.h"
#include "sweep/sweep_runner.h"

namespace ortholab {

using internal::ExistingPlanIdentity;
using internal::MissingVariants;
using internal::PlanClash;
using internal::PlanPath;
using internal::PlanReader;
using internal::PlanRow;

namespace fs = std::filesystem;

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

// Copies the variants `source` picks (input index per plan row, -1: none)
// into `dest`, then the plan and the summary.
void WriteMerged(const std::vector<std::string>& inputs,
                 const std::vector<int>& source, const std::string& plan_text,
                 bool plan_present, const std::string& dest) {
  RemoveOrphanTemporaries(dest);
  PlanReader plan(inputs[0]);
  size_t k = 0;
  for (PlanRow row; plan.Next(&row); ++k) {
    if (source[k] < 0) continue;
    CopyRunFolder((fs::path(inputs[source[k]]) / row.id).string(),
                  (fs::path(dest) / row.id).string());
  }
  if (!plan_present) WriteFileAtomic(PlanPath(dest), plan_text);
  WriteSweepSummary(dest);
}

}  // namespace

namespace {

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
                 const std::string& out_dir_arg) {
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

  std::error_code ec;
  if (fs::exists(fs::symlink_status(out_dir, ec))) {
    // Into an existing folder (or in place): only complete run folders are
    // added, each in the run-folder order, then the plan and the summary.
    WriteMerged(inputs, source, plan_text, dest_plan.has_value(), out_dir);
    return;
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
    WriteMerged(inputs, source, plan_text, false, staging);
    if (std::rename(staging.c_str(), out_dir.c_str()) != 0)
      throw std::runtime_error("cannot rename into " + out_dir + ": " +
                               std::strerror(errno));
  } catch (...) {
    fs::remove_all(staging, ec);
    throw;
  }
}

}  // namespace ortholab
