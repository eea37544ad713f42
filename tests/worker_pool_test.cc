#include "sweep/worker_pool.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <new>
#include <set>
#include <stdexcept>
#include <vector>

#include "controllers/impedance.h"
#include "core/error.h"
#include "test_util.h"

namespace ortholab {
namespace {

// Sanitizers turn a segfault into their report and an exit: the status is
// crashed either way, the message names the signal only without them.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

// The job of these tests: {"do": WHAT, "n": N} -> {"pid", "n", "count"}
// ("count": jobs this worker ran, its state across jobs).
Json Job(const Json& task) {
  static int count = 0;  // per worker process
  ++count;
  const std::string what = task.value("do", "echo");
  if (what == "segfault") std::raise(SIGSEGV);
  if (what == "abort") std::abort();
  if (what == "exit") std::exit(task.value("code", 0));
  if (what == "throw42") throw 42;
  if (what == "runtime_error") throw std::runtime_error("line one\nline two");
  if (what == "bad_alloc") throw std::bad_alloc();
  if (what == "input_error")
    throw InputError("spec.json", "controller.kp", "expected a number");
  if (what == "check") ORTHOLAB_CHECK(1 + 1 == 3, "arithmetic");
  if (what == "sleep") ::usleep(300000);
  if (what == "loop") {
    for (volatile bool forever = true; forever;) {
    }
  }
  if (what == "allocate") {
    std::vector<char*> blocks;
    for (;;) {
      char* b = new char[8 << 20];
      std::memset(b, 1, 8 << 20);
      blocks.push_back(b);
    }
  }
  return {{"pid", static_cast<int>(::getpid())},
          {"n", task.value("n", 0)},
          {"count", count}};
}

Json Task(const std::string& what, int n = 0) {
  return {{"do", what}, {"n", n}};
}

TEST(WorkerPoolTest, ReusesItsWorkersAcrossJobs) {
  WorkerPool pool(1, Job, 0);
  EXPECT_TRUE(pool.pids().empty());  // forked on first use
  const WorkerReply a = pool.Run(Task("echo", 1), 0);
  const WorkerReply b = pool.Run(Task("echo", 2), 0);
  const WorkerReply c = pool.Run(Task("echo", 3), 0);
  ASSERT_FALSE(a.failed()) << a.message;
  EXPECT_EQ(c.result["n"], 3);
  // One process ran all three, in another process than this one.
  EXPECT_EQ(a.result["pid"], b.result["pid"]);
  EXPECT_EQ(a.result["pid"], c.result["pid"]);
  EXPECT_NE(a.result["pid"].get<int>(), static_cast<int>(::getpid()));
  EXPECT_EQ(c.result["count"], 3);
  ASSERT_EQ(pool.pids().size(), 1u);
  EXPECT_EQ(pool.pids()[0], a.pid);
}

TEST(WorkerPoolTest, RunsJobsOnSeveralWorkersAtOnce) {
  WorkerPool pool(2, Job, 0);
  const auto start = std::chrono::steady_clock::now();
  pool.Submit(Task("sleep", 1), 1, 0);
  pool.Submit(Task("sleep", 2), 2, 0);
  EXPECT_FALSE(pool.HasIdle());
  const WorkerReply a = pool.Wait();
  const WorkerReply b = pool.Wait();
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  EXPECT_EQ(a.tag + b.tag, 3);
  EXPECT_NE(a.pid, b.pid);
  // Two 0.3 s jobs side by side, not one after the other.
  EXPECT_LT(wall_s, 0.55);
  EXPECT_EQ(pool.busy(), 0);
  EXPECT_EQ(pool.pids().size(), 2u);
}

TEST(WorkerPoolTest, ACrashCostsOnlyItsJobAndTheWorkerIsReplaced) {
  WorkerPool pool(1, Job, 0);
  const WorkerReply before = pool.Run(Task("echo"), 0);
  const WorkerReply crash = pool.Run(Task("segfault"), 0);
  EXPECT_EQ(crash.status, "crashed");
  if (!kSanitized) {
    EXPECT_EQ(crash.message, "killed by signal SIGSEGV (Segmentation fault)");
  }
  EXPECT_EQ(crash.pid, before.pid);
  EXPECT_TRUE(pool.pids().empty());
  // The next job gets a new worker.
  const WorkerReply after = pool.Run(Task("echo", 7), 0);
  ASSERT_FALSE(after.failed()) << after.message;
  EXPECT_EQ(after.result["n"], 7);
  EXPECT_NE(after.pid, before.pid);
  EXPECT_EQ(after.result["count"], 1);

  const WorkerReply aborted = pool.Run(Task("abort"), 0);
  EXPECT_EQ(aborted.status, "crashed");
  EXPECT_EQ(aborted.message, "killed by signal SIGABRT (Aborted)");
}

TEST(WorkerPoolTest, AnExitWithoutAReplyIsACrash) {
  WorkerPool pool(1, Job, 0);
  const WorkerReply zero = pool.Run(Task("exit"), 0);
  EXPECT_EQ(zero.status, "crashed");
  EXPECT_EQ(zero.message.rfind("exited with status ", 0), 0u) << zero.message;
  Json three = Task("exit");
  three["code"] = 3;
  const WorkerReply r = pool.Run(three, 0);
  EXPECT_EQ(r.status, "crashed");
  if (!kSanitized) {
    EXPECT_EQ(zero.message, "exited with status 0 during the run");
    EXPECT_EQ(r.message, "exited with status 3 during the run");
  }
  EXPECT_FALSE(pool.Run(Task("echo"), 0).failed());
}

TEST(WorkerPoolTest, EveryThrownTypeIsAnErrorOfOneLine) {
  WorkerPool pool(1, Job, 0);
  const WorkerReply std_error = pool.Run(Task("runtime_error"), 0);
  EXPECT_EQ(std_error.status, "error");
  EXPECT_EQ(std_error.message, "line one\\nline two");
  const WorkerReply odd = pool.Run(Task("throw42"), 0);
  EXPECT_EQ(odd.status, "error");
  EXPECT_EQ(odd.message, "threw a non-standard exception");
  // A broken invariant throws, with its file and line.
  const WorkerReply check = pool.Run(Task("check"), 0);
  EXPECT_EQ(check.status, "error");
  EXPECT_NE(check.message.find("worker_pool_test.cc:"), std::string::npos)
      << check.message;
  EXPECT_NE(check.message.find("check failed: 1 + 1 == 3: arithmetic"),
            std::string::npos)
      << check.message;
  // The worker survives what it caught.
  EXPECT_EQ(check.pid, odd.pid);
  // An InputError comes back whole, for `run` to exit 2 with it.
  const WorkerReply input = pool.Run(Task("input_error"), 0);
  EXPECT_EQ(input.status, "error");
  ASSERT_TRUE(input.input_error.has_value());
  EXPECT_EQ((*input.input_error)["file"], "spec.json");
  EXPECT_EQ((*input.input_error)["path"], "controller.kp");
  EXPECT_EQ((*input.input_error)["message"], "expected a number");
}

TEST(WorkerPoolTest, AnEndlessJobIsKilledAtItsTimeout) {
  WorkerPool pool(2, Job, 0);
  pool.Submit(Task("loop"), 1, 0.3);
  pool.Submit(Task("echo", 5), 2, 0.3);
  const WorkerReply first = pool.Wait();
  EXPECT_EQ(first.tag, 2);
  EXPECT_FALSE(first.failed());
  const auto start = std::chrono::steady_clock::now();
  const WorkerReply loop = pool.Wait();
  const double waited_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  EXPECT_EQ(loop.tag, 1);
  EXPECT_EQ(loop.status, "timeout");
  EXPECT_EQ(loop.message,
            "ran over its wall-clock limit of 0.3 s (--run-timeout)");
  EXPECT_LT(waited_s, 5.0);
  EXPECT_EQ(pool.pids().size(), 1u);  // the looping worker is gone
  EXPECT_FALSE(pool.Run(Task("echo"), 0.3).failed());
}

TEST(WorkerPoolTest, AJobOverTheMemoryLimitIsKilled) {
  WorkerPool pool(1, Job, 200);
  const WorkerReply r = pool.Run(Task("allocate"), 60);
  EXPECT_EQ(r.status, "out_of_memory");
  EXPECT_NE(r.message.find("over the limit of 200 MB (--run-memory)"),
            std::string::npos)
      << r.message;
  EXPECT_TRUE(pool.pids().empty());
  EXPECT_FALSE(pool.Run(Task("echo"), 0).failed());
  // std::bad_alloc is the same status; that worker retires.
  const WorkerReply bad = pool.Run(Task("bad_alloc"), 0);
  EXPECT_EQ(bad.status, "out_of_memory");
  EXPECT_EQ(bad.message, "ran out of memory (std::bad_alloc)");
  EXPECT_TRUE(pool.pids().empty());
}

// A worker is forked from its parent; the pages it shares with the parent
// are the parent's, so a parent holding more than the limit does not put an
// idle job over it (an ASan build's test process holds hundreds of MB).
TEST(WorkerPoolTest, MemoryTheParentHoldsIsNotChargedToTheJob) {
  std::vector<char> held(300 << 20);
  std::memset(held.data(), 1, held.size());
  WorkerPool pool(1, Job, 200);
  // 300 ms, so the parent samples its memory about 30 times.
  const WorkerReply r = pool.Run(Task("sleep"), 0);
  EXPECT_FALSE(r.failed()) << r.status << ": " << r.message;
  EXPECT_EQ(held[held.size() / 2], 1);
}

// A batch is run in order by one worker, a reply per job; a job that
// kills its worker costs that job alone: the ones before it keep their
// replies, the ones after it run on a new worker.
TEST(WorkerPoolTest, ACrashInABatchCostsOnlyItsJob) {
  WorkerPool pool(1, Job, 0);
  std::vector<WorkerTask> tasks;
  const std::vector<std::string> what = {"echo", "echo", "segfault", "echo",
                                         "echo"};
  for (size_t i = 0; i < what.size(); ++i)
    tasks.push_back(
        {Task(what[i], static_cast<int>(i)), static_cast<int64_t>(i), 10.0});
  pool.SubmitBatch(tasks);
  EXPECT_EQ(pool.busy(), 5);
  std::vector<WorkerReply> replies;
  while (pool.busy() > 0) replies.push_back(pool.Wait());
  ASSERT_EQ(replies.size(), 5u);
  for (size_t i = 0; i < replies.size(); ++i) {
    EXPECT_EQ(replies[i].tag, static_cast<int64_t>(i));  // in order
    if (i == 2) {
      EXPECT_EQ(replies[i].status, kWorkerCrashed);
      continue;
    }
    ASSERT_FALSE(replies[i].failed()) << i << ": " << replies[i].message;
    EXPECT_EQ(replies[i].result["n"], static_cast<int>(i));
  }
  // One worker before the crash, a new one after it, each job run once.
  EXPECT_EQ(replies[0].result["pid"], replies[1].result["pid"]);
  EXPECT_EQ(replies[1].result["count"], 2);
  EXPECT_NE(replies[3].result["pid"], replies[0].result["pid"]);
  EXPECT_EQ(replies[3].result["count"], 1);
  EXPECT_EQ(replies[4].result["count"], 2);
}

// Each job of a batch has its own limit, counted from its own start: three
// 0.3 s jobs with a 0.5 s limit each all finish, an endless one is killed
// at its limit and the job after it still runs.
TEST(WorkerPoolTest, EachJobOfABatchHasItsOwnTimeout) {
  WorkerPool pool(1, Job, 0);
  pool.SubmitBatch({{Task("sleep", 0), 0, 0.5},
                    {Task("sleep", 1), 1, 0.5},
                    {Task("sleep", 2), 2, 0.5},
                    {Task("loop", 3), 3, 0.3},
                    {Task("echo", 4), 4, 0.5}});
  std::map<int64_t, WorkerReply> replies;
  while (pool.busy() > 0) {
    WorkerReply r = pool.Wait();
    replies[r.tag] = r;
  }
  ASSERT_EQ(replies.size(), 5u);
  for (int64_t t : {0, 1, 2, 4})
    EXPECT_FALSE(replies[t].failed()) << t << ": " << replies[t].message;
  EXPECT_EQ(replies[3].status, kWorkerTimeout);
  EXPECT_GE(replies[0].elapsed_s, 0.29);
}

// Batches handed to a busy worker wait in its socket, and each reply names
// its job, with several workers at once.
TEST(WorkerPoolTest, BatchesQueueBehindABusyWorker) {
  WorkerPool pool(2, Job, 0);
  std::set<int64_t> tags;
  for (int b = 0; b < 4; ++b) {
    ASSERT_TRUE(pool.HasRoom(6)) << b;  // replies are taken by Wait only
    std::vector<WorkerTask> batch;
    for (int k = 0; k < 3; ++k) {
      const int n = 3 * b + k;
      batch.push_back({Task("echo", n), n, 10.0});
    }
    pool.SubmitBatch(batch);
  }
  EXPECT_FALSE(pool.HasRoom(6));  // two batches each
  while (pool.busy() > 0) {
    const WorkerReply r = pool.Wait();
    ASSERT_FALSE(r.failed()) << r.message;
    EXPECT_EQ(r.result["n"], r.tag);
    EXPECT_TRUE(tags.insert(r.tag).second);
  }
  EXPECT_EQ(tags.size(), 12u);
  EXPECT_EQ(pool.pids().size(), 2u);
}

TEST(WorkerPoolTest, DefaultTimeoutGrowsWithTheSimulatedDuration) {
  EXPECT_EQ(RunTimeout_s(std::nullopt, {{"duration", 3.0}}), 900.0);
  EXPECT_EQ(RunTimeout_s(std::nullopt, Json::object()), 600.0);
  EXPECT_EQ(RunTimeout_s(5.0, {{"duration", 3.0}}), 5.0);
}

// End to end: the misbehaving controller plugin (tests/plugins/
// misbehaving_plugin.cc) through `run`, `sweep --jobs 2`, `tune` and resume.

namespace fs = std::filesystem;
using testing::Cli;
using testing::ReadAll;
using testing::RunCli;
using testing::TempDir;

const std::string kPlugin = std::string(ORTHOLAB_TEST_PLUGIN_DIR) +
                            "/libortholab_test_misbehaving_plugin.so";

// A 0.2 s run of the spring model with the misbehaving controller; `sweep`
// adds its axes.
std::string WriteExperiment(const TempDir& dir, const std::string& sweep) {
  dir.Write("spring.xml", kSpringExampleMjcf);
  return dir.Write(
      "exp.json",
      R"({"name": "bad", "model": "spring.xml", "duration": 0.2,
          "controller": {"type": "test_misbehave", "gain": 0.2},
          "reference": {"type": "step", "final": 10},
          "metrics": {"signal": "force", "reference": "ref"})" +
          (sweep.empty() ? std::string() : ", \"sweep\": " + sweep) + "}");
}

Json ReadJson(const std::string& path) { return Json::parse(ReadAll(path)); }

TEST(IsolationCliTest, RunRecordsEachFailureAndExitsThree) {
  TempDir dir;
  const std::string exp = WriteExperiment(dir, "");
  struct Case {
    std::string mode, flags, status, message;
  };
  const std::vector<Case> cases = {
      {"ok", "", "ok", ""},
      {"segfault", "", "crashed", kSanitized ? "" : "killed by signal SIGSEGV"},
      {"abort", "", "crashed", "killed by signal SIGABRT"},
      {"exit0", "", "crashed", "exited with status "},
      {"throw42", "", "error", "threw a non-standard exception"},
      {"reset_error", "", "error", "calibration failed in Reset"},
      {"loop", "--run-timeout 1", "timeout",
       "ran over its wall-clock limit of 1 s (--run-timeout)"},
      {"allocate", "--run-memory 300", "out_of_memory",
       "over the limit of 300 MB (--run-memory)"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.mode);
    const std::string out = dir.File("out_" + c.mode);
    const Cli r = RunCli(dir, "run " + exp + " --plugin " + kPlugin +
                                  " --set controller.mode=" + c.mode + " " +
                                  c.flags + " --out " + out);
    EXPECT_EQ(r.code, c.status == "ok" ? 0 : 3) << r.err;
    const Json result = ReadJson(out + "/bad/result.json");
    EXPECT_EQ(result["status"], c.status);
    const std::string message = result["message"];
    EXPECT_NE(message.find(c.message), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos);
    if (c.status != "ok") {
      EXPECT_EQ(result["metrics"], Json::object());
      EXPECT_NE(r.err.find("bad: " + c.status), std::string::npos) << r.err;
    }
    EXPECT_EQ(result["spec"]["controller"]["mode"], c.mode);
  }
  // Bad input found by the run is still exit 2, the folder left alone.
  const Cli bad = RunCli(dir, "run " + exp + " --plugin " + kPlugin +
                                  " --set metrics.signal=nope --out " +
                                  dir.File("out_bad"));
  EXPECT_EQ(bad.code, 2) << bad.err;
  EXPECT_FALSE(fs::exists(dir.File("out_bad/bad/result.json")));
}

TEST(IsolationCliTest, BadLimitsAreOneLineErrorsExitTwo) {
  TempDir dir;
  const std::string exp = WriteExperiment(dir, "");
  for (const std::string command : {"run", "sweep", "tune"}) {
    for (const std::string flag :
         {"--run-timeout 0", "--run-timeout -3", "--run-timeout inf",
          "--run-memory -1", "--run-memory x"}) {
      const Cli r = RunCli(dir, command + " " + exp + " " + flag);
      EXPECT_EQ(r.code, 2) << command << " " << flag << ": " << r.err;
      EXPECT_NE(
          r.err.find(flag.substr(0, flag.find(' ')) + ": expected a number"),
          std::string::npos)
          << r.err;
    }
  }
}

// Every file of a sweep folder but the timing noise, by name (the store
// holds timings too: its rows are compared through the summary).
std::map<std::string, std::string> SweepFiles(const std::string& out) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    if (!e.is_regular_file() || e.path().filename() == "timing.json" ||
        e.path().filename().string().rfind("results.sqlite", 0) == 0)
      continue;
    files[fs::relative(e.path(), out).string()] = ReadAll(e.path().string());
  }
  return files;
}

TEST(IsolationCliTest, ASweepOfBadVariantsFinishesAndItsRerunReusesThem) {
  TempDir dir;
  const std::string exp = WriteExperiment(
      dir,
      R"({"grid": {"controller.mode": ["segfault", "abort", "throw42", "loop",
          "reset_error", "ok"]}})");
  const std::string out = dir.File("out");
  const std::string sweep = "sweep " + exp + " --plugin " + kPlugin +
                            " --jobs 2 --run-timeout 2 --out " + out;
  const Cli first = RunCli(dir, sweep);
  EXPECT_EQ(first.code, 0) << first.err;
  EXPECT_NE(first.err.find("6 variants (6 run, 0 already done), 5 not ok"),
            std::string::npos)
      << first.err;
  const Json summary = ReadJson(out + "/summary.json");
  const std::map<std::string, std::string> want = {
      {"segfault", "crashed"}, {"abort", "crashed"},     {"throw42", "error"},
      {"loop", "timeout"},     {"reset_error", "error"}, {"ok", "ok"}};
  ASSERT_EQ(summary["variants"].size(), 6u);
  for (const auto& v : summary["variants"]) {
    const std::string mode = v["params"]["controller.mode"];
    EXPECT_EQ(v["status"], want.at(mode)) << mode;
    // Each bad variant is named on stderr with its id and parameters.
    if (mode != "ok") {
      EXPECT_NE(
          first.err.find("sweep: variant " +
                         std::to_string(v["index"].get<int>()) + " (id " +
                         v["id"].get<std::string>() + ", controller.mode=\"" +
                         mode + "\"): " + want.at(mode) + ": "),
          std::string::npos)
          << first.err;
    }
  }
  const std::string csv = ReadAll(out + "/summary.csv");
  for (const char* status : {",crashed,", ",timeout,", ",error,", ",ok,"})
    EXPECT_NE(csv.find(status), std::string::npos) << csv;

  // The rerun treats the failed variants as done: nothing runs, no byte
  // changes, and it does not wait for the endless one again.
  const auto before = SweepFiles(out);
  const auto start = std::chrono::steady_clock::now();
  const Cli again = RunCli(dir, sweep);
  const double rerun_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  EXPECT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.err.find("6 variants (0 run, 6 already done), 5 not ok"),
            std::string::npos)
      << again.err;
  EXPECT_EQ(SweepFiles(out), before);
  EXPECT_LT(rerun_s, 1.5);

  // --retry-failed runs the five again (and only those).
  const Cli retry = RunCli(dir, sweep + " --retry-failed");
  EXPECT_EQ(retry.code, 0) << retry.err;
  EXPECT_NE(retry.err.find("6 variants (5 run, 1 already done), 5 not ok"),
            std::string::npos)
      << retry.err;
  EXPECT_EQ(ReadAll(out + "/summary.json"), before.at("summary.json"));
}

TEST(IsolationCliTest, TuneGoesOnPastCrashingCandidatesAndResumes) {
  TempDir dir;
  const std::string exp = WriteExperiment(dir, "");
  const std::string out = dir.File("tune");
  // Gains above 0.25 mm segfault; the start (0.2) runs.
  const std::string tune = "tune " + exp + " --plugin " + kPlugin +
                           " --set controller.limit=0.25 --param "
                           "controller.gain=0:1 --max-evals 6 --quiet --out " +
                           out;
  const Cli first = RunCli(dir, tune);
  ASSERT_EQ(first.code, 0) << first.err;
  const std::string history_text = ReadAll(out + "/history.json");
  const Json history = Json::parse(history_text);
  std::set<std::string> statuses;
  for (const auto& e : history["evaluations"]) {
    const Json& s = e["scenarios"][0];
    statuses.insert(s["status"].get<std::string>());
    if (e["params"]["controller.gain"].get<double>() > 0.25) {
      EXPECT_EQ(s["status"], "crashed") << e.dump();
    }
  }
  EXPECT_TRUE(statuses.count("ok"));
  EXPECT_TRUE(statuses.count("crashed"));
  EXPECT_NE(first.err.find("tune: eval "), std::string::npos) << first.err;
  EXPECT_NE(first.err.find(": crashed: "), std::string::npos) << first.err;
  // A rerun reuses every run, crashed ones included.
  const Cli again = RunCli(dir, tune);
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.out.find("(0 runs simulated, "), std::string::npos)
      << again.out;
  EXPECT_EQ(ReadAll(out + "/history.json"), history_text);
}

}  // namespace
}  // namespace ortholab
