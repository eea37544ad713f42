#include "sweep/evaluate.h"

#include <filesystem>
#include <optional>

#include "core/error.h"
#include "experiment/runner.h"
#include "report/result.h"
#include "sweep/sweep_spec.h"

namespace ortholab {

const mjModel* ModelCache::Get(const ExperimentSpec& spec) {
  std::lock_guard<std::mutex> lock(mu_);
  ModelPtr& m = models_[spec.model_path];
  if (!m) m = LoadExperimentModel(spec);
  return m.get();
}

VariantEvaluation EvaluateVariant(const Json& doc, const std::string& spec_file,
                                  const std::string& parent_dir,
                                  ModelCache* models, bool trace) {
  ExperimentSpec spec;
  Json resolved;
  std::optional<InputError> rejected;
  try {
    spec = ParseExperiment(doc, spec_file);
    resolved = ExperimentToJson(spec);
  } catch (const InputError& e) {
    rejected = e;
    resolved = doc;
  }
  // The identity of the files now; a file that cannot be read (an include
  // gone) makes the variant an `error` result, as a model that does not load.
  Json identity;
  if (!rejected) {
    try {
      identity = RunIdentity(spec, &models->identities());
    } catch (const InputError& e) {
      rejected = e;
    }
  }
  if (identity.is_null()) identity = BuildIdentity();
  VariantEvaluation ev;
  ev.id = VariantId(resolved);
  const std::string dir = (std::filesystem::path(parent_dir) / ev.id).string();
  ev.result = ReadCompleteRun(dir, resolved, identity, &ev.rerun_why);
  if (!ev.result.is_null()) {
    ev.reused = true;
  } else if (rejected) {
    // A document whose values the spec rejects is a result, not an abort.
    ev.result = WriteRejectedRun(dir, resolved, rejected->what(), identity);
  } else {
    RunFolderOptions fo;
    fo.trace = trace;
    fo.input_errors_are_results = true;
    fo.identity = identity;
    ev.result = RunIntoFolder(
        dir, spec, [&]() { return models->Get(spec); }, fo);
  }
  return ev;
}

}  // namespace ortholab
