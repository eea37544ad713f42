// ortholab._ortholab: the compiled half of the Python package
// (python/ortholab/, docs/python.md). Each function is a thin call into the
// code the CLI runs (src/app/commands.cc): documents cross as JSON text,
// which the pure-Python half parses. The GIL is released while C++ runs;
// worker processes are forked with it held (fork_guard.h).
#include <pybind11/eval.h>
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "controllers/plugins.h"
#include "controllers/registry.h"
#include "core/error.h"
#include "core/input.h"
#include "core/paths.h"
#include "core/text.h"
#include "experiment/inspect.h"
#include "experiment/spec.h"
#include "plant/plant.h"
#include "python/fork_guard.h"
#include "report/result.h"
#include "report/results_dir.h"
#include "sweep/evaluate.h"
#include "sweep/sweep_runner.h"
#include "sweep/tune.h"
#include "sweep/worker_pool.h"

namespace py = pybind11;

namespace ortholab {
namespace {

IsolationOptions Isolation(std::optional<double> run_timeout_s,
                           double run_memory_MB, bool retry_failed) {
  IsolationOptions o;
  o.run_timeout_s = run_timeout_s;
  o.run_memory_MB = run_memory_MB;
  o.retry_failed = retry_failed;
  return o;
}

// The spec: `text` (JSON, read as if it were the file `file`, which anchors
// its relative paths) or, when `text` is empty, the file itself.
ExperimentSpec Load(const std::string& text, const std::string& file,
                    const std::vector<std::string>& sets) {
  return text.empty() ? LoadExperiment(file, sets)
                      : ParseExperimentText(text, file, sets);
}

std::string ResolveSpec(const std::string& text, const std::string& file,
                        const std::vector<std::string>& sets) {
  ReleasedCall call;
  return ExperimentToJson(Load(text, file, sets)).dump();
}

std::tuple<std::string, std::string> Run(const std::string& text,
                                         const std::string& file,
                                         const std::vector<std::string>& sets,
                                         const std::string& out_dir, bool trace,
                                         std::optional<double> run_timeout_s,
                                         double run_memory_MB) {
  ReleasedCall call;
  const ExperimentSpec spec = Load(text, file, sets);
  std::string dir;
  const Json result = RunExperimentIsolated(
      spec, out_dir, trace, Isolation(run_timeout_s, run_memory_MB, false),
      &dir);
  return {dir, result.dump()};
}

// A Python callable called with the GIL held; what it raises propagates
// out of the C++ call that called it.
// A progress argument of True: the CLI's progress lines on stderr.
bool StderrProgress(const py::object& progress) {
  return py::isinstance<py::bool_>(progress) && progress.cast<bool>();
}

template <typename... Args>
std::function<void(Args...)> WithGil(const py::object& callback) {
  if (callback.is_none() || py::isinstance<py::bool_>(callback)) return nullptr;
  // Shared, so copying the function without the GIL touches no refcount;
  // the last copy goes with the options, destroyed with the GIL held.
  auto held = std::make_shared<py::object>(callback);
  return [held](Args... args) {
    py::gil_scoped_acquire gil;
    (*held)(args...);
  };
}

py::dict Sweep(const std::string& file, const std::vector<std::string>& grid,
               const std::vector<std::string>& zip,
               const std::vector<std::string>& sets, const std::string& out_dir,
               int jobs, bool trace, bool force, int shard_index,
               int shard_count, std::optional<double> run_timeout_s,
               double run_memory_MB, bool retry_failed,
               const py::object& on_variant, const std::string& layout) {
  if (layout != "store" && layout != "folders")
    throw InputError(
        "layout", "",
        "expected \"store\" or \"folders\", got " + QuoteForMessage(layout));
  SweepOutcome out;
  {
    SweepOptions so;
    so.out_dir = out_dir;
    so.jobs = jobs;
    so.trace = trace;
    so.layout_folders = layout == "folders";
    so.force = force;
    so.progress = StderrProgress(on_variant);
    so.progress_tty = isatty(STDERR_FILENO) != 0;
    so.shard_index = shard_index;
    so.shard_count = shard_count;
    so.isolation = Isolation(run_timeout_s, run_memory_MB, retry_failed);
    so.on_variant = WithGil<int64_t, int64_t, bool>(on_variant);
    ReleasedCall call;
    const SweepPlan plan = LoadSweepPlan(file, grid, zip, sets);
    out = RunSweep(plan, so);
    if (shard_count == 1) WriteSweepSummary(out_dir);
  }
  py::dict d;
  d["total"] = out.total;
  d["ran"] = out.ran;
  d["skipped"] = out.skipped;
  d["not_ok"] = out.not_ok;
  d["rerun"] = out.rerun;
  d["rerun_message"] = out.rerun_message;
  return d;
}

py::dict Tune(TuneOptions t, std::optional<double> run_timeout_s,
              double run_memory_MB, bool retry_failed,
              const py::object& on_evaluation) {
  t.isolation = Isolation(run_timeout_s, run_memory_MB, retry_failed);
  t.progress = StderrProgress(on_evaluation);
  t.on_evaluation = WithGil<int, int, double, double>(on_evaluation);
  TuneOutcome out;
  std::string summary;
  {
    ReleasedCall call;
    out = RunTune(t);
    summary = TuneSummary(out, t.out_dir);
  }
  py::dict d;
  d["best"] = out.best.dump();
  d["evaluations"] = out.evaluations;
  d["runs_executed"] = out.runs_executed;
  d["runs_reused"] = out.runs_reused;
  d["runs_rerun"] = out.runs_rerun;
  d["rerun_message"] = out.rerun_message;
  d["summary"] = summary;
  return d;
}

// (id, dir, result.json text) of every verified result under `roots`.
std::vector<std::tuple<std::string, std::string, std::string>> Collect(
    const std::vector<std::string>& roots, bool verify_traces) {
  ReleasedCall call;
  CollectOptions o;
  o.verify_traces = verify_traces;
  std::vector<std::tuple<std::string, std::string, std::string>> out;
  for (const ResultRecord& r : CollectResults(roots, o))
    out.emplace_back(r.id, r.dir, r.result.dump());
  return out;
}

// A sweep folder's results store: its swept paths (JSON text) and
// (index, id, params JSON text, result.json text) of every row, each
// verified as collect_results verifies a result.
std::pair<
    std::string,
    std::vector<std::tuple<int64_t, std::string, std::string, std::string>>>
StoredRuns(const std::string& dir) {
  ReleasedCall call;
  std::vector<std::tuple<int64_t, std::string, std::string, std::string>> rows;
  const std::map<std::string, std::string> meta =
      ForEachVerifiedStoreRun(dir, {}, [&](const StoredRun& row, Json&&) {
        rows.emplace_back(row.index, row.id, row.params, row.result);
      });
  auto paths = meta.find("paths");
  return {paths == meta.end() ? "[]" : paths->second, std::move(rows)};
}

// DIR/summary.json's text once it and the summary.csv beside it verify.
std::string VerifiedSummary(const std::string& summary_json_file) {
  ReleasedCall call;
  const Json summary = ReadJsonFile(summary_json_file);
  VerifySummaryPair(summary_json_file, summary);
  return summary.dump();
}

// DIR/result.json's text once it (and its trace.csv's checksum) verify.
std::string VerifiedRun(const std::string& dir) {
  ReleasedCall call;
  Json result;
  std::string why;
  VerifyOptions o;
  o.trace_checksum = true;
  if (!VerifyResult(dir, &result, &why, o)) {
    throw InputError((std::filesystem::path(dir) / kResultFileName).string(),
                     "", "not a verified result: " + why);
  }
  return result.dump();
}

std::string Controllers() {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const ControllerEntry& e : ControllerRegistry())
    list.push_back(ControllerDocJson(e));
  return list.dump();
}

std::string Inspect(const std::string& model_path,
                    const std::string& controller, const std::string& config) {
  ReleasedCall call;
  ModelPtr model = LoadModel(model_path);
  const ModelInfo info = DescribeModel(model.get());
  const bool with_controller = !controller.empty() || !config.empty();
  ControllerSpec spec;
  std::vector<ModelProblem> problems;
  std::vector<std::string> notes;
  if (with_controller) {
    spec = InspectControllerSpec(controller, config, model.get(), &notes);
    problems = CheckControllerFit(spec, model.get(), model_path);
  }
  return InspectJson(model_path, info, with_controller ? &spec : nullptr, notes,
                     problems)
      .dump();
}

// Evaluates the Python expression `expression` in a forked worker process
// (a fresh one each call) and returns its str(), or the worker's failure
// ("timeout: ...") : what a Python controller in a sweep's worker relies on,
// tested with other Python threads running (python/tests).
std::string WorkerPython(const std::string& expression, double timeout_s) {
  WorkerReply reply;
  {
    ReleasedCall call;
    WorkerPool pool(
        1,
        [](const Json& task) -> Json {
          py::gil_scoped_acquire gil;
          const py::object value =
              py::eval(task["expression"].get<std::string>());
          return {{"value", py::str(value).cast<std::string>()}};
        },
        0);
    reply = pool.Run({{"expression", expression}}, timeout_s);
  }
  if (reply.failed()) return reply.status + ": " + reply.message;
  return reply.result["value"].get<std::string>();
}

}  // namespace
}  // namespace ortholab

PYBIND11_MODULE(_ortholab, m) {
  using namespace ortholab;
  m.doc() =
      "The compiled half of the ortholab package; use the functions of "
      "`ortholab` itself (docs/python.md).";
  // As the CLI: MuJoCo's warnings are the run's status, not stderr lines.
  SilenceMujocoWarnings();
  InstallForkGuard();

  // An InputError becomes ortholab.InputError(file, path, message), the
  // exception class the pure-Python half defines (python/ortholab/errors.py).
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      py::object cls =
          py::module_::import("ortholab.errors").attr("InputError");
      py::object err = cls(e.file(), e.path(), e.message());
      PyErr_SetObject(cls.ptr(), err.ptr());
    }
  });

  m.def("resolve_spec", &ResolveSpec, py::arg("text"), py::arg("file"),
        py::arg("sets"),
        "The resolved spec (JSON text) of `text`, read as the file `file`, "
        "or of the file when `text` is empty, with PATH=VALUE `sets`.");
  m.def("run", &Run, py::arg("text"), py::arg("file"), py::arg("sets"),
        py::arg("out_dir"), py::arg("trace"), py::arg("run_timeout_s"),
        py::arg("run_memory_MB"),
        "`ortholab run`: (run folder, result.json text).");
  m.def("sweep", &Sweep, py::arg("file"), py::arg("grid"), py::arg("zip"),
        py::arg("sets"), py::arg("out_dir"), py::arg("jobs"), py::arg("trace"),
        py::arg("force"), py::arg("shard_index"), py::arg("shard_count"),
        py::arg("run_timeout_s"), py::arg("run_memory_MB"),
        py::arg("retry_failed"), py::arg("on_variant"),
        py::arg("layout") = "store",
        "`ortholab sweep`: the outcome's counts; summary written when "
        "unsharded. on_variant(done, total, ok) after each variant (True: "
        "the CLI's progress lines on stderr).");
  m.def(
      "tune",
      [](const std::string& experiment, const std::vector<std::string>& params,
         const std::string& objective,
         const std::vector<std::string>& scenarios,
         const std::string& aggregate, const std::string& algorithm,
         int max_evals, uint64_t seed, const std::vector<std::string>& sets,
         const std::string& out_dir, std::optional<double> run_timeout_s,
         double run_memory_MB, bool retry_failed,
         const py::object& on_evaluation,
         const std::vector<std::string>& constraints, const std::string& local,
         int draws, int jobs) {
        TuneOptions t;
        t.constraints = constraints;
        t.local = local;
        t.draws = draws;
        t.jobs = jobs;
        t.experiment = experiment;
        t.params = params;
        t.objective = objective;
        t.scenarios = scenarios;
        t.aggregate = aggregate;
        t.algorithm = algorithm;
        t.max_evals = max_evals;
        t.seed = seed;
        t.sets = sets;
        t.out_dir = out_dir;
        return Tune(t, run_timeout_s, run_memory_MB, retry_failed,
                    on_evaluation);
      },
      py::arg("experiment"), py::arg("params"), py::arg("objective"),
      py::arg("scenarios"), py::arg("aggregate"), py::arg("algorithm"),
      py::arg("max_evals"), py::arg("seed"), py::arg("sets"),
      py::arg("out_dir"), py::arg("run_timeout_s"), py::arg("run_memory_MB"),
      py::arg("retry_failed"), py::arg("on_evaluation"),
      py::arg("constraints") = std::vector<std::string>{},
      py::arg("local") = "bobyqa", py::arg("draws") = -1, py::arg("jobs") = 1,
      "`ortholab tune`: counts, best.json text and the printed summary. "
      "on_evaluation(index, max_evals, objective, best) after each one "
      "(True: the CLI's lines on stderr).");
  m.def(
      "merge",
      [](const std::vector<std::string>& inputs, const std::string& out_dir) {
        ReleasedCall call;
        MergeSweeps(inputs, out_dir);
      },
      py::arg("inputs"), py::arg("out_dir"), "`ortholab merge`.");
  m.def("collect_results", &Collect, py::arg("roots"), py::arg("verify_traces"),
        "(id, dir, result.json text) of every verified result under roots "
        "(what `table` and `check` read).");
  m.def("stored_runs", &StoredRuns, py::arg("dir"),
        "(paths JSON text, [(index, id, params JSON text, result.json "
        "text)]) of DIR's results store, each result verified.");
  m.def("verified_summary", &VerifiedSummary, py::arg("summary_json"),
        "summary.json's text once it and its summary.csv verify.");
  m.def("verified_run", &VerifiedRun, py::arg("dir"),
        "DIR/result.json's text once it and its trace.csv verify.");
  m.def("controllers", &Controllers,
        "The registry as JSON text (`controllers TYPE --json` per type).");
  m.def("inspect", &Inspect, py::arg("model"), py::arg("controller"),
        py::arg("config"), "`inspect --json` as JSON text.");
  m.def(
      "load_plugin",
      [](const std::string& path) {
        ReleasedCall call;
        LoadPlugin(path);
      },
      py::arg("path"), "Loads a controller plugin (as --plugin).");
  m.def("loaded_plugins", &LoadedPlugins, "Every plugin loaded so far.");
  m.def("_worker_python", &WorkerPython, py::arg("expression"),
        py::arg("timeout_s"),
        "Test hook: str(eval(expression)) in a forked worker process.");
  m.def("data_dir", &DataDir,
        "The data folder DataDir() finds (share/ortholab or the checkout).");
}
