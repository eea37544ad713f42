#include "report/result.h"

#include <errno.h>
#include <mujoco/mujoco.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

#include "core/error.h"
#include "core/files.h"
#include "metrics/trace_csv.h"
#include "ortholab_version.h"
#include "report/identity.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

constexpr const char* kContentKey = "content_fnv1a64";
constexpr const char* kSpecKey = "spec_fnv1a64";
constexpr const char* kTraceKey = "trace_csv";
constexpr const char* kTimingResultKey = "result_content_fnv1a64";
// Resume and merge reuse a run's trace: they hash it whole.
constexpr VerifyOptions kWithTrace{true};

// A file we wrote, parsed with the input limits (core/input.h), so a
// hostile one cannot exhaust the stack; discarded when it fails them.
Json ParseOwnJson(const std::string& text, const std::string& name) {
  try {
    return ParseJsonText(text, name);
  } catch (const InputError&) {
    return Json(Json::value_t::discarded);
  }
}

std::string InDir(const std::string& dir, const char* name) {
  return (fs::path(dir) / name).string();
}

// Creates `dir` and clears its orphaned temporaries. A symlink there is
// refused: run folders are made by ortholab, so one is planted, and would
// send the writes (and the removal of stale files) elsewhere.
void PrepareFolder(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw WriteError("cannot create " + dir + ": " + ec.message());
  if (fs::is_symlink(fs::symlink_status(dir, ec)))
    throw WriteError("refusing to write into " + dir +
                     ": it is a symbolic link, not a run folder");
  RemoveOrphanTemporaries(dir);
}

bool Fail(std::string* why, const std::string& what) {
  if (why != nullptr) *why = what;
  return false;
}

void RemoveStale(const std::string& path) {
  if (::unlink(path.c_str()) != 0 && errno != ENOENT)
    throw WriteError("cannot remove the stale " + path + ": " +
                     std::strerror(errno));
}

// What an earlier run left in `dir`, result.json first: from then on the
// folder shows no result until this run commits one.
void RemoveStaleRun(const std::string& dir) {
  RemoveStale(InDir(dir, kResultFileName));
  RemoveStale(InDir(dir, kTraceFileName));
  RemoveStale(InDir(dir, kTimingFileName));
}

// Before a run into `dir`: an existing folder loses the earlier run's
// files; a missing one stays missing (made when the first file is).
void ClearEarlierRun(const std::string& dir) {
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(dir, ec))) return;
  PrepareFolder(dir);  // refuses a symlink
  RemoveStaleRun(dir);
}

// The commit of a run folder: stale result.json, then stale trace.csv and
// timing.json removed; the trace's temporary renamed into place, timing.json,
// result.json last. `trace` (may be null) is flushed already.
void CommitRunFolder(const std::string& dir, AtomicFileWriter* trace,
                     const std::string* timing_text,
                     const std::string& result_text) {
  RemoveStaleRun(dir);
  if (trace != nullptr) trace->Commit();
  if (timing_text != nullptr)
    WriteFileAtomic(InDir(dir, kTimingFileName), *timing_text);
  WriteFileAtomic(InDir(dir, kResultFileName), result_text);
}

// Streams a run's trace into DIR/trace.csv's temporary, then commits the
// folder with the result.
class RunFolderWriter final : public TraceSink {
 public:
  // The folder is made when the first file is: a run that fails before it
  // starts leaves nothing.
  // `write`: false writes nothing (no folder, no trace), only Commit's texts.
  RunFolderWriter(std::string dir, bool trace, bool write = true)
      : dir_(std::move(dir)), trace_(trace && write), write_(write) {}

  void Begin(const std::vector<std::string>& columns) override {
    if (!trace_) return;
    Prepare();
    csv_.reset();
    file_ = std::make_unique<AtomicFileWriter>(InDir(dir_, kTraceFileName));
    csv_ = std::make_unique<TraceCsvWriter>(file_->stream(), columns);
  }
  void Row(const double* row) override {
    if (!csv_) return;
    csv_->Row(row);
    if (file_->stream().fail()) file_->Flush();  // throws, naming the file
  }
  // A run that failed before it ran leaves no trace.
  void DropTrace() {
    csv_.reset();
    file_.reset();
  }

  // Adds the checksums to `result` and commits; returns the result and
  // sets *texts (if given) to the files' bytes.
  Json Commit(Json result, const Json* timing, RunTexts* texts = nullptr) {
    if (write_) Prepare();
    if (csv_) {
      csv_.reset();  // flushes its rows into the file's stream
      file_->Flush();
      result[kTraceKey] = {{"bytes", file_->bytes()},
                           {"fnv1a64", file_->Fnv1a64Hex()}};
    }
    RunTexts own;
    RunTexts& t = texts != nullptr ? *texts : own;
    t = SealRunTexts(std::move(result), timing, &result);
    if (write_)
      CommitRunFolder(dir_, file_.get(), timing ? &t.timing : nullptr,
                      t.result);
    file_.reset();
    return result;
  }

 private:
  void Prepare() {
    if (!prepared_) PrepareFolder(dir_);
    prepared_ = true;
  }
  std::string dir_;
  bool trace_, write_;
  bool prepared_ = false;
  std::unique_ptr<AtomicFileWriter> file_;
  std::unique_ptr<TraceCsvWriter> csv_;  // writes into file_: destroyed first
};

// DIR/timing.json and its text when it names `result`; else null.
Json ReadTiming(const std::string& dir, const Json& result, std::string* text) {
  try {
    *text = ReadTextFile(InDir(dir, kTimingFileName), kMaxJsonBytes);
  } catch (const InputError&) {
    return nullptr;  // missing or unreadable
  }
  Json t = ParseOwnJson(*text, kTimingFileName);
  const bool ours = t.is_object() && result.is_object() &&
                    result.contains(kContentKey) &&
                    t.value(kTimingResultKey, Json()) == result[kContentKey];
  return ours ? t : Json();
}

// VerifyResultText of result.json's text `text`, named `path`.
bool VerifyText(const std::string& text, const std::string& path,
                const std::string& dir, Json* result, std::string* why,
                const VerifyOptions& options) {
  std::error_code ec;
  Json r = ParseOwnJson(text, path);
  if (r.is_discarded() || !r.is_object())
    return Fail(why, "not a JSON object within the input limits");
  const auto experiment = r.find("experiment");
  const auto status = r.find("status");
  const auto metrics = r.find("metrics");
  const auto spec = r.find("spec");
  const auto content = r.find(kContentKey);
  const auto spec_sum = r.find(kSpecKey);
  if (experiment == r.end() || !experiment->is_string())
    return Fail(why, "no string \"experiment\"");
  if (status == r.end() || !status->is_string() ||
      !IsRunStatusName(status->get<std::string>()))
    return Fail(why, "no valid \"status\"");
  if (metrics == r.end() || !metrics->is_object())
    return Fail(why, "no \"metrics\" object");
  if (spec == r.end()) return Fail(why, "no \"spec\"");
  if (content == r.end() || !content->is_string() || spec_sum == r.end() ||
      !spec_sum->is_string())
    return Fail(why,
                "no content_fnv1a64 or spec_fnv1a64 (not written by this "
                "version of ortholab)");
  if (*content != ResultContentChecksum(r))
    return Fail(why,
                "content_fnv1a64 does not match its content (edited after "
                "the run?)");
  if (*spec_sum != SpecChecksum(*spec))
    return Fail(why, "spec_fnv1a64 does not match its spec");
  if (const auto trace = r.find(kTraceKey); trace != r.end()) {
    if (!trace->is_object() || !trace->contains("bytes") ||
        !(*trace)["bytes"].is_number_unsigned() ||
        !trace->contains("fnv1a64") || !(*trace)["fnv1a64"].is_string())
      return Fail(why, "a malformed \"trace_csv\"");
    const std::string trace_path = InDir(dir, kTraceFileName);
    if (!fs::is_regular_file(trace_path, ec))
      return Fail(why, "its trace.csv is missing");
    const uint64_t want = (*trace)["bytes"].get<uint64_t>();
    uintmax_t size = fs::file_size(trace_path, ec);
    if (ec || size != want)
      return Fail(why, "its trace.csv has " + std::to_string(size) +
                           " bytes, the result names " + std::to_string(want));
    if (options.trace_checksum &&
        FileFnv1a64Hex(trace_path) != (*trace)["fnv1a64"].get<std::string>())
      return Fail(why, "its trace.csv does not match the result's fnv1a64");
  }
  *result = std::move(r);
  return true;
}

// VerifyResult, also giving the result's text (CopyRunFolder copies it).
bool ReadVerifiedResult(const std::string& dir, Json* result, std::string* text,
                        std::string* why, const VerifyOptions& options) {
  const std::string path = InDir(dir, kResultFileName);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return Fail(why, "no result.json");
  try {
    *text = ReadTextFile(path, kMaxJsonBytes);
  } catch (const InputError& e) {
    return Fail(why, e.message());
  }
  return VerifyText(*text, path, dir, result, why, options);
}

// ReadCompleteRun's checks of a verified result `r` against `spec` and
// `identity`.
Json CompleteOf(Json r, const Json& spec, const Json& identity,
                std::vector<std::string>* why) {
  if (r[kSpecKey] != SpecChecksum(spec) || r["spec"] != spec) {
    // A folder an older ortholab wrote: its spec is of an older schema
    // (defaults left out), so the run is redone in the current one.
    const Json& stored = r["spec"];
    const Json old_version =
        stored.is_object() ? stored.value("schema_version", Json(1)) : Json();
    const Json new_version = spec.value("schema_version", Json(1));
    if (why != nullptr && old_version != new_version) {
      *why = {"spec schema_version " + old_version.dump() + " (now " +
              new_version.dump() + ")"};
    }
    return nullptr;
  }
  const Json stored = r.value("identity", Json());
  if (stored != identity) {
    if (why != nullptr) *why = IdentityDifferences(stored, identity);
    return nullptr;
  }
  return r;
}

}  // namespace

bool VerifyResultText(const std::string& text, const std::string& dir,
                      Json* result, std::string* why,
                      const VerifyOptions& options) {
  return VerifyText(text, InDir(dir, kResultFileName), dir, result, why,
                    options);
}

Json ReadCompleteRunText(const std::string& text, const std::string& dir,
                         const Json& spec, const Json& identity,
                         std::vector<std::string>* why) {
  if (why != nullptr) why->clear();
  Json r;
  if (!VerifyResultText(text, dir, &r, nullptr, kWithTrace)) return nullptr;
  return CompleteOf(std::move(r), spec, identity, why);
}

bool VerifyResult(const std::string& dir, Json* result, std::string* why,
                  const VerifyOptions& options) {
  std::string text;
  return ReadVerifiedResult(dir, result, &text, why, options);
}

Json VersionsJson() {
  return {{"ortholab", ORTHOLAB_VERSION},
          {"git_commit", ORTHOLAB_GIT_COMMIT},
          {"mujoco", mj_versionString()}};
}

namespace {

// result.json's keys, the same for a run and for a rejected document.
Json ResultDocument(const std::string& experiment, const Json& spec,
                    const char* status, const std::string& message,
                    const Json& metrics, long steps, double sim_time_s,
                    const Json& identity) {
  return {{"schema_version", kResultSchemaVersion},
          {"experiment", experiment},
          {"identity", identity},
          {"spec", spec},
          {"status", status},
          {"message", message},
          {"metrics", metrics},
          {"steps", steps},
          {"sim_time_s", sim_time_s},
          {"versions", VersionsJson()}};
}

}  // namespace

Json ResultJson(const ExperimentSpec& spec, const RunOutput& out,
                const Json& identity) {
  return ResultDocument(spec.name, ExperimentToJson(spec),
                        RunStatusName(out.status), out.message, out.metrics,
                        out.steps, out.sim_time_s,
                        identity.is_null() ? RunIdentity(spec) : identity);
}

Json ErrorResultJson(const Json& doc, const std::string& message,
                     const Json& identity) {
  return FailedResultJson(doc, "error", message, identity);
}

Json FailedResultJson(const Json& doc, const std::string& status,
                      const std::string& message, const Json& identity) {
  std::string name;
  if (doc.is_object() && doc.contains("name") && doc["name"].is_string())
    name = doc["name"].get<std::string>();
  return ResultDocument(name, doc, status.c_str(), message, Json::object(), 0,
                        0.0, identity.is_null() ? BuildIdentity() : identity);
}

Json ComputeTimingJson(const ComputeTiming& c) {
  const bool any = c.calls > 0;
  auto us = [&](double v) { return any ? Json(v) : Json(nullptr); };
  return {{"clock", c.tsc ? "tsc" : "steady_clock"},
          {"calls", c.calls},
          {"period_us", c.period_s * 1e6},
          {"mean_us", us(c.mean_us)},
          {"p50_us", us(c.p50_us)},
          {"p99_us", us(c.p99_us)},
          {"max_us", us(c.max_us)},
          {"over_period", c.over_period},
          {"quantiles", c.exact ? "exact" : "histogram"}};
}

Json TimingJson(const RunOutput& out) {
  double rtf = out.wall_time_s > 0 ? out.sim_time_s / out.wall_time_s : 0.0;
  double rate = out.wall_time_s > 0 ? out.steps / out.wall_time_s : 0.0;
  return {{"wall_time_s", out.wall_time_s},
          {"steps_per_s", rate},
          {"realtime_factor", rtf},
          {kControllerComputeKey, ComputeTimingJson(out.compute)}};
}

Json ReadRunTiming(const std::string& dir, const Json& result) {
  std::string text;
  return ReadTiming(dir, result, &text);
}

std::string ReadRunTimingText(const std::string& dir, const Json& result) {
  std::string text;
  return ReadTiming(dir, result, &text).is_null() ? std::string() : text;
}

std::string TraceCsv(const Trace& trace) {
  std::ostringstream os;
  WriteTraceCsv(os, trace.columns, trace.values);
  return os.str();
}

std::string SpecChecksum(const Json& spec) { return Fnv1a64Hex(spec.dump()); }

std::string ResultContentChecksum(const Json& result) {
  if (!result.is_object() || !result.contains(kContentKey))
    return Fnv1a64Hex(DumpJson(result));
  Json copy = result;
  copy.erase(kContentKey);
  return Fnv1a64Hex(DumpJson(copy));
}

namespace {

// `text` (DumpJson of an object without `key`) with `"key": value` added
// where DumpJson of the object with it puts it: the line before the first
// top-level key that sorts after it (a top-level key is the only line that
// starts with two spaces and a quote). nullopt when no key does.
std::optional<std::string> WithTopLevelKey(const std::string& text,
                                           const std::string& key,
                                           const std::string& value) {
  for (size_t p = text.find("\n  \""); p != std::string::npos;
       p = text.find("\n  \"", p + 1)) {
    const size_t start = p + 4, end = text.find('"', start);
    if (end == std::string::npos) return std::nullopt;
    const std::string_view k(text.data() + start, end - start);
    if (k.find('\\') != std::string_view::npos) return std::nullopt;
    if (k > key) {
      std::string out;
      out.reserve(text.size() + key.size() + value.size() + 8);
      out.append(text, 0, p + 1);
      out += "  \"" + key + "\": " + value + ",";
      out.append(text, p, std::string::npos);
      return out;
    }
  }
  return std::nullopt;
}

}  // namespace

RunTexts SealRunTexts(Json result, const Json* timing, Json* sealed) {
  result[kSpecKey] = SpecChecksum(result["spec"]);
  // One dump: the content checksum is of the text without its key, which
  // then goes in at its sorted place (the same bytes as dumping again).
  result.erase(kContentKey);
  RunTexts texts;
  texts.result = DumpJson(result);
  const std::string content = Fnv1a64Hex(texts.result);
  result[kContentKey] = content;
  if (auto with =
          WithTopLevelKey(texts.result, kContentKey, Json(content).dump()))
    texts.result = std::move(*with);
  else
    texts.result = DumpJson(result);
  if (timing != nullptr) {
    Json t = *timing;
    t[kTimingResultKey] = result[kContentKey];
    texts.timing = DumpJson(t);
  }
  if (sealed != nullptr) *sealed = std::move(result);
  return texts;
}

Json RunIntoFolder(const std::string& dir, const ExperimentSpec& spec,
                   const std::function<const mjModel*()>& get_model,
                   const RunFolderOptions& options, RunTexts* texts) {
  if (options.write_folder) ClearEarlierRun(dir);
  // Before the run: the identity of the files as the run reads them.
  const Json identity =
      options.identity.is_null() ? RunIdentity(spec) : options.identity;
  RunFolderWriter writer(dir, options.trace, options.write_folder);
  RunLoopOptions loop;
  loop.trace_sink = &writer;
  loop.keep_trace = false;  // the rows go to disk, not into memory
  loop.plants = options.plants;
  RunOutput out;
  try {
    out = RunExperiment(spec, get_model(), loop);
  } catch (const InputError& e) {
    if (!options.input_errors_are_results) throw;
    writer.DropTrace();
    out = RunOutput();
    out.status = RunStatus::kError;
    out.message = e.what();
    out.metrics = Json::object();
  }
  const Json timing = TimingJson(out);
  return writer.Commit(ResultJson(spec, out, identity), &timing, texts);
}

Json WriteRejectedRun(const std::string& dir, const Json& doc,
                      const std::string& message, const Json& identity,
                      RunTexts* texts) {
  RunFolderWriter writer(dir, false, texts == nullptr || !dir.empty());
  return writer.Commit(ErrorResultJson(doc, message, identity), nullptr, texts);
}

Json WriteFailedRun(const std::string& dir, const Json& doc,
                    const std::string& status, const std::string& message,
                    const Json& identity, RunTexts* texts) {
  RunFolderWriter writer(dir, false, texts == nullptr || !dir.empty());
  return writer.Commit(FailedResultJson(doc, status, message, identity),
                       nullptr, texts);
}

std::string WriteRunFiles(const std::string& out_dir,
                          const ExperimentSpec& spec, const RunOutput& out,
                          bool write_trace) {
  const std::string dir = (fs::path(out_dir) / spec.name).string();
  RunFolderWriter writer(dir, write_trace);
  if (write_trace) {
    const Trace& t = out.trace;
    if (t.values.size() != t.columns.size())
      throw std::invalid_argument("WriteRunFiles: trace columns disagree");
    const size_t rows = t.rows();
    for (const auto& column : t.values) {
      if (column.size() != rows)
        throw std::invalid_argument("WriteRunFiles: ragged trace");
    }
    writer.Begin(t.columns);
    std::vector<double> row(t.columns.size());
    for (size_t r = 0; r < rows; ++r) {
      for (size_t c = 0; c < row.size(); ++c) row[c] = t.values[c][r];
      writer.Row(row.data());
    }
  }
  const Json timing = TimingJson(out);
  writer.Commit(ResultJson(spec, out), &timing);
  return dir;
}

Json ReadCompleteRun(const std::string& dir, const Json& spec,
                     const Json& identity, std::vector<std::string>* why) {
  if (why != nullptr) why->clear();
  Json r;
  if (!VerifyResult(dir, &r, nullptr, kWithTrace)) return nullptr;
  return CompleteOf(std::move(r), spec, identity, why);
}

Json ReadCompleteRunById(const std::string& dir, const std::string& spec_id) {
  Json r;
  if (!VerifyResult(dir, &r, nullptr, kWithTrace) || r[kSpecKey] != spec_id)
    return nullptr;
  return r;
}

namespace {

// FROM/trace.csv copied to TO/trace.csv (not committed yet) when `result`
// names one, its size and checksum checked against the result's; else null.
std::unique_ptr<AtomicFileWriter> CopyTraceOf(const Json& result,
                                              const std::string& from,
                                              const std::string& to) {
  std::unique_ptr<AtomicFileWriter> trace;
  if (result.contains(kTraceKey)) {
    const std::string src = InDir(from, kTraceFileName);
    std::ifstream in(src, std::ios::binary);
    if (!in) throw std::runtime_error("cannot read " + src);
    trace = std::make_unique<AtomicFileWriter>(InDir(to, kTraceFileName));
    std::vector<char> buf(1 << 16);
    while (in) {
      in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
      trace->stream().write(buf.data(), in.gcount());
    }
    if (in.bad()) throw std::runtime_error("cannot read " + src);
    trace->Flush();
    const Json& want = result[kTraceKey];
    if (trace->bytes() != want["bytes"].get<uint64_t>() ||
        trace->Fnv1a64Hex() != want.value("fnv1a64", ""))
      throw std::runtime_error(src + " does not match its result.json (" +
                               kTraceKey + " checksum)");
  }
  return trace;
}

}  // namespace

void CopyRunTrace(const Json& result, const std::string& from,
                  const std::string& to) {
  if (!result.contains(kTraceKey)) return;
  PrepareFolder(to);
  CopyTraceOf(result, from, to)->Commit();
}

void CopyRunFolder(const std::string& from, const std::string& to) {
  Json result;
  std::string result_text, why;
  if (!ReadVerifiedResult(from, &result, &result_text, &why, {}))
    throw std::runtime_error("cannot copy " + from +
                             ": not a verified run folder (" + why + ")");
  PrepareFolder(to);
  std::unique_ptr<AtomicFileWriter> trace = CopyTraceOf(result, from, to);
  // timing.json only when it names this result: it is noise, never needed.
  std::string timing_text;
  const bool timing = !ReadTiming(from, result, &timing_text).is_null();
  CommitRunFolder(to, trace.get(), timing ? &timing_text : nullptr,
                  result_text);
}

}  // namespace ortholab
