// `ortholab fit`: a claims file (papers/verdict.h) becomes the targets of a
// fit (sweep/fit.h).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "app/commands.h"
#include "core/error.h"
#include "core/input.h"
#include "core/text.h"
#include "papers/verdict.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

// Spec name -> the files under `dir` (recursively, sorted) whose top-level
// "name" is it. Files that are not JSON objects with a name are passed over.
std::map<std::string, std::vector<std::string>> ExperimentFiles(
    const fs::path& dir) {
  std::vector<std::string> files;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end;
       it.increment(ec)) {
    if (it->is_regular_file(ec) && it->path().extension() == ".json")
      files.push_back(it->path().string());
  }
  std::sort(files.begin(), files.end());
  std::map<std::string, std::vector<std::string>> by_name;
  for (const auto& f : files) {
    Json doc;
    try {
      doc = ReadJsonFile(f);
    } catch (const std::exception&) {
      continue;
    }
    if (doc.is_object() && doc.contains("name") && doc["name"].is_string())
      by_name[doc["name"].get<std::string>()].push_back(f);
  }
  return by_name;
}

}  // namespace

FitOptions FitOptionsFromClaims(const FitCommandOptions& o) {
  const std::string& file = o.claims_file;
  const ClaimTargets claims = ReadClaimTargets(file);
  FitOptions f = o.fit;
  f.claims_file = file;
  const std::set<std::string> relations(claims.relations.begin(),
                                        claims.relations.end());
  std::set<std::string> holdouts;
  for (const auto& id : o.holdouts) {
    if (std::find(claims.ids.begin(), claims.ids.end(), id) ==
        claims.ids.end()) {
      std::string ids;
      for (const auto& c : claims.ids) ids += (ids.empty() ? "" : ", ") + c;
      throw InputError("--holdout", id,
                       "no claim with this id in " + file +
                           " (claims: " + ShortForMessage(ids) + ")");
    }
    if (relations.count(id))
      throw InputError("--holdout", id,
                       "a less_than/greater_than relation, which fit does not "
                       "use: expected a claim with a paper number");
    holdouts.insert(id);
  }
  for (const auto& id : claims.relations)
    f.skipped.push_back({id, "a relation to another run: no number to fit"});

  const fs::path dir = fs::path(file).parent_path();
  const auto by_name = ExperimentFiles(dir.empty() ? fs::path(".") : dir);
  for (const ClaimTarget& c : claims.targets) {
    auto it = by_name.find(c.experiment);
    if (it == by_name.end())
      throw InputError(file, c.json_path + ".experiment",
                       "no experiment named '" + c.experiment +
                           "' beside the claims file (expected a *.json "
                           "under " +
                           (dir.empty() ? std::string(".") : dir.string()) +
                           " with \"name\": \"" + c.experiment + "\")");
    if (it->second.size() > 1)
      throw InputError(file, c.json_path + ".experiment",
                       "two experiments are named '" + c.experiment +
                           "': " + it->second[0] + " and " + it->second[1]);
    f.experiments[c.experiment] = it->second.front();
    FitTarget t;
    t.id = c.id;
    t.protocol = c.protocol;
    t.experiment = c.experiment;
    t.metric = c.metric;
    t.compare = c.compare;
    t.paper = c.paper;
    t.tolerance = c.band;
    t.residual = [c](double ours) { return ClaimResidual(c, ours); };
    t.holdout = holdouts.count(c.id) > 0;
    f.targets.push_back(std::move(t));
  }
  if (f.targets.empty())
    throw InputError(file, "claims",
                     "expected at least one claim with a paper number");
  return f;
}

int CommandFit(const FitCommandOptions& o) {
  FitOptions f = FitOptionsFromClaims(o);
  f.progress = !o.quiet;
  const FitOutcome out = RunFit(f);
  std::printf("%s", FitSummary(out, f.out_dir).c_str());
  return kExitOk;
}

}  // namespace ortholab
