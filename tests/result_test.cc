// The run-folder writer: files of one run only, streamed trace byte-equal to
// the in-memory one, checksums that tie the files together, verification of
// complete results, copies.
#include "report/result.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <set>

#include "controllers/impedance.h"
#include "core/error.h"
#include "core/files.h"
#include "experiment/compute_timer.h"
#include "report/identity.h"
#include "sleepy_controller.h"
#include "sweep/sweep_spec.h"
#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using testing::ReadAll;
using testing::TempDir;

class ResultTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_.Write("spring.xml", kSpringExampleMjcf); }

  // The spring spec with `changes` merged in.
  ExperimentSpec Spec(const Json& changes = Json::object()) {
    Json doc = testing::SpringSpec();
    doc["duration"] = 0.3;
    doc.merge_patch(changes);
    return ParseExperiment(doc, dir_.File("spring.json"));
  }
  Json Run(const std::string& dir, const ExperimentSpec& spec, bool trace) {
    ModelPtr model = LoadExperimentModel(spec);
    RunFolderOptions o;
    o.trace = trace;
    return RunIntoFolder(
        dir, spec, [&]() { return model.get(); }, o);
  }
  Json ReadJson(const std::string& path) { return Json::parse(ReadAll(path)); }
  std::set<std::string> Entries(const std::string& dir) {
    std::set<std::string> out;
    for (const auto& e : fs::directory_iterator(dir))
      out.insert(e.path().filename().string());
    return out;
  }

  TempDir dir_;
};

TEST_F(ResultTest, StreamedTraceIsByteIdenticalToTheInMemoryTrace) {
  // An ok run, one that diverges (its failing row last) and one stopped by
  // a safety limit.
  for (const Json& changes :
       {Json::object(), Json{{"timestep", 0.05}},
        Json::parse(R"({"safety": {"limits": [{"signal": "force",
                                               "max_abs": 5}]}})")}) {
    ExperimentSpec spec = Spec(changes);
    ModelPtr model = LoadExperimentModel(spec);
    const std::string expected =
        TraceCsv(RunExperiment(spec, model.get()).trace);
    const std::string dir = dir_.File("streamed");
    Json r = Run(dir, spec, true);
    EXPECT_EQ(ReadAll(dir + "/trace.csv"), expected) << changes;
    EXPECT_EQ(r["trace_csv"]["bytes"], expected.size());
    EXPECT_EQ(r["trace_csv"]["fnv1a64"], Fnv1a64Hex(expected));
    // The in-memory writer gives the same folder content.
    RunOutput out = RunExperiment(spec, model.get());
    const std::string mem = WriteRunFiles(dir_.File("mem"), spec, out, true);
    EXPECT_EQ(ReadAll(mem + "/trace.csv"), expected);
    EXPECT_EQ(ReadAll(mem + "/result.json"), ReadAll(dir + "/result.json"));
  }
}

TEST_F(ResultTest, EachFileRecordsTheRunItBelongsTo) {
  ExperimentSpec spec = Spec();
  const std::string dir = dir_.File("run");
  Json written = Run(dir, spec, true);
  const std::string text = ReadAll(dir + "/result.json");
  Json r = Json::parse(text);
  EXPECT_EQ(r, written);
  EXPECT_EQ(text, DumpJson(r));
  // Its own content, over the document without the key.
  Json without = r;
  without.erase("content_fnv1a64");
  EXPECT_EQ(r["content_fnv1a64"], Fnv1a64Hex(DumpJson(without)));
  EXPECT_EQ(r["content_fnv1a64"], ResultContentChecksum(r));
  // The spec's checksum is the sweep id of that spec.
  EXPECT_EQ(r["spec_fnv1a64"], VariantId(ExperimentToJson(spec)));
  // The trace: its size and checksum.
  const std::string trace = ReadAll(dir + "/trace.csv");
  EXPECT_EQ(r["trace_csv"]["bytes"], trace.size());
  EXPECT_EQ(r["trace_csv"]["fnv1a64"], Fnv1a64Hex(trace));
  // timing.json names the result it belongs to.
  Json timing = ReadJson(dir + "/timing.json");
  EXPECT_EQ(timing["result_content_fnv1a64"], r["content_fnv1a64"]);
  EXPECT_TRUE(timing.contains("wall_time_s"));
  // Readers' keys are all still there.
  for (const char* key :
       {"schema_version", "experiment", "spec", "status", "message", "metrics",
        "steps", "sim_time_s", "versions"})
    EXPECT_TRUE(r.contains(key)) << key;
  // Deterministic: another folder, another run, the same bytes.
  Run(dir_.File("again"), spec, true);
  EXPECT_EQ(ReadAll(dir_.File("again/result.json")), text);
  EXPECT_EQ(ReadAll(dir_.File("again/trace.csv")), trace);
}

// The sealed text is the sealed document dumped (two-space JSON, sorted
// keys), its content checksum that of the text without the key, wherever
// the key sorts among the document's keys (also after every one of them, or
// beside an old checksum, which is replaced).
TEST(ResultSealTest, TheSealedTextIsTheSealedDocumentDumped) {
  const Json spec = {{"name", "s"}, {"nested", {{"a\nb", "x\n  \"y\""}}}};
  for (const Json& doc :
       {Json{{"spec", spec}, {"status", "ok"}, {"metrics", {{"ah", 1.5}}}},
        Json{{"spec", spec}, {"aaa", 1}, {"content_fnv1a64", "stale"}},
        Json{{"spec", spec}, {"b", {{"content_fnv1a64", 2}}}},
        Json{{"spec", spec}, {"zzz", Json::array({1, 2})}}}) {
    Json sealed;
    const RunTexts texts = SealRunTexts(doc, nullptr, &sealed);
    EXPECT_EQ(texts.result, DumpJson(sealed)) << doc.dump();
    Json without = sealed;
    without.erase("content_fnv1a64");
    EXPECT_EQ(sealed["content_fnv1a64"], Fnv1a64Hex(DumpJson(without)));
    EXPECT_EQ(sealed["content_fnv1a64"], ResultContentChecksum(sealed));
  }
}

TEST_F(ResultTest, TimingJsonHasTheControllerComputeTimeAndResultJsonNot) {
  // 30 calls of a 10 ms period; calls 2, 5 and 9 sleep 20 ms.
  ExperimentSpec spec = Spec(Json{{"controller", {{"period_s", 0.01}}}});
  testing::UseSleepyController(&spec, {2, 5, 9}, 0.02);
  const std::string dir = dir_.File("timed");
  const Json r = Run(dir, spec, false);
  const Json timing = ReadJson(dir + "/timing.json");
  EXPECT_EQ(ReadRunTiming(dir, r), timing);
  const Json& c = timing["controller_compute"];
  std::set<std::string> keys;
  for (auto it = c.begin(); it != c.end(); ++it) keys.insert(it.key());
  EXPECT_EQ(keys, (std::set<std::string>{"calls", "clock", "max_us", "mean_us",
                                         "over_period", "p50_us", "p99_us",
                                         "period_us", "quantiles"}));
  EXPECT_EQ(c["clock"], CpuHasInvariantTsc() ? "tsc" : "steady_clock");
  EXPECT_EQ(c["quantiles"], "exact");
  EXPECT_EQ(c["calls"], 30);
  EXPECT_NEAR(c["period_us"].get<double>(), 10000.0, 1e-9);
  EXPECT_EQ(c["over_period"], 3);
  const double p50 = c["p50_us"], p99 = c["p99_us"], max = c["max_us"];
  EXPECT_GT(p50, 0.0);
  EXPECT_LT(p50, 10000.0);
  EXPECT_LE(p50, p99);
  EXPECT_LE(p99, max);
  EXPECT_GE(max, 20000.0);
  EXPECT_GT(c["mean_us"].get<double>(), 3 * 20000.0 / 30);
  // result.json holds none of it: the bytes are those of the same run
  // written with no compute time measured.
  const std::string text = ReadAll(dir + "/result.json");
  EXPECT_EQ(text.find("controller_compute"), std::string::npos);
  EXPECT_EQ(text.find("p99"), std::string::npos);
  ModelPtr model = LoadExperimentModel(spec);
  RunOutput untimed = RunExperiment(spec, model.get());
  untimed.compute = ComputeTiming();
  untimed.wall_time_s = 0.0;
  const std::string other = WriteRunFiles(dir_.File("untimed"), spec, untimed,
                                          /*write_trace=*/false);
  EXPECT_EQ(ReadAll(other + "/result.json"), text);
  // Without calls the quantiles are null; a result's timing is not
  // another's.
  const Json none = ReadJson(other + "/timing.json")["controller_compute"];
  EXPECT_EQ(none["calls"], 0);
  EXPECT_TRUE(none["p99_us"].is_null());
  EXPECT_TRUE(ReadRunTiming(dir, Json{{"content_fnv1a64", "0"}}).is_null());
  EXPECT_TRUE(ReadRunTiming(dir_.File("nowhere"), r).is_null());
}

TEST_F(ResultTest, ARerunWithoutTraceRemovesTheStaleTrace) {
  const std::string dir = dir_.File("run");
  Run(dir, Spec(), true);
  ASSERT_TRUE(fs::exists(dir + "/trace.csv"));
  Json r = Run(dir, Spec(Json{{"controller", {{"kd", 1600}}}}), false);
  EXPECT_FALSE(fs::exists(dir + "/trace.csv"));
  EXPECT_FALSE(r.contains("trace_csv"));
  EXPECT_EQ(Entries(dir),
            (std::set<std::string>{"result.json", "timing.json"}));
  EXPECT_EQ(ReadJson(dir + "/timing.json")["result_content_fnv1a64"],
            r["content_fnv1a64"]);
}

TEST_F(ResultTest, AFailedRewriteNeverPairsANewTraceWithTheOldResult) {
  const std::string dir = dir_.File("run");
  Run(dir, Spec(), true);
  const std::string old_trace = ReadAll(dir + "/trace.csv");
  // timing.json cannot be replaced (a non-empty folder in the way), so the
  // rewrite of another run fails part way.
  fs::remove(dir + "/timing.json");
  fs::create_directories(dir + "/timing.json/x");
  EXPECT_THROW(Run(dir, Spec(Json{{"controller", {{"kd", 1600}}}}), true),
               std::runtime_error);
  // No result.json is left to vouch for whatever else is there.
  EXPECT_FALSE(fs::exists(dir + "/result.json"));
  EXPECT_TRUE(
      ReadCompleteRun(dir, ExperimentToJson(Spec()), RunIdentity(Spec()))
          .is_null());
  for (const auto& name : Entries(dir))
    EXPECT_FALSE(IsTemporaryName(name)) << name;
}

TEST_F(ResultTest, RejectedSpecIsAnErrorResultAndDropsStaleFiles) {
  const std::string dir = dir_.File("run");
  Run(dir, Spec(), true);
  Json doc = ExperimentToJson(Spec());
  doc["controller"]["md"] = -1;
  Json r = WriteRejectedRun(dir, doc, "controller.md: expected > 0");
  EXPECT_EQ(r["status"], "error");
  EXPECT_EQ(r["message"], "controller.md: expected > 0");
  EXPECT_EQ(r["spec"], doc);
  EXPECT_EQ(r["metrics"], Json::object());
  EXPECT_EQ(r["experiment"], "spring");
  EXPECT_EQ(r["spec_fnv1a64"], VariantId(doc));
  EXPECT_EQ(Entries(dir), std::set<std::string>{"result.json"});
  EXPECT_EQ(ReadCompleteRun(dir, doc, BuildIdentity()), r);
  EXPECT_EQ(r["identity"], BuildIdentity());
}

TEST_F(ResultTest, InputErrorsOfTheRunAreResultsOnlyWhenAsked) {
  // A safety limit on a signal the model lacks: found when the run starts.
  ExperimentSpec spec = Spec(Json::parse(
      R"({"safety": {"limits": [{"signal": "nope", "max_abs": 5}]}})"));
  ModelPtr model = LoadExperimentModel(spec);
  RunFolderOptions o;
  o.trace = true;
  const std::string dir = dir_.File("run");
  EXPECT_THROW(RunIntoFolder(
                   dir, spec, [&]() { return model.get(); }, o),
               InputError);
  EXPECT_FALSE(fs::exists(dir));  // nothing made
  o.input_errors_are_results = true;
  Json r = RunIntoFolder(
      dir, spec, [&]() { return model.get(); }, o);
  EXPECT_EQ(r["status"], "error");
  EXPECT_NE(r["message"].get<std::string>().find("nope"), std::string::npos);
  EXPECT_EQ(Entries(dir),
            (std::set<std::string>{"result.json", "timing.json"}));
}

// A folder written before schema_version 2 (its spec without the version
// and with defaults left out) is rerun, saying why.
TEST_F(ResultTest, ASchemaOneResultIsRerunWithItsReason) {
  const ExperimentSpec spec = Spec();
  Json old_spec = ExperimentToJson(spec);
  old_spec.erase("schema_version");
  old_spec.erase("plugins");
  old_spec["sensors"].erase("delay_steps");
  const std::string dir = dir_.File("run");
  WriteRejectedRun(dir, old_spec, "old");
  std::vector<std::string> why;
  EXPECT_TRUE(
      ReadCompleteRun(dir, ExperimentToJson(spec), BuildIdentity(), &why)
          .is_null());
  EXPECT_EQ(why, std::vector<std::string>{"spec schema_version 1 (now 2)"});
  // The same spec of the current schema is reused.
  WriteRejectedRun(dir, ExperimentToJson(spec), "new");
  EXPECT_FALSE(
      ReadCompleteRun(dir, ExperimentToJson(spec), BuildIdentity(), &why)
          .is_null());
}

TEST_F(ResultTest, ReadCompleteRunVerifiesContentSpecAndTrace) {
  const ExperimentSpec spec = Spec();
  const Json resolved = ExperimentToJson(spec);
  const Json identity = RunIdentity(spec);
  const std::string dir = dir_.File("run");
  const Json r = Run(dir, spec, true);
  EXPECT_EQ(ReadCompleteRun(dir, resolved, identity), r);
  EXPECT_EQ(ReadCompleteRunById(dir, VariantId(resolved)), r);
  EXPECT_TRUE(
      ReadCompleteRun(dir,
                      ExperimentToJson(Spec(Json{{"controller", {{"kd", 1}}}})),
                      identity)
          .is_null());
  EXPECT_TRUE(ReadCompleteRunById(dir, "0123456789abcdef").is_null());

  auto with = [&](const std::function<void(Json&)>& edit) {
    Json e = r;
    edit(e);
    fs::create_directories(dir_.File("edited"));
    dir_.Write("edited/result.json", DumpJson(e));
    dir_.Write("edited/trace.csv", ReadAll(dir + "/trace.csv"));
    return ReadCompleteRun(dir_.File("edited"), resolved, identity);
  };
  EXPECT_EQ(with([](Json&) {}), r);  // an exact copy is complete
  EXPECT_TRUE(with([](Json& e) { e["metrics"] = Json::object(); }).is_null());
  EXPECT_TRUE(with([](Json& e) { e["metrics"]["ah"] = 0.0; }).is_null());
  EXPECT_TRUE(with([](Json& e) { e["status"] = "ok "; }).is_null());
  EXPECT_TRUE(with([](Json& e) { e.erase("content_fnv1a64"); }).is_null());
  // An older version's result: no checksums at all.
  EXPECT_TRUE(with([](Json& e) {
                e.erase("content_fnv1a64");
                e.erase("spec_fnv1a64");
                e.erase("trace_csv");
              }).is_null());
  // Edited consistently (checksum recomputed) but the spec is another.
  EXPECT_TRUE(with([](Json& e) {
                e["spec"]["controller"]["kd"] = 1.0;
                e["content_fnv1a64"] = ResultContentChecksum(e);
              }).is_null());
  // The trace it names is missing or has another size.
  fs::remove(dir + "/trace.csv");
  EXPECT_TRUE(ReadCompleteRun(dir, resolved, identity).is_null());
  dir_.Write("run/trace.csv", "t\n0\n");
  EXPECT_TRUE(ReadCompleteRun(dir, resolved, identity).is_null());
  fs::remove(dir + "/result.json");
  EXPECT_TRUE(ReadCompleteRun(dir, resolved, identity).is_null());
}

// A result is reused only under the identity it was built with: the model
// file edited since (same spec) is not that run's result, and says why.
TEST_F(ResultTest, ACompleteResultOfOtherInputsIsNotReusedAndSaysWhy) {
  const ExperimentSpec spec = Spec();
  const Json resolved = ExperimentToJson(spec);
  const std::string dir = dir_.File("run");
  const Json r = Run(dir, spec, false);
  EXPECT_EQ(r["identity"], RunIdentity(spec));
  EXPECT_EQ(r["identity"]["files"].size(), 1u);
  EXPECT_TRUE(r["identity"]["files"].contains("spring.xml"));
  std::vector<std::string> why = {"stale"};
  EXPECT_EQ(ReadCompleteRun(dir, resolved, RunIdentity(spec), &why), r);
  EXPECT_TRUE(why.empty());
  dir_.Write("spring.xml", std::string(kSpringExampleMjcf) + "<!-- k -->\n");
  const Json now = RunIdentity(spec);
  EXPECT_NE(now, r["identity"]);
  EXPECT_TRUE(ReadCompleteRun(dir, resolved, now, &why).is_null());
  EXPECT_EQ(why, std::vector<std::string>{"spring.xml changed"});
  // A result without an identity (an older ortholab's) is not reused either.
  Json old = r;
  old.erase("identity");
  old["content_fnv1a64"] = ResultContentChecksum(old);
  dir_.Write("run/result.json", DumpJson(old));
  EXPECT_TRUE(ReadCompleteRun(dir, resolved, now, &why).is_null());
  EXPECT_EQ(why, std::vector<std::string>{"no identity (an older result)"});
}

// A run that fails once it has started (the model, the controller or the
// disk) leaves none of the earlier run's files, whatever the options.
TEST_F(ResultTest, ARunThatDiesAfterItStartsLeavesNoEarlierResult) {
  const std::string dir = dir_.File("run");
  const ExperimentSpec spec = Spec();
  for (bool input_errors_are_results : {false, true}) {
    Run(dir, spec, true);
    ASSERT_TRUE(fs::exists(dir + "/result.json"));
    RunFolderOptions o;
    o.trace = true;
    o.input_errors_are_results = input_errors_are_results;
    EXPECT_THROW(RunIntoFolder(
                     dir, spec,
                     []() -> const mjModel* {
                       throw std::runtime_error("the controller threw");
                     },
                     o),
                 std::runtime_error);
    EXPECT_TRUE(Entries(dir).empty()) << input_errors_are_results;
  }
  // An InputError of the run (a signal the model lacks) that propagates
  // (`run`) leaves nothing either.
  Run(dir, spec, true);
  ExperimentSpec bad = Spec(Json::parse(
      R"({"safety": {"limits": [{"signal": "nope", "max_abs": 5}]}})"));
  ModelPtr model = LoadExperimentModel(bad);
  EXPECT_THROW(RunIntoFolder(
                   dir, bad, [&]() { return model.get(); }, RunFolderOptions()),
               InputError);
  EXPECT_TRUE(Entries(dir).empty());
}

TEST_F(ResultTest, VerifyResultNamesWhatFails) {
  const std::string dir = dir_.File("run");
  Run(dir, Spec(), true);
  Json r;
  std::string why;
  ASSERT_TRUE(VerifyResult(dir, &r, &why)) << why;
  EXPECT_EQ(r["status"], "ok");
  const std::string text = ReadAll(dir + "/result.json");
  const Json good = Json::parse(text);
  auto edited = [&](const std::function<void(Json&)>& edit) {
    Json e = good;
    edit(e);
    dir_.Write("run/result.json", DumpJson(e));
    std::string w;
    Json out;
    EXPECT_FALSE(VerifyResult(dir, &out, &w));
    return w;
  };
  // Edited by hand, checksum untouched: a metric, the status.
  EXPECT_NE(edited([](Json& e) {
              e["metrics"]["steady_error"] = 0.0;
            }).find("content_fnv1a64 does not match"),
            std::string::npos);
  EXPECT_NE(edited([](Json& e) { e["status"] = "bogus"; }).find("status"),
            std::string::npos);
  EXPECT_NE(edited([](Json& e) { e.erase("spec"); }).find("spec"),
            std::string::npos);
  dir_.Write("run/result.json", text);
  // A one-byte change of the trace, same size: only the hash sees it, and
  // resume (ReadCompleteRun) hashes it.
  std::string trace = ReadAll(dir + "/trace.csv");
  trace[trace.size() - 2] = trace[trace.size() - 2] == '1' ? '2' : '1';
  dir_.Write("run/trace.csv", trace);
  EXPECT_TRUE(VerifyResult(dir, &r, &why));
  VerifyOptions hashed;
  hashed.trace_checksum = true;
  EXPECT_FALSE(VerifyResult(dir, &r, &why, hashed));
  EXPECT_NE(why.find("trace.csv does not match"), std::string::npos) << why;
  EXPECT_TRUE(
      ReadCompleteRun(dir, ExperimentToJson(Spec()), RunIdentity(Spec()))
          .is_null());
  fs::remove(dir + "/result.json");
  EXPECT_FALSE(VerifyResult(dir, &r, &why));
  EXPECT_EQ(why, "no result.json");
}

TEST_F(ResultTest, EveryStatusOfAFailedRunIsAValidResult) {
  for (const std::string& status : RunStatusNames()) {
    Json doc = ErrorResultJson(Json{{"name", "x"}}, "m");
    doc["status"] = status;
    doc["spec_fnv1a64"] = SpecChecksum(doc["spec"]);
    doc["content_fnv1a64"] = ResultContentChecksum(doc);
    dir_.Write("s/result.json", DumpJson(doc));
    Json r;
    std::string why;
    EXPECT_TRUE(VerifyResult(dir_.File("s"), &r, &why)) << status << why;
  }
  EXPECT_EQ(RunStatusNames().size(), 7u);
}

TEST_F(ResultTest, HostileResultFilesAreIncompleteNotACrash) {
  const Json resolved = ExperimentToJson(Spec());
  const Json identity = RunIdentity(Spec());
  for (const std::string& text :
       {std::string(100000, '[') + std::string(100000, ']'),
        std::string("{\"status\": \"ok\", \"metrics\": 1}"), std::string(""),
        std::string("{\"a\": 1, \"a\": 2}"), std::string("[1e999]")}) {
    dir_.Write("hostile/result.json", text);
    EXPECT_TRUE(
        ReadCompleteRun(dir_.File("hostile"), resolved, identity).is_null());
    EXPECT_TRUE(ReadCompleteRunById(dir_.File("hostile"), "x").is_null());
  }
  fs::remove(dir_.File("hostile/result.json"));
  fs::create_directories(dir_.File("hostile/result.json"));  // a folder
  EXPECT_TRUE(
      ReadCompleteRun(dir_.File("hostile"), resolved, identity).is_null());
}

TEST_F(ResultTest, CopyRunFolderCopiesEveryFileAndChecksTheTrace) {
  const std::string from = dir_.File("from"), to = dir_.File("to");
  Run(from, Spec(), true);
  CopyRunFolder(from, to);
  for (const char* f : {"result.json", "timing.json", "trace.csv"})
    EXPECT_EQ(ReadAll(to + "/" + f), ReadAll(from + "/" + f)) << f;
  // A timing.json of another run is not copied.
  Run(dir_.File("other"), Spec(Json{{"controller", {{"kd", 1600}}}}), false);
  fs::copy_file(dir_.File("other/timing.json"), from + "/timing.json",
                fs::copy_options::overwrite_existing);
  CopyRunFolder(from, dir_.File("to2"));
  EXPECT_EQ(Entries(dir_.File("to2")),
            (std::set<std::string>{"result.json", "trace.csv"}));
  // A trace of the right size but other bytes fails, and leaves no result.
  std::string trace = ReadAll(from + "/trace.csv");
  trace[trace.size() - 2] = trace[trace.size() - 2] == '1' ? '2' : '1';
  dir_.Write("from/trace.csv", trace);
  EXPECT_THROW(CopyRunFolder(from, dir_.File("to3")), std::runtime_error);
  EXPECT_TRUE(Entries(dir_.File("to3")).empty());
}

TEST_F(ResultTest, ASymlinkedRunFolderIsRefused) {
  fs::create_directories(dir_.File("elsewhere"));
  dir_.Write("elsewhere/result.json", "precious");
  fs::create_directory_symlink(dir_.File("elsewhere"), dir_.File("run"));
  EXPECT_THROW(Run(dir_.File("run"), Spec(), true), std::runtime_error);
  EXPECT_EQ(ReadAll(dir_.File("elsewhere/result.json")), "precious");
  EXPECT_EQ(Entries(dir_.File("elsewhere")),
            std::set<std::string>{"result.json"});
}

TEST_F(ResultTest, OrphanedTemporariesOfTheRunFolderAreRemoved) {
  const std::string dir = dir_.File("run");
  Run(dir, Spec(), false);
  const std::string orphan = dir + "/result.json.tmp.4242.0";
  dir_.Write("run/result.json.tmp.4242.0", "{\"trunc");
  struct timespec times[2] = {{time(nullptr) - kOrphanTempAgeS - 60, 0},
                              {time(nullptr) - kOrphanTempAgeS - 60, 0}};
  ASSERT_EQ(utimensat(AT_FDCWD, orphan.c_str(), times, 0), 0);
  Run(dir, Spec(), false);
  EXPECT_FALSE(fs::exists(orphan));
  EXPECT_EQ(Entries(dir),
            (std::set<std::string>{"result.json", "timing.json"}));
}

TEST_F(ResultTest, RunFilesAreMode0644) {
  const mode_t old = umask(077);
  Run(dir_.File("run"), Spec(), true);
  umask(old);
  for (const char* f : {"result.json", "timing.json", "trace.csv"}) {
    struct stat st;
    ASSERT_EQ(stat(dir_.File(std::string("run/") + f).c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 07777, 0644u) << f;
  }
}

}  // namespace
}  // namespace ortholab
