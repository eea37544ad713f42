#include "sweep/tune.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <nlopt.hpp>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/files.h"
#include "core/json_path.h"
#include "core/text.h"
#include "experiment/runner.h"
#include "experiment/spec.h"
#include "report/result.h"
#include "report/results_dir.h"
#include "sweep/evaluate.h"
#include "sweep/sweep_spec.h"
#include "sweep/worker_pool.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

constexpr int kTuneSchema = 1;

// Strict: the whole text must be a finite number.
bool ParseNumber(const std::string& text, double* out) {
  std::string t(Trim(text));
  if (t.empty()) return false;
  const char* end = t.data() + t.size();
  auto r = std::from_chars(t.data(), end, *out);
  return r.ec == std::errc() && r.ptr == end && std::isfinite(*out);
}

struct Algorithm {
  const char* name;
  nlopt::algorithm id;
  bool global;
};
constexpr Algorithm kAlgorithms[] = {
    {"bobyqa", nlopt::LN_BOBYQA, false},
    {"neldermead", nlopt::LN_NELDERMEAD, false},
    {"cobyla", nlopt::LN_COBYLA, false},
    {"sbplx", nlopt::LN_SBPLX, false},
    {"direct", nlopt::GN_DIRECT, true},
    {"crs2", nlopt::GN_CRS2_LM, true},
    {"isres", nlopt::GN_ISRES, true},
};

const Algorithm& FindAlgorithm(const std::string& name) {
  std::string names;
  for (const auto& a : kAlgorithms) {
    if (name == a.name) return a;
    names += (names.empty() ? "" : ", ") + std::string(a.name);
  }
  throw InputError("--algorithm", name,
                   "unknown algorithm; expected one of " + names);
}

// One experiment the objective is measured on.
struct Scenario {
  std::string file;
  std::string name;           // unique among the scenarios (history columns)
  Json resolved;              // resolved spec, --set applied
  Json document;              // its document: --param values are set here
  std::vector<bool> integer;  // per param: the field holds an integer
};

struct ScenarioEval {
  std::string id;
  std::string status;  // run status, or "null_metric"
  std::string message;
  double objective = kTunePenalty;
};

struct Evaluation {
  std::vector<double> values;
  double objective = kTunePenalty;
  std::vector<ScenarioEval> scenarios;
};

class Tuner {
 public:
  Tuner(const TuneOptions& o) : o_(o) {}

  TuneOutcome Run();

 private:
  void Validate();
  // Internal (optimiser) coordinate <-> field value.
  double ToValue(size_t i, double x) const;
  double ToInternal(size_t i, double v) const {
    return params_[i].log ? std::log(v) : v;
  }
  ScenarioEval EvaluateScenario(size_t s, const std::vector<double>& values);
  double Evaluate(const std::vector<double>& values);
  void CheckObjectiveKeys(const Evaluation& start);
  void WriteOutputs(const std::string& nlopt_result);
  Json ParamsJson(const std::vector<double>& values) const;

  const TuneOptions& o_;
  std::vector<TuneParam> params_;
  std::vector<ObjectiveTerm> terms_;
  std::vector<Scenario> scenarios_;
  const Algorithm* algorithm_ = nullptr;
  std::vector<double> start_values_, start_internal_;
  ModelCache models_;
  RerunReasons reruns_;
  // One worker, forked after Validate loaded the plugins and specs.
  std::unique_ptr<WorkerPool> pool_;
  std::vector<Evaluation> history_;
  size_t best_ = 0;
  TuneOutcome outcome_;
};

void Tuner::Validate() {
  if (o_.params.empty())
    throw InputError("--param", "",
                     "at least one --param PATH=LO:HI is needed");
  std::set<std::string> seen;
  for (const auto& text : o_.params) {
    TuneParam p = ParseTuneParam(text);
    if (!seen.insert(p.path).second)
      throw InputError("--param", p.path, "given twice");
    params_.push_back(p);
  }
  terms_ = ParseObjective(o_.objective);
  algorithm_ = &FindAlgorithm(o_.algorithm);
  if (o_.aggregate != "mean" && o_.aggregate != "max")
    throw InputError("--aggregate", o_.aggregate, "expected mean or max");
  if (o_.max_evals < 1)
    throw InputError("--max-evals", std::to_string(o_.max_evals),
                     "expected at least 1 (the start point)");

  std::vector<std::string> files = {o_.experiment};
  files.insert(files.end(), o_.scenarios.begin(), o_.scenarios.end());
  std::map<std::string, int> name_count;
  for (const auto& file : files) {
    Scenario s;
    s.file = file;
    const ExperimentSpec spec = LoadExperiment(file, o_.sets);
    s.resolved = ExperimentToJson(spec);
    s.document = spec.document;
    s.name = s.resolved.value("name", "scenario");
    if (++name_count[s.name] > 1)
      s.name += "#" + std::to_string(name_count[s.name]);
    for (const auto& p : params_) {
      const Json* v = nullptr;
      try {
        v = &GetAtPath(s.resolved, p.path, "--param");
      } catch (const InputError& e) {
        throw InputError("--param", p.path,
                         e.message() + (file == o_.experiment
                                            ? std::string()
                                            : " (in scenario " + file + ")"));
      }
      if (!v->is_number())
        throw InputError(
            "--param", p.path,
            "expected a numeric field, got " + DescribeJson(*v) +
                (file == o_.experiment ? "" : " in scenario " + file));
      s.integer.push_back(v->is_number_integer());
    }
    scenarios_.push_back(std::move(s));
  }
  // The start point: EXP's own values, clamped into the bounds.
  for (size_t i = 0; i < params_.size(); ++i) {
    double v = GetAtPath(scenarios_[0].resolved, params_[i].path, "--param")
                   .get<double>();
    v = std::clamp(v, params_[i].lo, params_[i].hi);
    start_values_.push_back(v);
    start_internal_.push_back(ToInternal(i, v));
  }
}

double Tuner::ToValue(size_t i, double x) const {
  // The exact start value when the optimiser returns to the start, so it
  // hits the same cached run (exp(log(v)) may differ from v by an ulp).
  if (x == start_internal_[i]) return start_values_[i];
  double v = params_[i].log ? std::exp(x) : x;
  // Some algorithms overshoot a bound by roundoff.
  return std::clamp(v, params_[i].lo, params_[i].hi);
}

ScenarioEval Tuner::EvaluateScenario(size_t s,
                                     const std::vector<double>& values) {
  const Scenario& sc = scenarios_[s];
  Json doc = sc.document;
  for (size_t i = 0; i < params_.size(); ++i) {
    Json v = sc.integer[i] ? Json(static_cast<int64_t>(std::llround(values[i])))
                           : Json(values[i]);
    SetSpecAtPath(doc, params_[i].path, v, "--param");
  }
  std::string what =
      "tune: eval " + std::to_string(history_.size()) + " scenario " + sc.name;
  for (size_t i = 0; i < params_.size(); ++i)
    what +=
        ", " + params_[i].path + "=" + FormatNumber(values[i], kShortestDigits);
  const VariantEvaluation run = EvaluateIsolated(
      doc, sc.file, (fs::path(o_.out_dir) / "runs").string(),
      /*trace=*/false, o_.isolation, pool_.get(), &models_.identities(), what);
  ++(run.reused ? outcome_.runs_reused : outcome_.runs_executed);
  if (!run.rerun_why.empty()) reruns_.Add(run.rerun_why);
  const Json& result = run.result;
  ScenarioEval ev;
  ev.id = run.id;
  ev.status = result.value("status", "error");
  ev.message = result.value("message", "");
  if (ev.status != "ok") return ev;
  double total = 0.0;
  for (const auto& t : terms_) {
    const Json* v = FindResultValue(result, t.key);
    if (v == nullptr || !v->is_number() || !std::isfinite(v->get<double>())) {
      ev.status = "null_metric";
      ev.message =
          t.key + " is " + (v == nullptr ? "missing" : DescribeJson(*v));
      return ev;
    }
    total += t.weight * v->get<double>();
  }
  ev.objective = total;
  return ev;
}

double Tuner::Evaluate(const std::vector<double>& values) {
  Evaluation e;
  e.values = values;
  double sum = 0.0, worst = -HUGE_VAL;
  for (size_t s = 0; s < scenarios_.size(); ++s) {
    e.scenarios.push_back(EvaluateScenario(s, values));
    sum += e.scenarios.back().objective;
    worst = std::max(worst, e.scenarios.back().objective);
  }
  e.objective = o_.aggregate == "max" ? worst : sum / scenarios_.size();
  history_.push_back(e);
  // Strictly better only: ties keep the earliest evaluation.
  if (e.objective < history_[best_].objective) best_ = history_.size() - 1;
  if (o_.progress) {
    std::fprintf(stderr, "tune: eval %zu/%d objective %.6g (best %.6g)\n",
                 history_.size() - 1, o_.max_evals, e.objective,
                 history_[best_].objective);
  }
  if (o_.on_evaluation)
    o_.on_evaluation(static_cast<int>(history_.size()) - 1, o_.max_evals,
                     e.objective, history_[best_].objective);
  return e.objective;
}

// A key that no ok start result holds is a typo, not a failed run.
void Tuner::CheckObjectiveKeys(const Evaluation& start) {
  for (const auto& sev : start.scenarios) {
    if (sev.status != "null_metric") continue;
    const fs::path dir = fs::path(o_.out_dir) / "runs" / sev.id;
    Json r;
    std::string why;
    if (!VerifyResult(dir.string(), &r, &why))
      throw std::runtime_error((dir / kResultFileName).string() +
                               ": not a verified result: " + why);
    for (const auto& t : terms_) {
      if (FindResultValue(r, t.key) != nullptr) continue;
      std::string have;
      for (auto it = r["metrics"].begin(); it != r["metrics"].end(); ++it)
        have += (have.empty() ? "" : ", ") + it.key();
      throw InputError("--objective", t.key,
                       "no such metric in the results (have: " + have +
                           "; windows as windows.<name>.<key>)");
    }
  }
}

Json Tuner::ParamsJson(const std::vector<double>& values) const {
  Json p = Json::object();
  for (size_t i = 0; i < params_.size(); ++i) p[params_[i].path] = values[i];
  return p;
}

std::string CsvCell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

void Tuner::WriteOutputs(const std::string& nlopt_result) {
  const fs::path dir(o_.out_dir);
  Json scenarios = Json::array();
  for (const auto& s : scenarios_)
    scenarios.push_back({{"file", s.file}, {"name", s.name}});
  Json param_specs = Json::array();
  for (const auto& p : params_)
    param_specs.push_back(
        {{"path", p.path}, {"lo", p.lo}, {"hi", p.hi}, {"log", p.log}});

  // history.json and history.csv: one row per evaluation.
  Json rows = Json::array();
  std::ostringstream csv;
  csv << "eval";
  for (const auto& p : params_) csv << "," << CsvCell(p.path);
  csv << ",objective";
  for (const auto& s : scenarios_) {
    csv << "," << CsvCell(s.name + ".objective") << ","
        << CsvCell(s.name + ".status") << "," << CsvCell(s.name + ".id");
  }
  csv << "\n";
  for (size_t k = 0; k < history_.size(); ++k) {
    const Evaluation& e = history_[k];
    Json per = Json::array();
    csv << k;
    for (double v : e.values) csv << "," << FormatNumber(v, kShortestDigits);
    csv << "," << FormatNumber(e.objective, kShortestDigits);
    for (size_t s = 0; s < e.scenarios.size(); ++s) {
      const ScenarioEval& se = e.scenarios[s];
      per.push_back({{"scenario", scenarios_[s].name},
                     {"id", se.id},
                     {"objective", se.objective},
                     {"status", se.status},
                     {"message", se.message}});
      csv << "," << FormatNumber(se.objective, kShortestDigits) << ","
          << CsvCell(se.status) << "," << se.id;
    }
    csv << "\n";
    rows.push_back({{"eval", k},
                    {"params", ParamsJson(e.values)},
                    {"objective", e.objective},
                    {"scenarios", per}});
  }
  Json history = {{"schema_version", kTuneSchema},
                  {"params", param_specs},
                  {"scenarios", scenarios},
                  {"evaluations", rows}};
  WriteFileAtomic((dir / "history.json").string(), DumpJson(history));
  WriteFileAtomic((dir / "history.csv").string(), csv.str());

  const Evaluation& start = history_.front();
  const Evaluation& best = history_[best_];
  const double gain = start.objective - best.objective;
  Json best_runs = Json::array();
  for (const auto& se : best.scenarios) best_runs.push_back(se.id);
  Json doc = {
      {"schema_version", kTuneSchema},
      {"params", ParamsJson(best.values)},
      {"objective", best.objective},
      {"best_eval", best_},
      {"runs", best_runs},
      {"start",
       {{"params", ParamsJson(start.values)}, {"objective", start.objective}}},
      {"improvement",
       {{"absolute", gain},
        {"relative", start.objective != 0.0
                         ? Json(gain / std::abs(start.objective))
                         : Json(nullptr)}}},
      {"evaluations", history_.size()},
      {"max_evals", o_.max_evals},
      {"algorithm", algorithm_->name},
      {"nlopt_result", nlopt_result},
      {"seed", o_.seed},
      {"objective_spec", o_.objective},
      {"aggregate", o_.aggregate},
      {"penalty", kTunePenalty},
      {"param_bounds", param_specs},
      {"scenarios", scenarios}};
  WriteFileAtomic((dir / "best.json").string(), DumpJson(doc));
  outcome_.best = doc;
}

const char* NloptResultName(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS:
      return "success";
    case nlopt::STOPVAL_REACHED:
      return "stopval_reached";
    case nlopt::FTOL_REACHED:
      return "ftol_reached";
    case nlopt::XTOL_REACHED:
      return "xtol_reached";
    case nlopt::MAXEVAL_REACHED:
      return "maxeval_reached";
    case nlopt::MAXTIME_REACHED:
      return "maxtime_reached";
    default:
      return "other";
  }
}

struct ObjectiveData {
  Tuner* tuner;
  std::function<double(const std::vector<double>&)> f;
};

double NloptObjective(const std::vector<double>& x, std::vector<double>&,
                      void* data) {
  return static_cast<ObjectiveData*>(data)->f(x);
}

TuneOutcome Tuner::Run() {
  Validate();
  std::error_code ec;
  fs::create_directories(fs::path(o_.out_dir) / "runs", ec);
  if (ec)
    throw std::runtime_error("cannot create " + o_.out_dir + ": " +
                             ec.message());
  RemoveOrphanTemporaries(o_.out_dir);  // history and best.json go here
  pool_ = std::make_unique<WorkerPool>(1, VariantJob(&models_),
                                       o_.isolation.run_memory_MB);
  // Evaluation 0 is always the start point, so the improvement is measured.
  Evaluate(start_values_);
  CheckObjectiveKeys(history_.front());

  std::string result = "maxeval_reached";
  if (o_.max_evals > 1) {
    const size_t n = params_.size();
    nlopt::opt opt(algorithm_->id, static_cast<unsigned>(n));
    std::vector<double> lo(n), hi(n), step(n);
    for (size_t i = 0; i < n; ++i) {
      lo[i] = ToInternal(i, params_[i].lo);
      hi[i] = ToInternal(i, params_[i].hi);
      step[i] = 0.1 * (hi[i] - lo[i]);  // a tenth of the range to start
    }
    opt.set_lower_bounds(lo);
    opt.set_upper_bounds(hi);
    if (!algorithm_->global) opt.set_initial_step(step);
    opt.set_maxeval(o_.max_evals - 1);
    opt.set_xtol_rel(1e-8);
    std::exception_ptr error;
    ObjectiveData data{this, [&](const std::vector<double>& x) {
                         if (error) return kTunePenalty;
                         try {
                           std::vector<double> v(n);
                           for (size_t i = 0; i < n; ++i)
                             v[i] = ToValue(i, x[i]);
                           return Evaluate(v);
                         } catch (...) {
                           // I/O failure or bad input: stop, rethrow below.
                           error = std::current_exception();
                           opt.force_stop();
                           return kTunePenalty;
                         }
                       }};
    opt.set_min_objective(NloptObjective, &data);
    nlopt::srand(static_cast<unsigned long>(o_.seed));
    std::vector<double> x = start_internal_;
    double f = 0.0;
    try {
      result = NloptResultName(opt.optimize(x, f));
    } catch (const nlopt::roundoff_limited&) {
      result = "roundoff_limited";  // the best point so far stands
    } catch (const nlopt::forced_stop&) {
      if (!error) result = "forced_stop";
    }
    if (error) std::rethrow_exception(error);
  }
  outcome_.evaluations = static_cast<int>(history_.size());
  outcome_.runs_rerun = static_cast<int>(reruns_.count());
  outcome_.rerun_message = reruns_.Message();
  WriteOutputs(result);
  return outcome_;
}

}  // namespace

TuneParam ParseTuneParam(const std::string& text) {
  size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw InputError("--param", text, "expected PATH=LO:HI or PATH=LO:HI:log");
  }
  TuneParam p;
  p.path = std::string(Trim(text.substr(0, eq)));
  SplitPath(p.path, "--param");
  std::vector<std::string> parts;
  std::string rest = text.substr(eq + 1);
  for (size_t start = 0;;) {
    size_t c = rest.find(':', start);
    parts.push_back(rest.substr(start, c - start));
    if (c == std::string::npos) break;
    start = c + 1;
  }
  if (parts.size() == 3) {
    if (Trim(parts[2]) != "log")
      throw InputError("--param", p.path,
                       "expected LO:HI or LO:HI:log, got '" + rest + "'");
    p.log = true;
  } else if (parts.size() != 2) {
    throw InputError("--param", p.path,
                     "expected LO:HI or LO:HI:log, got '" + rest + "'");
  }
  if (!ParseNumber(parts[0], &p.lo) || !ParseNumber(parts[1], &p.hi)) {
    throw InputError("--param", p.path,
                     "expected numbers LO:HI, got '" + rest + "'");
  }
  if (p.lo >= p.hi) {
    throw InputError("--param", p.path,
                     "expected LO < HI, got " +
                         FormatNumber(p.lo, kShortestDigits) +
                         " >= " + FormatNumber(p.hi, kShortestDigits));
  }
  if (p.log && p.lo <= 0) {
    throw InputError(
        "--param", p.path,
        "a log range needs LO > 0, got " + FormatNumber(p.lo, kShortestDigits));
  }
  return p;
}

std::vector<ObjectiveTerm> ParseObjective(const std::string& text) {
  std::vector<ObjectiveTerm> terms;
  std::vector<std::string> parts;
  for (size_t start = 0;;) {
    size_t c = text.find('+', start);
    parts.push_back(text.substr(start, c - start));
    if (c == std::string::npos) break;
    start = c + 1;
  }
  for (const auto& raw : parts) {
    std::string part(Trim(raw));
    ObjectiveTerm t;
    size_t star = part.find('*');
    if (star != std::string::npos) {
      if (!ParseNumber(part.substr(0, star), &t.weight)) {
        throw InputError("--objective", text,
                         "expected a number before '*' in '" + part + "'");
      }
      t.key = std::string(Trim(part.substr(star + 1)));
    } else {
      t.key = part;
    }
    bool ok = !t.key.empty();
    for (char c : t.key) {
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' ||
            c == '.')) {
        ok = false;
      }
    }
    if (!ok) {
      throw InputError("--objective", text,
                       "expected w*key terms joined by + (key like ah or "
                       "windows.after_step.ah), got '" +
                           part + "'");
    }
    ValidateResultKey(t.key, "--objective", text);
    terms.push_back(t);
  }
  return terms;
}

TuneOutcome RunTune(const TuneOptions& o) { return Tuner(o).Run(); }

std::string TuneSummary(const TuneOutcome& outcome,
                        const std::string& out_dir) {
  const Json& b = outcome.best;
  auto params = [](const Json& p) {
    std::string s;
    for (auto it = p.begin(); it != p.end(); ++it)
      s += "  " + it.key() + "=" +
           FormatNumber(it->get<double>(), kMessageDigits);
    return s;
  };
  char line[512];
  std::string out;
  std::snprintf(line, sizeof(line),
                "tune: %d evaluations (%d runs simulated, %d reused), "
                "algorithm %s, seed %llu\n",
                outcome.evaluations, outcome.runs_executed, outcome.runs_reused,
                b["algorithm"].get<std::string>().c_str(),
                static_cast<unsigned long long>(b["seed"].get<uint64_t>()));
  out += line;
  out += "start: objective " +
         FormatNumber(b["start"]["objective"], kMessageDigits) +
         params(b["start"]["params"]) + "\n";
  out += "best:  objective " + FormatNumber(b["objective"], kMessageDigits) +
         " (eval " + std::to_string(b["best_eval"].get<int>()) + ")" +
         params(b["params"]) + "\n";
  const Json& rel = b["improvement"]["relative"];
  out += "improvement: " +
         FormatNumber(b["improvement"]["absolute"], kMessageDigits) +
         (rel.is_null()
              ? std::string()
              : " (" + FormatNumber(100.0 * rel.get<double>(), kMessageDigits) +
                    " %)") +
         "\n";
  out += "-> " + (fs::path(out_dir) / "best.json").string() + "\n";
  return out;
}

}  // namespace ortholab
