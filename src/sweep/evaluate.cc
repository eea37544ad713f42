#include "sweep/evaluate.h"

#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <utility>

#include "core/error.h"
#include "core/files.h"
#include "experiment/runner.h"
#include "report/identity.h"
#include "report/result.h"
#include "sweep/sweep_spec.h"

namespace ortholab {

const mjModel* ModelCache::Get(const ExperimentSpec& spec) {
  std::lock_guard<std::mutex> lock(mu_);
  ModelPtr& m = models_[spec.model_path];
  if (!m) m = LoadExperimentModel(spec);
  return m.get();
}

namespace {

// CheckVariant without the lookup; *spec (if given) the parsed spec when
// it parses.
VariantCheck Resolve(const Json& doc, const std::string& spec_file,
                     const std::string& parent_dir, IdentityCache* identities,
                     std::optional<ExperimentSpec>* parsed) {
  VariantCheck c;
  try {
    ExperimentSpec spec = ParseExperiment(doc, spec_file);
    c.resolved = ExperimentToJson(spec);
    // A file that cannot be read (an include gone) makes the variant an
    // `error` result, as a model that does not load.
    c.identity = RunIdentity(spec, identities);
    if (parsed != nullptr) *parsed = std::move(spec);
  } catch (const InputError& e) {
    c.rejected = e.what();
    if (c.resolved.is_null()) c.resolved = doc;
  }
  if (c.identity.is_null()) c.identity = BuildIdentity();
  c.id = VariantId(c.resolved);
  c.dir = (std::filesystem::path(parent_dir) / c.id).string();
  return c;
}

}  // namespace

VariantCheck CheckVariant(const Json& doc, const std::string& spec_file,
                          const std::string& parent_dir, bool retry_failed,
                          IdentityCache* identities,
                          const ResultsStore* store) {
  VariantCheck c = Resolve(doc, spec_file, parent_dir, identities, nullptr);
  if (store != nullptr) {
    if (std::optional<StoredRun> row = store->FindById(c.id)) {
      c.reusable = ReadCompleteRunText(row->result, c.dir, c.resolved,
                                       c.identity, &c.rerun_why);
      if (!c.reusable.is_null()) c.stored = std::move(row);
    }
  }
  if (c.reusable.is_null() && c.rerun_why.empty())
    c.reusable = ReadCompleteRun(c.dir, c.resolved, c.identity, &c.rerun_why);
  if (retry_failed && !c.reusable.is_null() &&
      c.reusable.value("status", "") != "ok") {
    c.reusable = nullptr;
    c.stored.reset();
  }
  return c;
}

VariantRun ResolveAndRun(const Json& doc, const std::string& spec_file,
                         const std::string& parent_dir, ModelCache* models,
                         bool trace, bool write_folder) {
  VariantRun v;
  std::optional<ExperimentSpec> spec;
  v.check = Resolve(doc, spec_file, parent_dir, &models->identities(), &spec);
  const VariantCheck& c = v.check;
  v.folder = write_folder || trace;
  if (c.rejected) {
    v.folder = write_folder;
    v.result = WriteRejectedRun(v.folder ? c.dir : "", c.resolved, *c.rejected,
                                c.identity, &v.texts);
    return v;
  }
  RunFolderOptions fo;
  fo.trace = trace;
  fo.write_folder = v.folder;
  fo.input_errors_are_results = true;
  fo.identity = c.identity;
  fo.plants = models->plants();
  v.result = RunIntoFolder(
      c.dir, *spec, [&]() { return models->Get(*spec); }, fo, &v.texts);
  return v;
}

Json RunVariant(const Json& doc, const std::string& spec_file,
                const std::string& dir, ModelCache* models, bool trace,
                bool input_errors_are_results) {
  const ExperimentSpec spec = ParseExperiment(doc, spec_file);
  RunFolderOptions fo;
  fo.trace = trace;
  fo.input_errors_are_results = input_errors_are_results;
  fo.identity = RunIdentity(spec, &models->identities());
  fo.plants = models->plants();
  return RunIntoFolder(
      dir, spec, [&]() { return models->Get(spec); }, fo);
}

namespace {

// Both halves around `run`, the half that runs a variant which must.
VariantEvaluation Evaluate(
    const Json& doc, const std::string& spec_file,
    const std::string& parent_dir, bool retry_failed, IdentityCache* identities,
    const std::function<Json(const VariantCheck&)>& run) {
  VariantCheck c =
      CheckVariant(doc, spec_file, parent_dir, retry_failed, identities);
  VariantEvaluation ev;
  ev.id = c.id;
  ev.rerun_why = c.rerun_why;
  if (!c.reusable.is_null()) {
    ev.reused = true;
    ev.result = std::move(c.reusable);
  } else if (c.rejected) {
    // A document whose values the spec rejects is a result, not an abort.
    ev.result = WriteRejectedRun(c.dir, c.resolved, *c.rejected, c.identity);
  } else {
    ev.result = run(c);
  }
  return ev;
}

}  // namespace

VariantEvaluation EvaluateVariant(const Json& doc, const std::string& spec_file,
                                  const std::string& parent_dir,
                                  ModelCache* models, bool trace) {
  return Evaluate(doc, spec_file, parent_dir, false, &models->identities(),
                  [&](const VariantCheck& c) {
                    return RunVariant(doc, spec_file, c.dir, models, trace,
                                      true);
                  });
}

Json VariantResult(const WorkerReply& reply, const std::string& dir,
                   const Json& resolved, const Json& identity,
                   const std::string& what, bool input_errors_are_results,
                   RunTexts* texts) {
  if (!reply.failed()) return reply.result;
  if (reply.write_error) throw WriteError(reply.message);
  if (reply.input_error && !input_errors_are_results) {
    const Json& e = *reply.input_error;
    throw InputError(e.value("file", ""), e.value("path", ""),
                     e.value("message", ""));
  }
  if (!what.empty()) {
    std::fprintf(stderr, "%s: %s: %s\n", what.c_str(), reply.status.c_str(),
                 reply.message.c_str());
    std::fflush(stderr);
  }
  return WriteFailedRun(dir, resolved, reply.status, reply.message, identity,
                        texts);
}

Json RunExperimentIsolated(const ExperimentSpec& spec,
                           const std::string& out_dir, bool trace,
                           const IsolationOptions& isolation,
                           std::string* dir) {
  // The worker inherits the loaded model and the files' hashes, so a failed
  // run's result records them.
  ModelCache models;
  models.Get(spec);
  *dir = (std::filesystem::path(out_dir) / spec.name).string();
  const Json resolved = ExperimentToJson(spec);
  const Json identity = RunIdentity(spec, &models.identities());
  // The worker is forked with the parsed spec and its identity and runs
  // them as they are: the task only names the folder (no spec sent, dumped
  // or parsed again).
  RunFolderOptions fo;
  fo.trace = trace;
  fo.input_errors_are_results = false;
  fo.identity = identity;
  fo.plants = models.plants();
  WorkerPool pool(
      1,
      [&](const Json& task) {
        return RunIntoFolder(
            task["dir"].get<std::string>(), spec,
            [&]() { return models.Get(spec); }, fo);
      },
      isolation.run_memory_MB);
  const WorkerReply reply = pool.Run(
      Json{{"dir", *dir}}, RunTimeout_s(isolation.run_timeout_s, resolved));
  return VariantResult(reply, *dir, resolved, identity, "", false);
}

}  // namespace ortholab
