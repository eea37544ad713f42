// The one evaluation of a variant that `sweep` and `tune` share: a spec
// document becomes a run folder named by its id, reused when the folder
// already holds its complete result.
#pragma once

#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "core/json_reader.h"
#include "experiment/spec.h"
#include "plant/plant.h"
#include "report/identity.h"

namespace ortholab {

// Models by file, each loaded once and shared read-only by every run; safe
// to use from several threads.
class ModelCache {
 public:
  // spec.model_path's model; InputError naming the spec's `model` field
  // when it does not load.
  const mjModel* Get(const ExperimentSpec& spec);
  // The files' hashes for the runs' identities, as loaded models are: once
  // per path while this cache lives.
  IdentityCache& identities() { return identities_; }

 private:
  IdentityCache identities_;
  std::mutex mu_;
  std::map<std::string, ModelPtr> models_;
};

struct VariantEvaluation {
  std::string id;       // VariantId of the resolved spec (of `doc` if rejected)
  Json result;          // the folder's result.json
  bool reused = false;  // found complete on disk, not run now
  // Run again although a complete result of its spec was there: why (its
  // identity's differences, report/identity.h); empty otherwise.
  std::vector<std::string> rerun_why;
  bool ok() const { return result.value("status", "error") == "ok"; }
};

// Evaluates the spec document `doc` (its paths relative to `spec_file`) in
// PARENT_DIR/<id>/: returns the folder's result when it is complete for
// this spec and its identity (RunIdentity of the current files,
// report/result.h ReadCompleteRun); else runs it with the model
// from `models` (trace.csv when `trace`), or, when the parser rejects the
// document, writes its `error` result. An InputError from the run (or from
// reading its files for the identity) is an `error` result too. Throws
// std::runtime_error on I/O failure.
VariantEvaluation EvaluateVariant(const Json& doc, const std::string& spec_file,
                                  const std::string& parent_dir,
                                  ModelCache* models, bool trace);

}  // namespace ortholab
