#include "sweep/pool_setup.h"

#include <algorithm>
#include <deque>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <utility>

#include "core/files.h"
#include "core/input.h"
#include "report/result.h"

namespace ortholab {

namespace fs = std::filesystem;

Json VariantRunReply(VariantRun run) {
  Json reply = {{"id", run.check.id},
                {"result", std::move(run.texts.result)},
                {"timing", std::move(run.texts.timing)},
                {"folder", run.folder}};
  if (auto m = run.result.find("metrics"); m != run.result.end())
    reply["metrics"] = std::move(*m);
  reply["status"] = run.result.value("status", "error");
  reply["message"] = run.result.value("message", "");
  reply["identity"] = run.result.value("identity", Json()).dump();
  return reply;
}

StoredRun StoredRunFromReply(int64_t index, const Json& reply) {
  StoredRun row;
  row.index = index;
  row.id = reply["id"].get<std::string>();
  row.status = reply["status"].get<std::string>();
  row.message = reply["message"].get<std::string>();
  row.identity = reply["identity"].get<std::string>();
  row.result = reply["result"].get<std::string>();
  row.timing = reply["timing"].get<std::string>();
  row.folder = reply["folder"].get<bool>();
  return row;
}

StoredRun StoredRunOf(const std::string& id, const Json& result, RunTexts texts,
                      bool folder) {
  StoredRun row;
  row.id = id;
  row.status = result.value("status", "error");
  row.message = result.value("message", "");
  row.identity = result.value("identity", Json()).dump();
  row.result = std::move(texts.result);
  row.timing = std::move(texts.timing);
  row.folder = folder;
  return row;
}

namespace {

// The cache's folder, created, and OUT's orphaned temporaries gone (the
// command's own outputs are written there).
std::string CacheFolder(const std::string& out_dir) {
  const std::string runs = (fs::path(out_dir) / "runs").string();
  std::error_code ec;
  fs::create_directories(runs, ec);
  if (ec)
    throw std::runtime_error("cannot create " + out_dir + ": " + ec.message());
  RemoveOrphanTemporaries(out_dir);
  return runs;
}

// A cache is no plan: its rows are found by id, each verified against its
// spec and identity, so every tune or fit may share it.
const Json& CacheMeta() {
  static const Json meta = {{"plan_identity", "run cache"},
                            {"plan_size", "0"},
                            {"paths", "[]"},
                            {"shard", "0/1"}};
  return meta;
}

}  // namespace

RunCache::RunCache(const RunCacheOptions& o, size_t max_cases,
                   ModelCache* models)
    : o_(o),
      runs_dir_(CacheFolder(o.out_dir)),
      models_(models),
      store_(ResultsStore::OpenForWriting(runs_dir_, CacheMeta())),
      next_index_(0),
      pool_(
          std::max(1, static_cast<int>(std::min<size_t>(
                          static_cast<size_t>(std::max(1, o.jobs)),
                          std::max<size_t>(1, max_cases)))),
          [this](const Json& task) -> Json {
            return VariantRunReply(ResolveAndRun(
                task["doc"], task["spec_file"].get<std::string>(), runs_dir_,
                models_, /*trace=*/false, o_.layout_folders));
          },
          o.isolation.run_memory_MB) {
  store_.ForEachIndex(
      [&](int64_t i) { next_index_ = std::max(next_index_, i + 1); });
  if (store_.writer_lock_fd() >= 0)
    pool_.CloseInWorkers(store_.writer_lock_fd());
}

void RunCache::Put(StoredRun row, const Json& result) {
  if (std::optional<StoredRun> old = store_.FindById(row.id)) {
    row.index = old->index;  // a stale or tampered row is replaced
  } else {
    row.index = next_index_++;
  }
  row.params = "[]";
  store_.Put(row, &result);
}

std::vector<CachedRun> RunCache::Evaluate(const std::vector<CacheCase>& cases) {
  // The parent checks the cases (id, reuse) in case order while the workers
  // run the ones checked before; each result lands in its case's slot.
  const size_t n = cases.size();
  std::vector<CachedRun> out(n);
  std::vector<std::optional<VariantCheck>> pending(n);
  // Rows are put in case order, once every case is done, so the store's
  // indices do not depend on which worker finishes first.
  std::vector<std::optional<StoredRun>> rows(n);
  size_t checked = 0;
  std::deque<size_t> ready;  // checked, waiting for a worker
  auto check_next = [&]() {
    const size_t k = checked++;
    const CacheCase& cc = cases[k];
    VariantCheck c = CheckVariant(
        cc.doc, cc.spec_file, runs_dir_, o_.isolation.retry_failed,
        &models_->identities(), o_.layout_folders ? nullptr : &store_);
    if (!c.rerun_why.empty()) reruns_.Add(c.rerun_why);
    out[k].id = c.id;
    if (!c.reusable.is_null()) {
      ++reused_;
      out[k].reused = true;
      if (!c.stored) {
        // Found in a folder (today's layout, or a cache from before the
        // store): the store gets its row.
        rows[k] = StoredRunOf(
            c.id, c.reusable,
            {DumpJson(c.reusable), ReadRunTimingText(c.dir, c.reusable)}, true);
      }
      out[k].result = std::move(c.reusable);
    } else if (c.rejected) {
      // A document whose values the spec rejects is a result, not an abort.
      ++executed_;
      RunTexts texts;
      out[k].result =
          WriteRejectedRun(o_.layout_folders ? c.dir : "", c.resolved,
                           *c.rejected, c.identity, &texts);
      rows[k] =
          StoredRunOf(c.id, out[k].result, std::move(texts), o_.layout_folders);
    } else {
      pending[k] = std::move(c);
      ready.push_back(k);
    }
  };
  for (;;) {
    while (pool_.HasIdle() && (!ready.empty() || checked < n)) {
      if (ready.empty()) {
        check_next();
        continue;
      }
      const size_t k = ready.front();
      ready.pop_front();
      pool_.Submit(
          {{"doc", cases[k].doc}, {"spec_file", cases[k].spec_file}},
          static_cast<int64_t>(k),
          RunTimeout_s(o_.isolation.run_timeout_s, pending[k]->resolved));
    }
    // Every worker busy: check the next case meanwhile.
    if (ready.empty() && checked < n) {
      check_next();
      continue;
    }
    if (pool_.busy() == 0) break;
    const WorkerReply reply = pool_.Wait();
    const size_t k = static_cast<size_t>(reply.tag);
    const VariantCheck& c = *pending[k];
    ++executed_;
    if (!reply.failed()) {
      rows[k] = StoredRunFromReply(0, reply.result);
      out[k].result = ParseJsonText(rows[k]->result, c.dir + "/result.json");
      continue;
    }
    // The worker died (or threw): its failed result.
    RunTexts texts;
    out[k].result = VariantResult(
        reply, o_.layout_folders ? c.dir : "", c.resolved, c.identity,
        cases[k].what + " (id " + c.id + ")", true, &texts);
    rows[k] =
        StoredRunOf(c.id, out[k].result, std::move(texts), o_.layout_folders);
  }
  for (size_t k = 0; k < n; ++k)
    if (rows[k]) Put(std::move(*rows[k]), out[k].result);
  store_.Commit();
  return out;
}

}  // namespace ortholab
