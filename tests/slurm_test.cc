#include "sweep/slurm.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/error.h"
#include "core/text.h"
#include "test_util.h"

namespace ortholab {
namespace {

using testing::Contains;

using testing::ReadAll;
using testing::TempDir;

SlurmScriptOptions Options() {
  SlurmScriptOptions o;
  o.binary = "/opt/ortholab/bin/ortholab";
  o.experiment = "/home/u/exp/spring.json";
  o.out_dir = "/shared/sweeps/kd";
  o.variants = 100;
  return o;
}

TEST(SlurmScripts, DefaultArrayIsMinOfVariantsAnd64) {
  SlurmScriptOptions o = Options();
  std::string s = SlurmArrayScript(o);
  EXPECT_EQ(s.rfind("#!/bin/bash\n", 0), 0u);
  EXPECT_TRUE(Contains(s, "#SBATCH --array=0-63\n")) << s;
  EXPECT_FALSE(Contains(s, "--partition")) << s;
  EXPECT_FALSE(Contains(s, "--time")) << s;
  EXPECT_FALSE(Contains(s, "--cpus-per-task")) << s;
  EXPECT_TRUE(
      Contains(s, "#SBATCH --output=/shared/sweeps/kd/slurm/array_%A_%a.out\n"))
      << s;
  EXPECT_TRUE(Contains(s,
                       "exec /opt/ortholab/bin/ortholab sweep "
                       "/home/u/exp/spring.json --out "
                       "/shared/sweeps/kd/shards/${SLURM_ARRAY_TASK_ID} "
                       "--shard ${SLURM_ARRAY_TASK_ID}/64 "
                       "--jobs ${SLURM_CPUS_PER_TASK:-1} --quiet\n"))
      << s;
  o.variants = 8;
  EXPECT_TRUE(Contains(SlurmArrayScript(o), "#SBATCH --array=0-7\n"));
  EXPECT_TRUE(
      Contains(SlurmArrayScript(o), "--shard ${SLURM_ARRAY_TASK_ID}/8 "));
}

TEST(SlurmScripts, ShardsMaxParallelPartitionTimeJobs) {
  SlurmScriptOptions o = Options();
  o.shards = 10;
  o.max_parallel = 3;
  o.partition = "short";
  o.time = "0-02:00:00";
  o.jobs = 4;
  o.trace = true;
  std::string s = SlurmArrayScript(o);
  EXPECT_TRUE(Contains(s, "#SBATCH --array=0-9%3\n")) << s;
  EXPECT_TRUE(Contains(s, "#SBATCH --partition=short\n")) << s;
  EXPECT_TRUE(Contains(s, "#SBATCH --time=0-02:00:00\n")) << s;
  EXPECT_TRUE(Contains(s, "#SBATCH --cpus-per-task=4\n")) << s;
  EXPECT_TRUE(Contains(s, "--shard ${SLURM_ARRAY_TASK_ID}/10 ")) << s;
  EXPECT_TRUE(Contains(s, " --trace --quiet\n")) << s;
  // Every #SBATCH line comes before the first command (sbatch stops there).
  EXPECT_LT(s.rfind("#SBATCH"), s.find("exec "));
}

TEST(SlurmScripts, QuotesGridZipSetValues) {
  SlurmScriptOptions o = Options();
  o.grid = {"controller.kd=200,400,800",
            "controller={\"type\":\"impedance\", \"kd\":5},{\"type\":\"x\"}"};
  o.zip = {"controller.md=1:4:3"};
  o.sets = {"name=it's a test", "duration=1"};
  std::string s = SlurmArrayScript(o);
  EXPECT_TRUE(Contains(s, " --grid controller.kd=200,400,800 ")) << s;
  EXPECT_TRUE(Contains(s,
                       " --grid 'controller={\"type\":\"impedance\", "
                       "\"kd\":5},{\"type\":\"x\"}' "))
      << s;
  EXPECT_TRUE(Contains(s, " --zip controller.md=1:4:3 ")) << s;
  EXPECT_TRUE(Contains(s, " --set 'name=it'\\''s a test' --set duration=1 "))
      << s;
  // The options keep their order, before --out.
  EXPECT_LT(s.find("--grid controller.kd"), s.find("--grid 'controller="));
  EXPECT_LT(s.find("--set duration=1"), s.find("--out "));
}

TEST(SlurmScripts, ShellQuoteRoundTripsThroughSh) {
  TempDir dir;
  const std::string value = "a b'c\"d$HOME`x`\\e,f";
  const std::string out = dir.File("out.txt");
  const std::string cmd =
      "printf %s " + ShellQuote(value) + " > " + ShellQuote(out);
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_EQ(ReadAll(out), value);
  EXPECT_EQ(ShellQuote(""), "''");
  EXPECT_EQ(ShellQuote("controller.kd=1:2:3"), "controller.kd=1:2:3");
}

TEST(SlurmScripts, PassesPluginsToEveryTask) {
  SlurmScriptOptions o = Options();
  o.plugins = {"/home/u/build/libpi force.so", "/home/u/b/libx.so"};
  // Whitespace cannot be carried safely by every Slurm layer: refused.
  EXPECT_THROW(SlurmArrayScript(o), InputError);
  o.plugins = {"/home/u/build/libpi_force.so", "/home/u/b/libx.so"};
  std::string s = SlurmArrayScript(o);
  EXPECT_TRUE(Contains(s,
                       " --plugin /home/u/build/libpi_force.so"
                       " --plugin /home/u/b/libx.so"))
      << s;
  o.plugins = {"relative/libx.so"};
  EXPECT_THROW(SlurmArrayScript(o), InputError);
}

TEST(SlurmScripts, MergeScript) {
  SlurmScriptOptions o = Options();
  o.partition = "short";
  o.time = "30";
  std::string s = SlurmMergeScript(o);
  EXPECT_EQ(s.rfind("#!/bin/bash\n", 0), 0u);
  EXPECT_TRUE(Contains(s, "#SBATCH --partition=short\n")) << s;
  EXPECT_TRUE(Contains(s, "#SBATCH --time=30\n")) << s;
  EXPECT_TRUE(
      Contains(s, "#SBATCH --output=/shared/sweeps/kd/slurm/merge_%j.out\n"))
      << s;
  EXPECT_TRUE(Contains(s,
                       "exec /opt/ortholab/bin/ortholab merge "
                       "/shared/sweeps/kd/shards/* --out /shared/sweeps/kd\n"))
      << s;
  EXPECT_FALSE(Contains(s, "--array")) << s;
  EXPECT_FALSE(Contains(s, "--summaries")) << s;  // auto: merge's default
  o.summaries = "never";
  EXPECT_TRUE(Contains(SlurmMergeScript(o),
                       "--out /shared/sweeps/kd --summaries never\n"))
      << SlurmMergeScript(o);
}

// The option (the error's source) of the one-line InputError o gives.
void ExpectOptionError(SlurmScriptOptions o, const std::string& option) {
  const InputError e = testing::ErrorOf([&] { SlurmArrayScript(o); });
  EXPECT_EQ(e.file(), option) << e.what();
  EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
}

TEST(SlurmScripts, BadOptionsAreInputErrors) {
  SlurmScriptOptions o = Options();
  o.max_parallel = 0;
  ExpectOptionError(o, "--max-parallel");
  o = Options();
  o.shards = 0;
  ExpectOptionError(o, "--shards");
  o.shards = 101;  // more shards than variants
  ExpectOptionError(o, "--shards");
  o = Options();
  o.jobs = -1;
  ExpectOptionError(o, "--jobs");
  o = Options();
  o.time = "two hours";
  ExpectOptionError(o, "--time");
  o.time = "1:2:3:4";
  ExpectOptionError(o, "--time");
  o = Options();
  o.partition = "a b";
  ExpectOptionError(o, "--partition");
  o = Options();
  o.out_dir = "relative/dir";
  ExpectOptionError(o, "--out");
  o.out_dir = "/shared/my dir";
  ExpectOptionError(o, "--out");
  for (const char* t : {"30", "1:00:00", "2-0", "2-12:30", "UNLIMITED"}) {
    o = Options();
    o.time = t;
    EXPECT_NO_THROW(SlurmArrayScript(o)) << t;
  }
}

TEST(SlurmScripts, ForceIsPassedToEveryTask) {
  SlurmScriptOptions o = Options();
  EXPECT_FALSE(Contains(SlurmArrayScript(o), "--force"));
  o.force = true;
  EXPECT_TRUE(Contains(SlurmArrayScript(o), " --force --quiet\n"))
      << SlurmArrayScript(o);
}

TEST(SlurmScripts, IsolationLimitsArePassedToEveryTask) {
  SlurmScriptOptions o = Options();
  EXPECT_FALSE(Contains(SlurmArrayScript(o), "--run-"));
  o.isolation.run_timeout_s = 90.5;
  o.isolation.run_memory_MB = 2048;
  o.isolation.retry_failed = true;
  EXPECT_TRUE(Contains(SlurmArrayScript(o),
                       " --run-timeout 90.5 --run-memory 2048 --retry-failed "
                       "--quiet\n"))
      << SlurmArrayScript(o);
}

// Runs `command` with a fake sbatch first on the PATH that logs its
// arguments one per line and prints job id 42; returns the log.
std::string RunWithFakeSbatch(const TempDir& dir, const std::string& command) {
  dir.Write("bin/sbatch", "#!/bin/sh\nprintf '%s\\n' \"$@\" >>" +
                              ShellQuote(dir.File("sbatch.log")) +
                              "\necho 42\n");
  std::filesystem::permissions(dir.File("bin/sbatch"),
                               std::filesystem::perms::owner_all);
  const std::string script = dir.Write("submit.sh", command + "\n");
  const std::string cmd = "cd " + ShellQuote(dir.path()) +
                          " && PATH=" + ShellQuote(dir.File("bin")) +
                          ":$PATH sh " + ShellQuote(script) + " >/dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << command;
  return ReadAll(dir.File("sbatch.log"));
}

// Shell metacharacters that survive the whitespace check of the folder.
constexpr char kNastyName[] = "sw$(touch${IFS}INJECTED)'q`touch${IFS}BQ`";

TEST(SlurmScripts, SubmitCommandIsShellQuoted) {
  TempDir dir;
  SlurmScriptOptions o = Options();
  o.out_dir = dir.File(kNastyName);
  const std::string log = RunWithFakeSbatch(dir, SlurmSubmitCommand(o));
  EXPECT_EQ(log, "--parsable\n" + o.out_dir + "/slurm/array.sbatch\n" +
                     "--dependency=afterok:42\n" + o.out_dir +
                     "/slurm/merge.sbatch\n");
  EXPECT_FALSE(std::filesystem::exists(dir.File("INJECTED")));
  EXPECT_FALSE(std::filesystem::exists(dir.File("BQ")));
}

TEST(SlurmScripts, ParsesSbatchParsableOutput) {
  EXPECT_EQ(ParseSbatchJobId("1234\n"), "1234");
  EXPECT_EQ(ParseSbatchJobId("1234;cluster\n"), "1234");
  EXPECT_EQ(ParseSbatchJobId("sbatch: error: invalid partition\n"), "");
}

// The CLI: --slurm writes both scripts, checks the plan first, and --submit
// without sbatch is a clear error.
int RunCli(const TempDir& dir, const std::string& args, std::string* out,
           std::string* err, const std::string& env = "") {
  const testing::Cli r = testing::RunCli(dir, args, env);
  *out = r.out;
  *err = r.err;
  return r.code;
}

// `sweep` of the shipped spring experiment with `flags` into `out_dir`.
int SpringSweep(const TempDir& dir, const std::string& flags,
                const std::string& out_dir, std::string* out, std::string* err,
                const std::string& env = "") {
  return RunCli(dir,
                "sweep experiments/spring_1dof_impedance.json " + flags +
                    " --out " + out_dir,
                out, err, env);
}

TEST(SlurmCli, WritesScriptsAndPrintsThem) {
  TempDir dir;
  std::string out, err;
  const std::string sweep = dir.File("sweep");
  ASSERT_EQ(SpringSweep(dir,
                        "--slurm --grid controller.kd=200:1600:8 --set "
                        "duration=1 --max-parallel 2 --time 10",
                        sweep, &out, &err),
            0)
      << err;
  const std::string array = ReadAll(sweep + "/slurm/array.sbatch");
  const std::string merge = ReadAll(sweep + "/slurm/merge.sbatch");
  EXPECT_TRUE(Contains(array, "#SBATCH --array=0-7%2\n")) << array;
  EXPECT_TRUE(Contains(array, "#SBATCH --time=10\n")) << array;
  const std::string exp =
      std::filesystem::absolute("experiments/spring_1dof_impedance.json")
          .lexically_normal()
          .string();
  EXPECT_TRUE(Contains(array, " sweep " + exp +
                                  " --grid controller.kd=200:1600:8 --set "
                                  "duration=1 --out " +
                                  sweep +
                                  "/shards/${SLURM_ARRAY_TASK_ID} --shard"))
      << array;
  EXPECT_TRUE(Contains(out, array)) << out;
  EXPECT_TRUE(Contains(out, merge)) << out;
  EXPECT_FALSE(std::filesystem::exists(sweep + "/summary.csv"));  // not run
}

TEST(SlurmCli, BadInputFailsBeforeWriting) {
  TempDir dir;
  std::string out, err;
  const std::string sweep = dir.File("sweep");
  EXPECT_EQ(SpringSweep(dir, "--slurm --grid controller.nope=1:2:3", sweep,
                        &out, &err),
            2);
  EXPECT_FALSE(std::filesystem::exists(sweep + "/slurm"));
  EXPECT_EQ(SpringSweep(
                dir, "--slurm --grid controller.kd=200:1600:8 --max-parallel 0",
                sweep, &out, &err),
            2);
  EXPECT_TRUE(Contains(err, "--max-parallel")) << err;
  EXPECT_EQ(SpringSweep(dir, "--grid controller.kd=200:1600:8 --partition x",
                        sweep, &out, &err),
            2);
  EXPECT_TRUE(Contains(err, "--partition: only with --slurm")) << err;
}

TEST(SlurmCli, PrintedSubmitHintIsShellQuoted) {
  TempDir dir;
  std::string out, err;
  const std::string sweep = dir.File(kNastyName);
  ASSERT_EQ(SpringSweep(dir, "--slurm --grid controller.kd=200:1600:8",
                        ShellQuote(sweep), &out, &err),
            0)
      << err;
  const std::string marker = "submit with --submit or: ";
  const size_t at = err.find(marker);
  ASSERT_NE(at, std::string::npos) << err;
  std::string hint = err.substr(at + marker.size());
  hint = hint.substr(0, hint.find('\n'));
  const std::string log = RunWithFakeSbatch(dir, hint);
  EXPECT_EQ(log, "--parsable\n" + sweep + "/slurm/array.sbatch\n" +
                     "--dependency=afterok:42\n" + sweep +
                     "/slurm/merge.sbatch\n");
  EXPECT_FALSE(std::filesystem::exists(dir.File("INJECTED")));
  EXPECT_FALSE(std::filesystem::exists(dir.File("BQ")));
}

TEST(SlurmCli, AnotherSweepsFolderIsRefusedBeforeWriting) {
  TempDir dir;
  std::string out, err;
  const std::string sweep = dir.File("sweep");
  ASSERT_EQ(SpringSweep(
                dir, "--quiet --grid controller.kd=200,400 --set duration=0.1",
                sweep, &out, &err),
            0)
      << err;
  EXPECT_EQ(SpringSweep(dir, "--slurm --grid controller.kd=200:1600:8", sweep,
                        &out, &err),
            2);
  EXPECT_TRUE(Contains(err, "--force")) << err;
  EXPECT_FALSE(std::filesystem::exists(sweep + "/slurm"));
  EXPECT_EQ(SpringSweep(dir, "--slurm --force --grid controller.kd=200:1600:8",
                        sweep, &out, &err),
            0)
      << err;
  EXPECT_TRUE(Contains(ReadAll(sweep + "/slurm/array.sbatch"), " --force "));
}

TEST(SlurmCli, SubmitWithoutSbatchIsAClearError) {
  TempDir dir;
  std::string out, err;
  EXPECT_EQ(SpringSweep(dir, "--slurm --submit --grid controller.kd=200:1600:8",
                        dir.File("sweep"), &out, &err, "PATH=" + dir.path()),
            2);
  EXPECT_TRUE(Contains(
      err, "sbatch not found: install slurm or submit the scripts by hand"))
      << err;
}

}  // namespace
}  // namespace ortholab
