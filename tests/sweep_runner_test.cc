#include "sweep/sweep_runner.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <tuple>

#include "controllers/impedance.h"
#include "controllers/registry.h"
#include "core/error.h"
#include "core/files.h"
#include "report/pivot.h"
#include "report/result.h"
#include "report/results_dir.h"
#include "report/results_store.h"
#include "store_test_util.h"
#include "sweep/evaluate.h"
#include "sweep/sweep_spec.h"
#include "sweep_test_fixture.h"
#include "test_util.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;
using testing::Ids;
using testing::kSweepSpec;
using testing::ReadAll;
using testing::SweepInputsTest;
using testing::SweepRunnerTest;
using testing::TempDir;

TEST_F(SweepRunnerTest, VariantsInGridOrderWithStableIds) {
  std::string csv = Run("a", 1);
  std::istringstream lines(csv);
  std::string header;
  std::getline(lines, header);
  EXPECT_EQ(
      header.rfind("index,id,controller.bd,controller.kd,status,message,", 0),
      0u)
      << header;
  std::vector<std::string> rows;
  for (std::string l; std::getline(lines, l);) rows.push_back(l);
  ASSERT_EQ(rows.size(), 6u);
  // Grid keys are in path order (bd, kd); the first axis varies slowest.
  EXPECT_NE(rows[0].find(",50,200,ok,"), std::string::npos) << rows[0];
  EXPECT_NE(rows[1].find(",50,800,ok,"), std::string::npos) << rows[1];
  EXPECT_NE(rows[3].find(",100,200,ok,"), std::string::npos) << rows[3];
  // Each variant's folder is named by the hash of its resolved spec.
  Json summary = Json::parse(ReadAll(dir_.File("a/summary.json")));
  std::set<std::string> ids;
  for (const auto& v : summary["variants"]) {
    std::string id = v["id"];
    ids.insert(id);
    Json result = Json::parse(ReadAll(dir_.File("a/" + id + "/result.json")));
    EXPECT_EQ(VariantId(result["spec"]), id);
    EXPECT_EQ(result["spec"]["controller"]["kd"], v["params"]["controller.kd"]);
  }
  EXPECT_EQ(ids.size(), 6u);
  // The same sweep elsewhere gets the same ids.
  Run("b", 1);
  EXPECT_EQ(ReadAll(dir_.File("b/summary.json")),
            ReadAll(dir_.File("a/summary.json")));
}

TEST_F(SweepRunnerTest, SummariesAreByteIdenticalForAnyJobCount) {
  std::string one = Run("j1", 1);
  std::string two = Run("j2", 2);
  std::string four = Run("j4", 4);
  EXPECT_EQ(one, two);
  EXPECT_EQ(one, four);
  EXPECT_EQ(ReadAll(dir_.File("j1/summary.json")),
            ReadAll(dir_.File("j2/summary.json")));
  // Every result.json too, checksums included.
  const Json summary = Json::parse(ReadAll(dir_.File("j1/summary.json")));
  for (const auto& v : summary["variants"]) {
    const std::string id = v["id"];
    const std::string r1 = ReadAll(dir_.File("j1/" + id + "/result.json"));
    EXPECT_NE(r1.find("\"content_fnv1a64\""), std::string::npos);
    EXPECT_EQ(ReadAll(dir_.File("j4/" + id + "/result.json")), r1) << id;
  }
}

TEST_F(SweepRunnerTest, RerunSkipsCompleteResultsAndRedoesMissingOnes) {
  std::string clean = Run("r", 2);
  // Simulate an interrupted run: two results gone, a stray temporary left.
  Json summary = Json::parse(ReadAll(dir_.File("r/summary.json")));
  std::string gone1 = summary["variants"][1]["id"],
              gone2 = summary["variants"][4]["id"];
  fs::remove_all(dir_.File("r/" + gone1));
  fs::remove(dir_.File("r/" + gone2 + "/result.json"));
  dir_.Write("r/" + gone2 + "/result.json.tmp.123.0", "{\"trunc");
  fs::remove(dir_.File("r/summary.csv"));
  ExpectResumeRestores(2, 4, clean);
}

TEST_F(SweepRunnerTest, FailedVariantsAreRowsAndTheSweepGoesOn) {
  // md = -1 is rejected by the spec (error row); timestep 0.05 diverges.
  std::string csv = Run("f", 2, {"controller.md=-1,1", "timestep=0.05,0.001"});
  Json summary = Json::parse(ReadAll(dir_.File("f/summary.json")));
  std::map<std::string, int> statuses;
  for (const auto& v : summary["variants"]) statuses[v["status"]]++;
  EXPECT_GT(statuses["error"], 0) << csv;
  EXPECT_GT(statuses["diverged"], 0) << csv;
  EXPECT_GT(statuses["ok"], 0) << csv;
  EXPECT_NE(csv.find("controller.md: expected a number > 0, got -1"),
            std::string::npos)
      << csv;
}

// A variant a streamed plan cannot make (its draw at a grid point that
// lacks the drawn field, or a draw that is no finite number) is that
// variant's `error` result naming the field, found when it is reached; the
// sweep goes on, in both layouts, and resumes to the same summary.
TEST_F(SweepRunnerTest, AVariantTheBaseRejectsIsItsErrorAndTheSweepGoesOn) {
  const std::string controller =
      R"("type": "impedance", "md": 1, "bd": 100, "x_d_m": 0)";
  const std::string file = dir_.Write("draws.json", R"({"base": "sweep.json",
    "sweep": {"grid": {"controller": {"values": [
      {)" + controller + R"(, "kd": 800},
      {)" + controller + R"(},
      {)" + controller + R"(, "kd": 1e308}]}}},
    "uncertainty": {"seed": 3, "draws": 2, "parameters": {
      "controller.kd": {"relative": [1, 2]}}}})");
  for (const bool folders : {false, true}) {
    layout_folders_ = folders;
    const std::string out = folders ? "rejected_folders" : "rejected_store";
    const SweepPlan plan = LoadSweepPlan(file, {}, {}, {});
    ASSERT_EQ(plan.sweep.size(), 6);
    const SweepOutcome first = RunSweep(plan, Options(out, 2));
    EXPECT_EQ(first.ran, 6);
    EXPECT_EQ(first.not_ok, 4);
    WriteSweepSummary(dir_.File(out));
    const std::string csv = ReadAll(dir_.File(out + "/summary.csv"));
    const Json summary = Json::parse(ReadAll(dir_.File(out + "/summary.json")));
    const auto& v = summary["variants"];
    ASSERT_EQ(v.size(), 6u) << csv;
    for (int i = 0; i < 6; ++i) {
      EXPECT_EQ(v[i]["status"], i < 2 ? "ok" : "error") << i << csv;
      if (i < 2) continue;
      const std::string message = v[i]["message"];
      EXPECT_NE(
          message.find("draws.json: uncertainty.parameters.controller.kd: "),
          std::string::npos)
          << message;
      EXPECT_NE(message.find(i < 4 ? "no such field 'controller.kd'"
                                   : "not a finite number"),
                std::string::npos)
          << message;
      EXPECT_TRUE(v[i]["params"]["controller.kd"].is_null()) << i;
    }
    // A resume keeps them (and runs none of the ok ones again).
    const SweepOutcome again = RunSweep(plan, Options(out, 2));
    EXPECT_EQ(again.ran + again.skipped, 6);
    EXPECT_GE(again.skipped, 2);
    WriteSweepSummary(dir_.File(out));
    EXPECT_EQ(ReadAll(dir_.File(out + "/summary.csv")), csv);
  }
  EXPECT_EQ(ReadAll(dir_.File("rejected_folders/summary.csv")),
            ReadAll(dir_.File("rejected_store/summary.csv")));
}

TEST_F(SweepRunnerTest, OnVariantIsCalledOncePerVariantRunOrReused) {
  std::vector<std::tuple<int64_t, int64_t, bool>> calls;
  SweepOptions o = Options("cb", 2);
  o.on_variant = [&](int64_t done, int64_t total, bool ok) {
    calls.emplace_back(done, total, ok);
  };
  const SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
  RunSweep(plan, o);
  ASSERT_EQ(calls.size(), 6u);
  for (size_t i = 0; i < calls.size(); ++i) {
    EXPECT_EQ(std::get<0>(calls[i]), static_cast<int64_t>(i) + 1);
    EXPECT_EQ(std::get<1>(calls[i]), 6);
    EXPECT_TRUE(std::get<2>(calls[i]));
  }
  // A rerun reuses every variant, and says so for each.
  calls.clear();
  RunSweep(plan, o);
  EXPECT_EQ(calls.size(), 6u);
}

TEST_F(SweepRunnerTest, EvaluateVariantRunsOnceThenReusesItsFolder) {
  Json doc = Json::parse(kSweepSpec);
  doc.erase("sweep");
  ModelCache models;
  const std::string parent = dir_.File("eval");
  const VariantEvaluation first =
      EvaluateVariant(doc, spec_, parent, &models, /*trace=*/true);
  EXPECT_FALSE(first.reused);
  EXPECT_TRUE(first.ok());
  EXPECT_EQ(first.id, VariantId(ExperimentToJson(ParseExperiment(doc, spec_))));
  EXPECT_TRUE(fs::exists(parent + "/" + first.id + "/trace.csv"));
  const VariantEvaluation again =
      EvaluateVariant(doc, spec_, parent, &models, /*trace=*/true);
  EXPECT_TRUE(again.reused);
  EXPECT_EQ(again.result, first.result);

  // A document the spec rejects is an error result named by the document,
  // reused as well.
  doc["controller"]["md"] = -1;
  const VariantEvaluation bad =
      EvaluateVariant(doc, spec_, parent, &models, /*trace=*/false);
  EXPECT_FALSE(bad.reused);
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.id, VariantId(doc));
  EXPECT_EQ(bad.result["status"], "error");
  EXPECT_NE(bad.result["message"].get<std::string>().find("controller.md"),
            std::string::npos);
  EXPECT_TRUE(
      EvaluateVariant(doc, spec_, parent, &models, /*trace=*/false).reused);
}

TEST_F(SweepRunnerTest, ResumeRerunsAResultThatWasEmptiedOrEdited) {
  const std::string clean = Run("r", 2);
  const std::vector<std::string> ids = Ids(dir_.File("r/summary.json"));
  // One result's metrics emptied, another's metric edited, a third edited
  // with its checksum recomputed but its spec changed: none is trusted.
  auto edit = [&](const std::string& id, const std::function<void(Json&)>& f) {
    const std::string path = dir_.File("r/" + id + "/result.json");
    Json r = Json::parse(ReadAll(path));
    f(r);
    dir_.Write("r/" + id + "/result.json", DumpJson(r));
  };
  edit(ids[0], [](Json& r) { r["metrics"] = Json::object(); });
  edit(ids[2], [](Json& r) { r["metrics"]["ah"] = 0.0; });
  edit(ids[3], [](Json& r) {
    r["spec"]["duration"] = 9.0;
    r["content_fnv1a64"] = ResultContentChecksum(r);
  });
  ExpectResumeRestores(3, 3, clean);
}

TEST_F(SweepInputsTest, ResumeRerunsExactlyTheVariantsWhoseFilesChanged) {
  EXPECT_EQ(Run("r").ran, 4);
  EXPECT_EQ(Run("r").skipped, 4);
  // The stiffness in b's included file: b's two variants, and why.
  Stiffness("3000");
  SweepOutcome again = Run("r");
  EXPECT_EQ(again.ran, 2);
  EXPECT_EQ(again.skipped, 2);
  EXPECT_EQ(again.rerun, 2);
  EXPECT_EQ(again.rerun_message, "2 variants rerun: parts/b_body.xml changed");
  ExpectSameAsFresh("r", "fresh1");
  // A CSV reference: the two variants that read r2.csv.
  dir_.Write("r2.csv", "t,f\n0,0\n0.1,25\n");
  again = Run("r");
  EXPECT_EQ(again.ran, 2);
  EXPECT_EQ(again.rerun_message, "2 variants rerun: r2.csv changed");
  ExpectSameAsFresh("r", "fresh2");
  EXPECT_EQ(Run("r").ran, 0);
}

// pid3's `controller.model`: its own file, a declared file field.
TEST(SweepControllerFileTest, AControllersModelFileReRunsItsVariants) {
  TempDir dir;
  const ControllerEntry* pid3 = FindController("pid3");
  ASSERT_NE(pid3, nullptr);
  dir.Write("arm.xml", pid3->example_mjcf);
  dir.Write("m1.xml", pid3->example_mjcf);
  dir.Write("m2.xml", pid3->example_mjcf);
  Json doc = {
      {"name", "arm"},
      {"model", "arm.xml"},
      {"duration", 0.02},
      {"controller", pid3->example_config},
      {"reference", {{"type", "constant"}, {"value", 0.1}}},
      {"metrics", {{"signal", "q1"}, {"reference", "ref"}}},
      {"sweep", {{"grid", {{"controller.model", {"m1.xml", "m2.xml"}}}}}}};
  doc["controller"]["type"] = "pid3";
  const std::string spec = dir.Write("s.json", doc.dump());
  SweepOptions o;
  o.out_dir = dir.File("out");
  o.jobs = 1;
  o.progress = false;
  EXPECT_EQ(RunSweep(LoadSweepPlan(spec, {}, {}, {}), o).ran, 2);
  dir.Write("m2.xml", pid3->example_mjcf + std::string("<!-- edited -->\n"));
  const SweepOutcome again = RunSweep(LoadSweepPlan(spec, {}, {}, {}), o);
  EXPECT_EQ(again.ran, 1);
  EXPECT_EQ(again.skipped, 1);
  EXPECT_EQ(again.rerun_message, "1 variant rerun: m2.xml changed");
}

TEST_F(SweepRunnerTest, ADifferentPlanInTheSameFolderIsRefusedUnlessForced) {
  const std::string first = Run("p", 1);
  const std::string plan_text = ReadAll(dir_.File("p/sweep.json"));
  SweepPlan other = LoadSweepPlan(spec_, {"controller.md=0.5,2"}, {}, {});
  try {
    RunSweep(other, Options("p", 1));
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "--out");
    EXPECT_EQ(e.message().rfind(dir_.File("p") + " holds", 0), 0u) << e.what();
    EXPECT_NE(e.message().find("different sweep"), std::string::npos)
        << e.what();
    EXPECT_NE(e.message().find("--force"), std::string::npos) << e.what();
  }
  EXPECT_THROW(CheckSweepFolder(other, dir_.File("p"), false), InputError);
  EXPECT_EQ(ReadAll(dir_.File("p/sweep.json")), plan_text);
  EXPECT_EQ(ReadAll(dir_.File("p/summary.csv")), first);
  // The same sweep, its file named by another path, resumes.
  const std::string relative = fs::relative(spec_, fs::current_path()).string();
  SweepOutcome same =
      RunSweep(LoadSweepPlan(relative, {}, {}, {}), Options("p", 1));
  EXPECT_EQ(same.ran, 0);
  EXPECT_EQ(ReadAll(dir_.File("p/sweep.json")), plan_text);
  CheckSweepFolder(other, dir_.File("p"), true);
  // --force replaces the plan and drops the old summary.
  SweepOptions o = Options("p", 1);
  o.force = true;
  o.shard_count = 2;  // a shard: no summary is written after it
  RunSweep(other, o);
  EXPECT_NE(ReadAll(dir_.File("p/sweep.json")), plan_text);
  EXPECT_FALSE(fs::exists(dir_.File("p/summary.csv")));
  EXPECT_FALSE(fs::exists(dir_.File("p/summary.json")));
}

TEST_F(SweepRunnerTest, AnOutputFolderHoldingAnInputIsRefusedUntouched) {
  // `refused(plan, out, file)`: RunSweep (with --force too) and the
  // --slurm path's CheckSweepFolder refuse `out`, naming `file` and --out,
  // and write nothing.
  auto refused = [&](const SweepPlan& plan, const std::string& out,
                     const std::string& file) {
    SCOPED_TRACE(out + " holding " + file);
    const std::string before = ReadAll(file);
    std::set<std::string> listing;
    for (const auto& e : fs::recursive_directory_iterator(dir_.File(out)))
      listing.insert(e.path().string());
    for (bool force : {false, true}) {
      SweepOptions o = Options(out, 1);
      o.force = force;
      const InputError e = testing::ErrorOf([&] { RunSweep(plan, o); });
      EXPECT_EQ(e.file(), "--out");
      EXPECT_EQ(e.message().rfind(dir_.File(out) + " holds " +
                                      fs::canonical(file).string() + " (",
                                  0),
                0u)
          << e.what();
      EXPECT_NE(e.message().find("not with --force either"), std::string::npos)
          << e.what();
      EXPECT_EQ(testing::ErrorOf([&] {
                  CheckSweepFolder(plan, dir_.File(out), force);
                }).file(),
                "--out");
    }
    EXPECT_EQ(ReadAll(file), before);
    std::set<std::string> after;
    for (const auto& e : fs::recursive_directory_iterator(dir_.File(out)))
      after.insert(e.path().string());
    EXPECT_EQ(after, listing);
  };
  // The user's own sweep.json in --out: the plan would overwrite it.
  refused(LoadSweepPlan(spec_, {}, {}, {}), ".", spec_);
  // A sweep file's base experiment, the MJCF, a CSV reference, a model an
  // axis names, each in the folder given as --out.
  Json doc = Json::parse(kSweepSpec);
  doc.erase("sweep");
  doc["model"] = "in/spring.xml";
  doc["reference"] = {
      {"type", "csv"}, {"file", "refs/ref.csv"}, {"column", "f"}};
  const std::string model = dir_.Write("in/spring.xml", kSpringExampleMjcf);
  const std::string csv = dir_.Write("refs/ref.csv", "t,f\n0,40\n1,40\n");
  const std::string base = dir_.Write("base/base.json", doc.dump());
  dir_.Write("axis/other.xml", kSpringExampleMjcf);
  const std::string file = dir_.Write(
      "plan.json",
      R"({"base": "base/base.json", "sweep": {"grid": {"controller.kd": [1, 2]}}})");
  const SweepPlan plan = LoadSweepPlan(file, {}, {}, {});
  refused(plan, "base", base);
  refused(plan, "in", model);
  refused(plan, "refs", csv);
  refused(LoadSweepPlan(file, {"model=in/spring.xml,axis/other.xml"}, {}, {}),
          "axis", dir_.File("axis/other.xml"));
  // A folder holding none of them runs.
  EXPECT_EQ(RunSweep(plan, Options("fresh", 1)).ran, 2);
}

TEST_F(SweepRunnerTest, AHostilePlanInTheFolderIsRefusedNotACrash) {
  SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
  for (const std::string& text :
       {"{\"head\": " + std::string(100000, '[') + ",\n",
        std::string("{\"head\": {},\n\"variants\": [\n{\"id\": 5}\n]}\n"),
        std::string("garbage")}) {
    dir_.Write("h/sweep.json", text);
    EXPECT_THROW(RunSweep(plan, Options("h", 1)), InputError);
    EXPECT_THROW(MergeSweeps({dir_.File("h")}, dir_.File("hm")), InputError);
    EXPECT_FALSE(fs::exists(dir_.File("hm")));
  }
}

TEST_F(SweepRunnerTest, OrphanedTemporariesAreRemovedLiveOnesKept) {
  Run("o", 1);
  const std::vector<std::string> ids = Ids(dir_.File("o/summary.json"));
  // A day-old orphan in the sweep folder and one in a variant that reruns.
  fs::remove(dir_.File("o/" + ids[1] + "/result.json"));
  for (const std::string& name : {std::string("summary.csv.tmp.999.s3"),
                                  ids[1] + "/result.json.tmp.999.7"}) {
    const std::string path = dir_.Write("o/" + name, "partial");
    struct timespec t[2] = {{time(nullptr) - kOrphanTempAgeS - 60, 0},
                            {time(nullptr) - kOrphanTempAgeS - 60, 0}};
    ASSERT_EQ(utimensat(AT_FDCWD, path.c_str(), t, 0), 0);
  }
  // A live writer's temporary (this process): kept.
  AtomicFileWriter live(dir_.File("o/notes.txt"));
  SweepPlan plan = LoadSweepPlan(spec_, {}, {}, {});
  EXPECT_EQ(RunSweep(plan, Options("o", 1)).ran, 1);
  int temporaries = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir_.File("o")))
    temporaries += IsTemporaryName(e.path().filename().string());
  EXPECT_EQ(temporaries, 1);
  live.Commit();
  EXPECT_TRUE(fs::exists(dir_.File("o/notes.txt")));
}

// A sweep file's pivot travels to sweep.json and summary.json, where
// `table` and the report find it; it is not part of the plan's identity.
TEST_F(SweepRunnerTest, APivotHintIsKeptInTheSummaryAndChecked) {
  dir_.Write("base.json", Json::parse(kSweepSpec).dump());
  auto sweep_file = [&](const Json& pivot) {
    Json doc = {
        {"base", "base.json"},
        {"sweep",
         {{"grid",
           {{"controller.kd", {200, 800}}, {"controller.bd", {50, 100}}}}}}};
    if (!pivot.is_null()) doc["pivot"] = pivot;
    return dir_.Write("pivot_sweep.json", doc.dump());
  };
  const Json pivot = {{"rows", "controller.bd"},
                      {"cols", "controller.kd"},
                      {"metrics", {"steady_error"}},
                      {"title", "damping x stiffness"}};
  SweepPlan plan = LoadSweepPlan(sweep_file(pivot), {}, {}, {});
  EXPECT_EQ(plan.pivot, pivot);
  RunSweep(plan, Options("with_pivot", 1));
  WriteSweepSummary(dir_.File("with_pivot"));
  Json head =
      Json::parse(ReadAll(dir_.File("with_pivot/summary.json")))["head"];
  EXPECT_EQ(head["pivot"], pivot);
  // Another pivot over the same runs is the same plan: no --force needed.
  Json other = pivot;
  other["rows"] = "status";
  RunSweep(LoadSweepPlan(sweep_file(other), {}, {}, {}),
           Options("with_pivot", 1));
  const std::string plan_text = ReadAll(dir_.File("with_pivot/sweep.json"));
  EXPECT_EQ(
      Json::parse(plan_text.substr(9, plan_text.find('\n') - 10))["pivot"],
      other);

  for (const auto& [bad, path] : std::vector<std::pair<Json, std::string>>{
           {{{"rows", "controller.md"}}, "pivot.rows"},
           {{{"rows", "status"}, {"agg", "median"}}, "pivot.agg"},
           {{{"rows", "status"}, {"colour", "red"}}, "pivot.colour"}}) {
    try {
      LoadSweepPlan(sweep_file(bad), {}, {}, {});
      ADD_FAILURE() << "expected an InputError for " << bad.dump();
    } catch (const InputError& e) {
      EXPECT_EQ(e.path(), path) << e.what();
    }
  }
}

// Fields the resolved spec leaves out while they have their default are
// swept like any other.
TEST_F(SweepRunnerTest, OmittedFieldsCanBeSwept) {
  SweepPlan plan = LoadSweepPlan(spec_, {"sensors.delay_steps=0,2"}, {}, {});
  Json doc = VariantDocument(plan, plan.sweep.size() - 1);
  EXPECT_EQ(doc["sensors"]["delay_steps"], 2);
  plan =
      LoadSweepPlan(spec_, {"metrics.windows.0.from_peak=false,true"}, {}, {});
  EXPECT_EQ(VariantDocument(plan, plan.sweep.size() -
                                      1)["metrics"]["windows"][0]["from_peak"],
            true);
}

TEST_F(SweepRunnerTest, BadAxesAreInputErrorsNamingThePath) {
  auto error_of = [&](const std::vector<std::string>& grid) {
    try {
      LoadSweepPlan(spec_, grid, {}, {});
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of({"controller.kdd=1,2"}).find("controller.kdd"),
            std::string::npos);
  EXPECT_NE(error_of({"controller.md=abc,def"}).find("controller.md"),
            std::string::npos);
  EXPECT_NE(error_of({"controller.kd=1,2"}).find("another axis"),
            std::string::npos);
}

// The store layout (the default): the results in DIR/results.sqlite and no
// folder per variant; the summary and every result's bytes as in today's
// layout.
TEST_F(SweepRunnerTest, TheStoreLayoutHoldsEveryResultWithoutAFolder) {
  const std::string folders = Run("f", 2);
  layout_folders_ = false;
  EXPECT_EQ(Run("s", 2), folders);
  EXPECT_EQ(ReadAll(dir_.File("s/summary.json")),
            ReadAll(dir_.File("f/summary.json")));
  for (const auto& e : fs::directory_iterator(dir_.File("s")))
    EXPECT_FALSE(e.is_directory()) << e.path();
  const ResultsStore store = ResultsStore::OpenReadOnly(dir_.File("s"));
  EXPECT_EQ(store.Count(), 6);
  // --layout folders fills the store too, with the files' exact bytes.
  const ResultsStore mirror = ResultsStore::OpenReadOnly(dir_.File("f"));
  store.ForEach([&](const StoredRun& r) {
    EXPECT_EQ(r.result, ReadAll(dir_.File("f/" + r.id + "/result.json")));
    EXPECT_EQ(r.timing.empty(), false);
    EXPECT_EQ(mirror.FindByIndex(r.index)->result, r.result);
    EXPECT_FALSE(r.folder);
  });
}

// One worker runs every variant on its kept model/data pair: variants that
// change their model (a mass, a timestep) and one on another model of the
// same sizes each give the bytes of the variant swept alone.
TEST_F(SweepRunnerTest, AWorkersVariantsLeaveNothingToTheNext) {
  std::string stiff = kSpringExampleMjcf;
  stiff.replace(stiff.find("stiffness=\"800\""), 15, "stiffness=\"3000\"");
  dir_.Write("stiff.xml", stiff);
  // The plan of these axes' values.
  auto plan = [&](const std::string& mass, const std::string& dt,
                  const std::string& model) {
    spec_ = dir_.Write("leak.json", R"({
      "name": "leak", "model": "spring.xml", "duration": 0.1,
      "controller": {"type": "impedance", "md": 1, "bd": 100, "kd": 800},
      "reference": {"type": "step", "final": 40},
      "metrics": {"signal": "force", "reference": "ref"},
      "environment": {"initial": [{"element": "body", "name": "carriage",
                                   "field": "mass", "value": 1.0}]},
      "sweep": {"grid": {"environment.initial.0.value": [)" +
                                        mass + R"(], "timestep": [)" + dt +
                                        R"(], "model": [)" + model + "]}}}");
  };
  plan("50.0, 1.0", "0.0005, 0.001", R"("spring.xml", "stiff.xml")");
  Run("all", 1);
  const std::vector<std::string> ids = Ids(dir_.File("all/summary.json"));
  ASSERT_EQ(ids.size(), 8u);
  int k = 0;
  for (const char* mass : {"50.0", "1.0"}) {
    for (const char* dt : {"0.0005", "0.001"}) {
      for (const char* model : {R"("spring.xml")", R"("stiff.xml")"}) {
        const std::string alone = "alone" + std::to_string(k);
        plan(mass, dt, model);
        Run(alone, 1);
        const std::vector<std::string> one =
            Ids(dir_.File(alone + "/summary.json"));
        ASSERT_EQ(one.size(), 1u);
        // The same spec, wherever the grid's order put it.
        ASSERT_NE(std::find(ids.begin(), ids.end(), one[0]), ids.end());
        EXPECT_EQ(ReadAll(dir_.File(alone + "/" + one[0] + "/result.json")),
                  ReadAll(dir_.File("all/" + one[0] + "/result.json")))
            << mass << " " << dt << " " << model;
        ++k;
      }
    }
  }
}

// A stored result whose bytes no longer match its checksum is run again.
TEST_F(SweepRunnerTest, AnEditedStoredResultIsRunAgain) {
  layout_folders_ = false;
  const std::string clean = Run("r", 2);
  testing::EditStoredField(
      dir_.File("r"), 3, "result", [](const std::string& text) {
        const std::string from = "\"status\": \"ok\"";
        std::string edited = text;
        const size_t at = edited.find(from);
        EXPECT_NE(at, std::string::npos);
        if (at != std::string::npos)
          edited.replace(at, from.size(), "\"status\": \"diverged\"");
        return edited;
      });
  std::string why;
  Json parsed;
  EXPECT_FALSE(VerifyResultText(
      ResultsStore::OpenReadOnly(dir_.File("r")).FindByIndex(3)->result,
      dir_.File("r"), &parsed, &why));
  ExpectResumeRestores(1, 5, clean);
}

// Variants handed to a worker several at a time: one that kills its worker
// (here over its --run-timeout, counted from its own start) is that
// variant's row alone; its batch-mates before it keep their results and
// those after it run again on a new worker, so every row is the one a
// variant-at-a-time sweep writes.
TEST_F(SweepRunnerTest, AVariantKilledInItsBatchCostsOnlyItsOwnRow) {
  layout_folders_ = false;
  Json doc = Json::parse(kSweepSpec);
  doc["sweep"] = {
      {"grid", {{"duration", {0.25, 0.26, 100000, 0.27, 0.28, 0.29}}}}};
  const std::string spec = dir_.Write("long.json", doc.dump());
  auto run = [&](const std::string& out, int64_t batch) {
    SweepPlan plan = LoadSweepPlan(spec, {}, {}, {});
    SweepOptions o = Options(out, 1);
    o.batch_variants = batch;
    o.isolation.run_timeout_s = 0.5;
    const SweepOutcome outcome = RunSweep(plan, o);
    EXPECT_EQ(outcome.ran, 6);
    EXPECT_EQ(outcome.not_ok, 1);
    WriteSweepSummary(dir_.File(out));
    return ReadAll(dir_.File(out + "/summary.json"));
  };
  const std::string batched = run("b", 6);
  EXPECT_EQ(batched, run("one", 1));
  const Json summary = Json::parse(batched);
  ASSERT_EQ(summary["variants"].size(), 6u);
  for (const auto& v : summary["variants"])
    EXPECT_EQ(v["status"], std::string(v["index"] == 2 ? "timeout" : "ok"))
        << v.dump();
}

// kill -9 of a sweep (its parent, and so its workers) in the middle of a
// transaction, then a resume: the summary is the one of a sweep never
// interrupted. Deterministic whatever the load: the sweep commits every 8
// rows (never by time) and stops itself after its 20th variant (16 rows
// committed, 4 in the open transaction), where it is killed.
TEST_F(SweepRunnerTest, AKilledSweepResumesToTheSameSummary) {
  layout_folders_ = false;
  const std::vector<std::string> grid = {"controller.md=0.5:2:10"};  // 60
  const std::string clean = Run("clean", 2, grid);
  const SweepPlan plan = LoadSweepPlan(spec_, grid, {}, {});
  constexpr int64_t kKillAfterVariants = 20, kKillCommitRows = 8;
  SweepOptions stopping = Options("k", 2);
  stopping.commit_rows = kKillCommitRows;
  stopping.commit_s = 1e9;
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  stopping.on_variant = [&](int64_t done, int64_t, bool) {
    if (done != kKillAfterVariants) return;
    const char byte = 1;
    if (::write(ready[1], &byte, 1) != 1) _exit(3);
    for (;;) ::pause();  // until the kill
  };
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(ready[0]);
    RunSweep(plan, stopping);
    _exit(0);
  }
  ::close(ready[1]);
  pollfd wait{ready[0], POLLIN, 0};
  const int polled = ::poll(&wait, 1, 60000);
  char byte = 0;
  const bool stopped = polled == 1 && ::read(ready[0], &byte, 1) == 1;
  ::close(ready[0]);
  ASSERT_EQ(::kill(child, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(stopped) << "the sweep ended before its 20th variant";
  ASSERT_TRUE(WIFSIGNALED(status));
  // Every row committed before the stop (16) is whole; at most the open
  // transaction's 4 are lost.
  const int64_t committed =
      ResultsStore::OpenReadOnly(dir_.File("k")).VerifyRows();
  EXPECT_GE(committed, kKillAfterVariants / kKillCommitRows * kKillCommitRows);
  EXPECT_LE(committed, kKillAfterVariants);
  const SweepOutcome resumed = RunSweep(plan, Options("k", 2));
  EXPECT_EQ(resumed.skipped, committed);
  EXPECT_EQ(resumed.ran, 60 - committed);
  WriteSweepSummary(dir_.File("k"));
  EXPECT_EQ(ReadAll(dir_.File("k/summary.csv")), clean);
  EXPECT_EQ(ReadAll(dir_.File("k/summary.json")),
            ReadAll(dir_.File("clean/summary.json")));
}

// One writer per store: a second sweep into the folder is refused.
TEST_F(SweepRunnerTest, ASecondSweepIntoTheSameFolderIsRefused) {
  layout_folders_ = false;
  Run("w", 1);
  const ResultsStore writer = ResultsStore::OpenForWriting(
      dir_.File("w"), {{"plan_identity", ""}}, true);
  const InputError e = testing::ErrorOf(
      [&] { RunSweep(LoadSweepPlan(spec_, {}, {}, {}), Options("w", 1)); });
  EXPECT_EQ(e.file(), "--out");
  EXPECT_NE(e.message().find("being written by another sweep"),
            std::string::npos)
      << e.what();
}

}  // namespace
}  // namespace ortholab
