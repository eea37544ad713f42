#include "sweep/tune.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <deque>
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
#include "core/input.h"
#include "core/json_path.h"
#include "core/text.h"
#include "experiment/runner.h"
#include "experiment/spec.h"
#include "report/result.h"
#include "report/results_dir.h"
#include "sweep/evaluate.h"
#include "sweep/pool_setup.h"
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
  bool constraints;  // takes inequality constraints natively
};
constexpr Algorithm kAlgorithms[] = {
    {"bobyqa", nlopt::LN_BOBYQA, false, false},
    {"neldermead", nlopt::LN_NELDERMEAD, false, false},
    {"cobyla", nlopt::LN_COBYLA, false, true},
    {"sbplx", nlopt::LN_SBPLX, false, false},
    {"direct", nlopt::GN_DIRECT, true, false},
    {"crs2", nlopt::GN_CRS2_LM, true, false},
    {"isres", nlopt::GN_ISRES, true, true},
    {"auglag", nlopt::AUGLAG, false, true},  // around --local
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

// One run of an evaluation: a scenario under one draw of the uncertainty.
struct Case {
  size_t scenario = 0;
  int64_t draw = -1;  // -1: no uncertainty, the scenario as it is
  Json document;      // the scenario's document with the draw's values
  std::string name;   // "<scenario>" or "<scenario>.d<draw>" (history columns)
};

struct CaseEval {
  std::string id;
  std::string status;  // run status, or "null_metric"
  std::string message;
  double objective = kTunePenalty;
  // Per constraint: its expression's value (the penalty when failed); for
  // a constraint on success, unused.
  std::vector<double> constraint_values;
  bool success = false;  // ok, and every constraint met in this case
  Json metrics;          // the result's metrics (ok runs)
};

struct Evaluation {
  std::vector<double> values;
  double objective = kTunePenalty;
  std::vector<double> constraints;  // aggregated, per constraint
  double violation = 0.0;           // sum of the violations
  bool feasible = true;
  double merit = kTunePenalty;  // what the optimiser minimises
  std::vector<CaseEval> cases;
};

// Ranks evaluations: a feasible one before an infeasible one, then the
// lower objective among feasible ones, the lower violation (then
// objective) among infeasible ones. Strict: ties keep the earlier.
bool Better(const Evaluation& a, const Evaluation& b) {
  if (a.feasible != b.feasible) return a.feasible;
  if (a.feasible) return a.objective < b.objective;
  if (a.violation != b.violation) return a.violation < b.violation;
  return a.objective < b.objective;
}

class Tuner {
 public:
  Tuner(const TuneOptions& o) : o_(o) {}

  TuneOutcome Run();

 private:
  void Validate();
  void BuildCases();
  // Internal (optimiser) coordinate <-> field value.
  double ToValue(size_t i, double x) const;
  double ToInternal(size_t i, double v) const {
    return params_[i].log ? std::log(v) : v;
  }
  // Every case of `values` (runs in the pool's workers), in case order.
  std::vector<CaseEval> EvaluateCases(const std::vector<double>& values);
  CaseEval Score(const std::string& id, const Json& result) const;
  double Evaluate(const std::vector<double>& values);
  void CheckObjectiveKeys(const Evaluation& start);
  void WriteOutputs(const std::string& nlopt_result);
  Json ParamsJson(const std::vector<double>& values) const;
  Json Aggregates(const Evaluation& e) const;
  Json AggregatedMetrics(const Evaluation& e) const;
  Json ConstraintsJson(const Evaluation& e) const;

  const TuneOptions& o_;
  std::vector<TuneParam> params_;
  std::vector<ObjectiveTerm> terms_;
  std::vector<TuneConstraint> constraints_;
  bool penalty_ = false;  // constraints by the penalty, not NLopt
  std::vector<Scenario> scenarios_;
  std::vector<Case> cases_;
  bool has_draws_ = false;
  std::optional<UncertaintyBlock> uncertainty_;  // the tune file's first
  const Algorithm* algorithm_ = nullptr;
  std::vector<double> start_values_, start_internal_;
  ModelCache models_;
  // The run cache and its workers, forked after Validate loaded the plugins
  // and specs.
  std::unique_ptr<RunCache> cache_;
  std::vector<Json> start_results_;  // evaluation 0's, in case order
  std::vector<Evaluation> history_;
  size_t best_ = 0;
  TuneOutcome outcome_;
};

void Tuner::Validate() {
  uncertainty_ = o_.uncertainty;
  if (o_.jobs < 1)
    throw InputError("--jobs", std::to_string(o_.jobs), "expected >= 1");
  params_ = ParseTuneParams(o_.params);
  std::set<std::string> seen;
  for (const auto& p : params_) seen.insert(p.path);
  terms_ = ParseObjective(o_.objective);
  algorithm_ = &FindAlgorithm(o_.algorithm);
  if (o_.local != "bobyqa" && o_.local != "cobyla")
    throw InputError("--local", o_.local, "expected bobyqa or cobyla");
  for (const auto& text : o_.constraints)
    constraints_.push_back(ParseTuneConstraint(text));
  penalty_ = !constraints_.empty() && !algorithm_->constraints;
  for (const auto& [path, value] : o_.start) {
    if (seen.count(path) == 0)
      throw InputError("start", path, "not a tuned --param");
    if (!std::isfinite(value))
      throw InputError("start", path, "expected a finite number");
  }
  if (!IsTuneAggregate(o_.aggregate))
    throw InputError("--aggregate", o_.aggregate,
                     "expected mean, max, p90, p95, cvar90, cvar95 or success");
  if (o_.max_evals < 1)
    throw InputError("--max-evals", std::to_string(o_.max_evals),
                     "expected at least 1 (the start point)");

  std::vector<std::string> files = {o_.experiment};
  files.insert(files.end(), o_.scenarios.begin(), o_.scenarios.end());
  std::map<std::string, int> name_count;
  std::vector<std::pair<std::string, Json>> sets;
  for (const auto& set : o_.sets) sets.push_back(ParseAssignment(set, "--set"));
  for (const auto& file : files) {
    Scenario s;
    s.file = file;
    // The experiment's uncertainty block is the tune's, not a spec field.
    Json doc = ReadJsonFile(file);
    if (doc.is_object() && doc.contains("uncertainty")) {
      if (file != o_.experiment)
        throw InputError(file, "uncertainty",
                         "a scenario has no uncertainty block of its own; "
                         "put it in the experiment or the tune file");
      if (!uncertainty_)
        uncertainty_ =
            ParseUncertainty(doc["uncertainty"], file, "uncertainty");
      doc.erase("uncertainty");
    }
    const ExperimentSpec spec = ParseWithOverrides(std::move(doc), file, sets);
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
    const auto given = o_.start.find(params_[i].path);
    if (given != o_.start.end()) v = given->second;
    v = std::clamp(v, params_[i].lo, params_[i].hi);
    start_values_.push_back(v);
    start_internal_.push_back(ToInternal(i, v));
  }
  BuildCases();
}

void Tuner::BuildCases() {
  int64_t draws = 0;
  if (uncertainty_) {
    draws = o_.draws >= 1 ? o_.draws : uncertainty_->draws;
    if (draws < 1)
      throw InputError(uncertainty_->file, "uncertainty.draws",
                       "expected the number of draws per evaluation (or "
                       "--draws N)");
    for (const auto& f : uncertainty_->fields)
      for (const auto& p : params_)
        if (f.path == p.path || f.path.rfind(p.path + ".", 0) == 0 ||
            p.path.rfind(f.path + ".", 0) == 0)
          throw InputError(
              "--param", p.path,
              "is drawn by the uncertainty block too (" + f.json_path + ")");
  } else if (o_.draws >= 0) {
    throw InputError("--draws", std::to_string(o_.draws),
                     "there is no uncertainty block to draw from");
  }
  has_draws_ = draws > 0;
  for (size_t s = 0; s < scenarios_.size(); ++s) {
    const Scenario& sc = scenarios_[s];
    if (has_draws_) CheckUncertaintyPaths(*uncertainty_, sc.resolved);
    for (int64_t d = has_draws_ ? 0 : -1; d < draws; ++d) {
      Case c;
      c.scenario = s;
      c.draw = d;
      c.document = sc.document;
      c.name = sc.name;
      if (d >= 0) {
        c.name += ".d" + std::to_string(d);
        for (const auto& [path, value] :
             UncertaintyDraw(*uncertainty_, sc.resolved, d))
          SetSpecAtPath(c.document, path, value, "uncertainty");
      }
      cases_.push_back(std::move(c));
    }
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

std::vector<CaseEval> Tuner::EvaluateCases(const std::vector<double>& values) {
  std::vector<CacheCase> runs;
  for (const Case& c : cases_) {
    const Scenario& sc = scenarios_[c.scenario];
    CacheCase run{c.document, sc.file,
                  "tune: eval " + std::to_string(history_.size()) +
                      " scenario " + c.name};
    for (size_t i = 0; i < params_.size(); ++i) {
      Json v = sc.integer[i]
                   ? Json(static_cast<int64_t>(std::llround(values[i])))
                   : Json(values[i]);
      SetSpecAtPath(run.doc, params_[i].path, v, "--param");
      run.what += ", " + params_[i].path + "=" +
                  FormatNumber(values[i], kShortestDigits);
    }
    runs.push_back(std::move(run));
  }
  std::vector<CaseEval> evals;
  std::vector<CachedRun> results = cache_->Evaluate(runs);
  for (const CachedRun& r : results) evals.push_back(Score(r.id, r.result));
  if (history_.empty()) {
    // The start's results, for CheckObjectiveKeys.
    for (CachedRun& r : results) start_results_.push_back(std::move(r.result));
  }
  return evals;
}

// The objective of one case's result; a failed run or a missing metric gets
// the penalty.
CaseEval Tuner::Score(const std::string& id, const Json& result) const {
  CaseEval ev;
  ev.id = id;
  ev.status = result.value("status", "error");
  ev.message = result.value("message", "");
  ev.constraint_values.assign(constraints_.size(), kTunePenalty);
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
    total += TermValue(t, v->get<double>());
  }
  std::vector<double> values;
  for (const auto& c : constraints_) {
    double value = 0.0;
    for (const auto& t : c.terms) {
      const Json* v = FindResultValue(result, t.key);
      if (v == nullptr || !v->is_number() || !std::isfinite(v->get<double>())) {
        ev.status = "null_metric";
        ev.message =
            t.key + " is " + (v == nullptr ? "missing" : DescribeJson(*v));
        ev.constraint_values.assign(constraints_.size(), kTunePenalty);
        return ev;
      }
      value += TermValue(t, v->get<double>());
    }
    values.push_back(value);
  }
  // A finite metric may still overflow an expression (a huge weight).
  bool finite = std::isfinite(total);
  for (double v : values) finite = finite && std::isfinite(v);
  if (!finite) {
    ev.status = "null_metric";
    ev.message = "the objective or a constraint is not finite";
    return ev;
  }
  ev.objective = total;
  ev.constraint_values = std::move(values);
  ev.success = true;
  for (size_t j = 0; j < constraints_.size(); ++j)
    if (!constraints_[j].terms.empty() &&
        constraints_[j].Margin(ev.constraint_values[j]) < 0)
      ev.success = false;
  ev.metrics = result.value("metrics", Json::object());
  return ev;
}

double Tuner::Evaluate(const std::vector<double>& values) {
  Evaluation e;
  e.values = values;
  e.cases = EvaluateCases(values);
  const size_t n = e.cases.size();
  std::vector<double> objectives;
  size_t successes = 0;
  for (const auto& c : e.cases) {
    objectives.push_back(c.objective);
    if (c.success) ++successes;
  }
  const double success = static_cast<double>(successes) / n;
  e.objective = o_.aggregate == "success"
                    ? 1.0 - success
                    : AggregateValues(o_.aggregate, objectives);
  double squares = 0.0;
  for (size_t j = 0; j < constraints_.size(); ++j) {
    const TuneConstraint& c = constraints_[j];
    double value = success;
    if (!c.terms.empty()) {
      std::vector<double> v;
      for (const auto& ce : e.cases) v.push_back(ce.constraint_values[j]);
      value = AggregateValues(c.aggregate, v);
    }
    e.constraints.push_back(value);
    const double excess = std::max(0.0, -c.Margin(value));
    e.violation += excess;
    squares += excess * excess;
    if (excess > 0) e.feasible = false;
  }
  e.merit = penalty_ ? e.objective + kConstraintPenalty * squares : e.objective;
  history_.push_back(e);
  if (Better(history_.back(), history_[best_])) best_ = history_.size() - 1;
  if (o_.progress) {
    std::fprintf(stderr, "tune: eval %zu/%d objective %.6g%s (best %.6g)\n",
                 history_.size() - 1, o_.max_evals, e.objective,
                 e.feasible ? "" : " infeasible", history_[best_].objective);
  }
  if (o_.on_evaluation)
    o_.on_evaluation(static_cast<int>(history_.size()) - 1, o_.max_evals,
                     e.objective, history_[best_].objective);
  return e.merit;
}

// A key that no ok start result holds is a typo, not a failed run.
void Tuner::CheckObjectiveKeys(const Evaluation& start) {
  for (size_t k = 0; k < start.cases.size(); ++k) {
    if (start.cases[k].status != "null_metric") continue;
    const Json& r = start_results_.at(k);  // verified by the cache
    auto check = [&](const std::vector<ObjectiveTerm>& terms,
                     const char* origin) {
      for (const auto& t : terms) {
        if (FindResultValue(r, t.key) != nullptr) continue;
        std::string have;
        for (auto it = r["metrics"].begin(); it != r["metrics"].end(); ++it)
          have += (have.empty() ? "" : ", ") + it.key();
        throw InputError(origin, t.key,
                         "no such metric in the results (have: " + have +
                             "; windows as windows.<name>.<key>)");
      }
    };
    check(terms_, "--objective");
    for (const auto& c : constraints_) check(c.terms, "--constraint");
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

// Numeric leaves of a metrics object by dotted key, in key order.
void FlattenNumbers(const Json& j, const std::string& prefix,
                    std::vector<std::pair<std::string, double>>* out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = prefix + it.key();
    if (it->is_object()) {
      FlattenNumbers(*it, key + ".", out);
    } else if (it->is_number() && std::isfinite(it->get<double>())) {
      out->emplace_back(key, it->get<double>());
    }
  }
}

Json Tuner::Aggregates(const Evaluation& e) const {
  std::vector<double> objectives;
  size_t ok = 0;
  for (const auto& c : e.cases) {
    objectives.push_back(c.objective);
    if (c.success) ++ok;
  }
  Json a = Json::object();
  for (const char* name : kTuneAggregates) {
    a[name] = std::string(name) == "success"
                  ? static_cast<double>(ok) / e.cases.size()
                  : AggregateValues(name, objectives);
  }
  return a;
}

Json Tuner::AggregatedMetrics(const Evaluation& e) const {
  // Each metric over the ok cases that have it, by the objective's
  // aggregate (the mean for success).
  std::map<std::string, std::vector<double>> by_key;
  for (const auto& c : e.cases) {
    if (c.status != "ok") continue;
    std::vector<std::pair<std::string, double>> flat;
    FlattenNumbers(c.metrics, "", &flat);
    for (const auto& [key, v] : flat) by_key[key].push_back(v);
  }
  const std::string how = o_.aggregate == "success" ? "mean" : o_.aggregate;
  Json m = Json::object();
  for (auto& [key, values] : by_key) m[key] = AggregateValues(how, values);
  return m;
}

Json Tuner::ConstraintsJson(const Evaluation& e) const {
  Json out = Json::array();
  for (size_t j = 0; j < constraints_.size(); ++j) {
    const TuneConstraint& c = constraints_[j];
    const double margin = c.Margin(e.constraints[j]);
    out.push_back({{"expression", c.text},
                   {"aggregate", c.aggregate},
                   {"value", e.constraints[j]},
                   {"bound", c.bound},
                   {"sense", c.upper ? "<=" : ">="},
                   {"met", margin >= 0},
                   {"margin", margin}});
  }
  return out;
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
  for (const auto& c : constraints_) csv << "," << CsvCell(c.text);
  if (!constraints_.empty()) csv << ",feasible";
  for (const auto& c : cases_) {
    csv << "," << CsvCell(c.name + ".objective") << ","
        << CsvCell(c.name + ".status") << "," << CsvCell(c.name + ".id");
  }
  csv << "\n";
  for (size_t k = 0; k < history_.size(); ++k) {
    const Evaluation& e = history_[k];
    Json per = Json::array();
    csv << k;
    for (double v : e.values) csv << "," << FormatNumber(v, kShortestDigits);
    csv << "," << FormatNumber(e.objective, kShortestDigits);
    for (double v : e.constraints)
      csv << "," << FormatNumber(v, kShortestDigits);
    if (!constraints_.empty()) csv << "," << (e.feasible ? "true" : "false");
    for (size_t s = 0; s < e.cases.size(); ++s) {
      const CaseEval& se = e.cases[s];
      Json row = {{"scenario", scenarios_[cases_[s].scenario].name}};
      if (has_draws_) row["draw"] = cases_[s].draw;
      row["id"] = se.id;
      row["objective"] = se.objective;
      row["status"] = se.status;
      row["message"] = se.message;
      per.push_back(std::move(row));
      csv << "," << FormatNumber(se.objective, kShortestDigits) << ","
          << CsvCell(se.status) << "," << se.id;
    }
    csv << "\n";
    Json row = {{"eval", k},
                {"params", ParamsJson(e.values)},
                {"objective", e.objective},
                {"scenarios", per}};
    if (!constraints_.empty()) {
      row["constraints"] = e.constraints;
      row["feasible"] = e.feasible;
      if (penalty_) row["merit"] = e.merit;
    }
    rows.push_back(std::move(row));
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
  for (const auto& se : best.cases) best_runs.push_back(se.id);
  Json doc = {
      {"schema_version", kTuneSchema},
      {"params", ParamsJson(best.values)},
      {"objective", best.objective},
      {"aggregates", Aggregates(best)},
      {"metrics", AggregatedMetrics(best)},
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
      {"local", algorithm_->id == nlopt::AUGLAG ? Json(o_.local) : Json()},
      {"nlopt_result", nlopt_result},
      {"seed", o_.seed},
      {"objective_spec", o_.objective},
      {"aggregate", o_.aggregate},
      {"draws", has_draws_ ? cases_.size() / scenarios_.size() : 0},
      {"feasible", best.feasible},
      {"constraints", ConstraintsJson(best)},
      {"constraint_method", constraints_.empty() ? "none"
                            : penalty_           ? "penalty"
                                                 : "native"},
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
  std::function<double(const std::vector<double>&)> f;
  // The constraints' values g_j <= 0 at x (evaluated by f first).
  std::function<void(const double* x, double* g)> constraints;
};

double NloptObjective(const std::vector<double>& x, std::vector<double>&,
                      void* data) {
  return static_cast<ObjectiveData*>(data)->f(x);
}

void NloptConstraints(unsigned, double* result, unsigned, const double* x,
                      double*, void* data) {
  static_cast<ObjectiveData*>(data)->constraints(x, result);
}

TuneOutcome Tuner::Run() {
  Validate();
  const RunCacheOptions co{o_.out_dir, o_.jobs, o_.isolation,
                           o_.layout_folders};
  // Never more workers than one evaluation's runs.
  cache_ = std::make_unique<RunCache>(co, cases_.size(), &models_);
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
    if (algorithm_->id == nlopt::AUGLAG) {
      nlopt::opt local(
          o_.local == "cobyla" ? nlopt::LN_COBYLA : nlopt::LN_BOBYQA,
          static_cast<unsigned>(n));
      local.set_xtol_rel(1e-8);
      local.set_initial_step(step);
      opt.set_local_optimizer(local);
    }
    std::exception_ptr error;
    std::vector<double> last_x;  // where the last evaluation was
    auto evaluate = [&](const std::vector<double>& x) {
      if (error) return kTunePenalty;
      try {
        std::vector<double> v(n);
        for (size_t i = 0; i < n; ++i) v[i] = ToValue(i, x[i]);
        const double merit = Evaluate(v);
        last_x = x;
        return merit;
      } catch (...) {
        // I/O failure or bad input: stop, rethrow below.
        error = std::current_exception();
        opt.force_stop();
        return kTunePenalty;
      }
    };
    ObjectiveData data{
        evaluate, [&](const double* x, double* g) {
          // NLopt asks for the constraints where it has just
          // evaluated the objective: that evaluation's.
          const std::vector<double> at(x, x + n);
          if (at != last_x) evaluate(at);
          const Evaluation& e = history_.back();
          for (size_t j = 0; j < constraints_.size(); ++j)
            g[j] = error ? kTunePenalty
                         : -constraints_[j].Margin(e.constraints[j]);
        }};
    opt.set_min_objective(NloptObjective, &data);
    if (!constraints_.empty() && !penalty_)
      opt.add_inequality_mconstraint(
          NloptConstraints, &data,
          std::vector<double>(constraints_.size(), 0.0));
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
  outcome_.runs_executed = static_cast<int>(cache_->executed());
  outcome_.runs_reused = static_cast<int>(cache_->reused());
  outcome_.runs_rerun = static_cast<int>(cache_->reruns().count());
  outcome_.rerun_message = cache_->reruns().Message();
  WriteOutputs(result);
  const Evaluation& best = history_[best_];
  for (size_t i = 0; i < params_.size(); ++i)
    outcome_.best_params[params_[i].path] = best.values[i];
  outcome_.best_objective = best.objective;
  outcome_.feasible = best.feasible;
  outcome_.best_metrics = outcome_.best["metrics"];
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

namespace {

// Reads an objective expression left to right (ParseObjective).
class ObjectiveParser {
 public:
  ObjectiveParser(const std::string& text, const std::string& origin)
      : text_(text), origin_(origin) {}

  std::vector<ObjectiveTerm> Parse() {
    std::vector<ObjectiveTerm> terms;
    for (;;) {
      terms.push_back(Term());
      Space();
      if (pos_ == text_.size()) break;
      if (text_[pos_] != '+') Fail("expected '+' or the end");
      ++pos_;
    }
    return terms;
  }

 private:
  ObjectiveTerm Term() {
    term_start_ = pos_;
    ObjectiveTerm t;
    Space();
    const size_t before = pos_;
    double w = 0.0;
    if (Number(&w)) {
      Space();
      if (!Eat('*')) Fail("expected a number before '*'");
      t.weight = w;
    } else {
      pos_ = before;
      if (pos_ < text_.size() && text_[pos_] != '|' && text_[pos_] != '(' &&
          text_.find('*', pos_) != std::string::npos &&
          text_.find('*', pos_) < TermEnd())
        Fail("expected a number before '*'");
    }
    Space();
    if (Eat('|')) {
      t.kind = ObjectiveTerm::Kind::kAbsDistance;
      Distance(&t);
      if (!Eat('|')) Fail("expected '|' after |key - P");
    } else if (Eat('(')) {
      t.kind = ObjectiveTerm::Kind::kSquaredDistance;
      Distance(&t);
      if (!Eat(')')) Fail("expected ')' after (key - P");
      Space();
      if (!Eat('^') || (Space(), !Eat('2')))
        Fail("expected ^2 after (key - P)");
    } else {
      t.key = Key();
    }
    Space();
    if (t.kind != ObjectiveTerm::Kind::kValue && Eat('/')) {
      Space();
      if (!Number(&t.scale) || t.scale <= 0)
        Fail("expected a tolerance > 0 after '/'");
    }
    return t;
  }

  // "key - P" or "key + P" inside |...| or (...).
  void Distance(ObjectiveTerm* t) {
    Space();
    t->key = Key();
    Space();
    const bool minus = Eat('-');
    if (!minus && !Eat('+')) Fail("expected key - P");
    Space();
    if (!Number(&t->target)) Fail("expected a number P in key - P");
    if (!minus) t->target = -t->target;
    Space();
  }

  std::string Key() {
    const size_t start = pos_;
    while (pos_ < text_.size() &&
           (std::isalnum(static_cast<unsigned char>(text_[pos_])) ||
            text_[pos_] == '_' || text_[pos_] == '.'))
      ++pos_;
    std::string key = text_.substr(start, pos_ - start);
    if (key.empty()) Fail("expected a metric key (like ah or windows.step.ah)");
    ValidateResultKey(key, origin_, text_);
    return key;
  }

  bool Number(double* out) {
    const char* begin = text_.data() + pos_;
    const char* end = text_.data() + text_.size();
    if (begin < end && *begin == '+') ++begin;
    auto r = std::from_chars(begin, end, *out);
    if (r.ec != std::errc() || !std::isfinite(*out)) return false;
    // A key that starts like a number ("inf_rate") is no number.
    if (r.ptr < end &&
        (std::isalpha(static_cast<unsigned char>(*r.ptr)) || *r.ptr == '_'))
      return false;
    pos_ = static_cast<size_t>(r.ptr - text_.data());
    return true;
  }

  size_t TermEnd() const {
    const size_t plus = text_.find('+', pos_);
    return plus == std::string::npos ? text_.size() : plus;
  }
  void Space() {
    while (pos_ < text_.size() &&
           std::isspace(static_cast<unsigned char>(text_[pos_])))
      ++pos_;
  }
  bool Eat(char c) {
    if (pos_ < text_.size() && text_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  [[noreturn]] void Fail(const std::string& what) const {
    size_t end = text_.find('+', pos_);
    if (end == std::string::npos) end = text_.size();
    throw InputError(
        origin_, text_,
        what + " in '" +
            std::string(Trim(text_.substr(term_start_, end - term_start_))) +
            "' (terms w*key, w*|key - P|/TOL or w*(key - P)^2 joined by +)");
  }

  const std::string& text_;
  const std::string& origin_;
  size_t pos_ = 0;
  size_t term_start_ = 0;
};

}  // namespace

std::vector<TuneParam> ParseTuneParams(const std::vector<std::string>& texts) {
  if (texts.empty())
    throw InputError("--param", "",
                     "at least one --param PATH=LO:HI is needed");
  std::vector<TuneParam> params;
  std::set<std::string> seen;
  for (const auto& text : texts) {
    TuneParam p = ParseTuneParam(text);
    if (!seen.insert(p.path).second)
      throw InputError("--param", p.path, "given twice");
    params.push_back(p);
  }
  return params;
}

std::vector<ObjectiveTerm> ParseObjective(const std::string& text,
                                          const std::string& origin) {
  return ObjectiveParser(text, origin).Parse();
}

double TermValue(const ObjectiveTerm& t, double v) {
  switch (t.kind) {
    case ObjectiveTerm::Kind::kAbsDistance:
      return t.weight * std::abs(v - t.target) / t.scale;
    case ObjectiveTerm::Kind::kSquaredDistance:
      return t.weight * (v - t.target) * (v - t.target) / t.scale;
    case ObjectiveTerm::Kind::kValue:
      break;
  }
  return t.weight * v;
}

TuneConstraint ParseTuneConstraint(const std::string& text) {
  auto fail = [&](const std::string& what) {
    throw InputError("--constraint", text,
                     what +
                         " (expected EXPR <= B or EXPR >= B, EXPR an "
                         "objective expression, AGG(expression) or success)");
  };
  TuneConstraint c;
  c.text = std::string(Trim(text));
  const size_t le = c.text.rfind("<="), ge = c.text.rfind(">=");
  const size_t op = le == std::string::npos   ? ge
                    : ge == std::string::npos ? le
                                              : std::max(le, ge);
  if (op == std::string::npos) fail("no <= or >=");
  c.upper = op == le;
  if (!ParseNumber(c.text.substr(op + 2), &c.bound))
    fail("expected a number after " + c.text.substr(op, 2));
  std::string lhs(Trim(c.text.substr(0, op)));
  if (lhs.empty()) fail("no expression before " + c.text.substr(op, 2));
  if (lhs == "success") {
    c.aggregate = "success";
    return c;
  }
  const size_t paren = lhs.find('(');
  if (paren != std::string::npos && paren > 0 && lhs.back() == ')') {
    const std::string name(Trim(lhs.substr(0, paren)));
    if (IsTuneAggregate(name)) {
      if (name == "success") fail("success takes no expression");
      c.aggregate = name;
      lhs = lhs.substr(paren + 1, lhs.size() - paren - 2);
    } else if (std::all_of(name.begin(), name.end(), [](char ch) {
                 return std::isalnum(static_cast<unsigned char>(ch)) ||
                        ch == '_';
               })) {
      fail("unknown aggregate '" + name +
           "'; expected mean, max, p90, p95, cvar90 or cvar95");
    }
  }
  try {
    c.terms = ParseObjective(lhs, "--constraint");
  } catch (const InputError& e) {
    fail(e.message());
  }
  return c;
}

bool IsTuneAggregate(const std::string& name) {
  for (const char* a : kTuneAggregates)
    if (name == a) return true;
  return false;
}

double AggregateValues(const std::string& name, std::vector<double> v) {
  ORTHOLAB_CHECK(!v.empty(), "no values to aggregate");
  const size_t n = v.size();
  if (name == "mean") {
    double sum = 0.0;
    for (double x : v) sum += x;
    return sum / static_cast<double>(n);
  }
  std::sort(v.begin(), v.end());
  if (name == "max") return v.back();
  if (name == "p90" || name == "p95") {
    const int pct = name == "p90" ? 90 : 95;
    const double h = static_cast<double>((n - 1) * pct) / 100.0;
    const size_t lo = static_cast<size_t>(std::floor(h));
    if (lo + 1 >= n) return v.back();
    return v[lo] + (h - static_cast<double>(lo)) * (v[lo + 1] - v[lo]);
  }
  ORTHOLAB_CHECK(name == "cvar90" || name == "cvar95", name);
  const int tail_pct = name == "cvar90" ? 10 : 5;
  const double tail = static_cast<double>(n * tail_pct) / 100.0;
  if (tail <= 1.0) return v.back();
  double sum = 0.0, left = tail;
  for (size_t i = n; i-- > 0 && left > 0.0;) {
    const double w = std::min(1.0, left);
    sum += w * v[i];
    left -= w;
  }
  return sum / tail;
}

namespace {

// A tune file's keys and the flags that override them.
struct FileKey {
  const char* key;
  const char* flag;
};
constexpr FileKey kFileKeys[] = {
    {"experiment", ""},
    {"params", "--param"},
    {"objective", "--objective"},
    {"aggregate", "--aggregate"},
    {"scenarios", "--scenario"},
    {"algorithm", "--algorithm"},
    {"max_evals", "--max-evals"},
    {"seed", "--seed"},
    {"set", "--set"},
    {"constraints", "--constraint"},
    {"local", "--local"},
    {"draws", "--draws"},
    {"uncertainty", ""},
};

const FileKey* FindFileKey(const std::string& key) {
  for (const auto& k : kFileKeys)
    if (key == k.key) return &k;
  return nullptr;
}

// The same message at the tune file's JSON path.
[[noreturn]] void Refile(const InputError& e, const std::string& file,
                         const std::string& path) {
  throw InputError(file, path, e.message());
}

}  // namespace

std::optional<TuneOptions> ReadTuneFile(const std::string& file) {
  Json doc;
  try {
    doc = ReadJsonFile(file);
  } catch (const InputError&) {
    return std::nullopt;
  }
  if (!doc.is_object() || !doc.contains("experiment")) return std::nullopt;
  TuneOptions o;
  o.tune_file = file;
  const fs::path base = fs::path(file).parent_path();
  auto relative = [&](const std::string& p) {
    const fs::path q(p);
    return q.is_absolute() || base.empty() ? p : (base / q).string();
  };
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    const std::string& key = it.key();
    const Json& v = *it;
    const FileKey* known = FindFileKey(key);
    if (known == nullptr) {
      std::string names;
      for (const auto& k : kFileKeys)
        names += (names.empty() ? "" : ", ") + std::string(k.key);
      throw InputError(file, key, "unknown key; expected one of " + names);
    }
    if (*known->flag) o.from_file.insert(known->flag);
    auto text = [&](const Json& j, const std::string& path) {
      if (!j.is_string() || j.get<std::string>().empty())
        throw InputError(file, path,
                         "expected a non-empty string, got " + DescribeJson(j));
      return j.get<std::string>();
    };
    auto texts = [&]() {
      if (!v.is_array())
        throw InputError(
            file, key, "expected an array of strings, got " + DescribeJson(v));
      std::vector<std::string> out;
      for (size_t i = 0; i < v.size(); ++i)
        out.push_back(text(v[i], key + "." + std::to_string(i)));
      return out;
    };
    // The strings, each checked by `parse` (its error at KEY.I).
    auto checked_texts = [&](auto parse) {
      std::vector<std::string> out = texts();
      for (size_t i = 0; i < out.size(); ++i) {
        try {
          parse(out[i]);
        } catch (const InputError& e) {
          Refile(e, file, key + "." + std::to_string(i));
        }
      }
      return out;
    };
    auto integer = [&](int64_t min) {
      if (!v.is_number_integer() || v.get<int64_t>() < min)
        throw InputError(file, key,
                         "expected an integer >= " + std::to_string(min) +
                             ", got " + DescribeJson(v));
      return v.get<int64_t>();
    };
    if (key == "experiment") {
      o.experiment = relative(text(v, key));
    } else if (key == "params") {
      o.params = checked_texts([](const std::string& t) { ParseTuneParam(t); });
    } else if (key == "objective") {
      o.objective = text(v, key);
      try {
        ParseObjective(o.objective);
      } catch (const InputError& e) {
        Refile(e, file, key);
      }
    } else if (key == "aggregate") {
      o.aggregate = text(v, key);
      if (!IsTuneAggregate(o.aggregate))
        throw InputError(
            file, key,
            "expected mean, max, p90, p95, cvar90, cvar95 or success, got '" +
                o.aggregate + "'");
    } else if (key == "scenarios") {
      for (const auto& s : texts()) o.scenarios.push_back(relative(s));
    } else if (key == "algorithm") {
      o.algorithm = text(v, key);
      try {
        FindAlgorithm(o.algorithm);
      } catch (const InputError& e) {
        Refile(e, file, key);
      }
    } else if (key == "max_evals") {
      o.max_evals = static_cast<int>(std::min<int64_t>(integer(1), 1 << 30));
    } else if (key == "seed") {
      o.seed = static_cast<uint64_t>(integer(0));
    } else if (key == "set") {
      o.sets = texts();
    } else if (key == "constraints") {
      o.constraints =
          checked_texts([](const std::string& t) { ParseTuneConstraint(t); });
    } else if (key == "draws") {
      o.draws = static_cast<int>(std::min<int64_t>(integer(1), 1 << 20));
    } else if (key == "uncertainty") {
      o.uncertainty = ParseUncertainty(v, file, key);
    } else if (key == "local") {
      o.local = text(v, key);
      if (o.local != "bobyqa" && o.local != "cobyla")
        throw InputError(file, key,
                         "expected bobyqa or cobyla, got '" + o.local + "'");
    }
  }
  return o;
}

TuneOptions OverlayTuneFlags(TuneOptions f, const TuneOptions& flags,
                             const std::set<std::string>& given) {
  TuneOptions o = flags;
  o.experiment = f.experiment;
  o.tune_file = f.tune_file;
  o.from_file.clear();
  auto take = [&](const char* flag, auto member) {
    if (f.from_file.count(flag) == 0 || given.count(flag) > 0) return;
    o.*member = std::move(f.*member);
    o.from_file.insert(flag);
  };
  take("--param", &TuneOptions::params);
  take("--objective", &TuneOptions::objective);
  take("--aggregate", &TuneOptions::aggregate);
  take("--scenario", &TuneOptions::scenarios);
  take("--algorithm", &TuneOptions::algorithm);
  take("--max-evals", &TuneOptions::max_evals);
  take("--seed", &TuneOptions::seed);
  take("--set", &TuneOptions::sets);
  take("--constraint", &TuneOptions::constraints);
  take("--local", &TuneOptions::local);
  take("--draws", &TuneOptions::draws);
  if (f.uncertainty) o.uncertainty = std::move(f.uncertainty);
  return o;
}

TuneOutcome RunTune(const TuneOptions& o) {
  try {
    return Tuner(o).Run();
  } catch (const InputError& e) {
    // An option the tune file gave: its error names the file's key.
    if (o.tune_file.empty() || o.from_file.count(e.file()) == 0) throw;
    std::string key;
    for (const auto& k : kFileKeys)
      if (e.file() == k.flag) key = k.key;
    const std::vector<std::string>* list = e.file() == "--param" ? &o.params
                                           : e.file() == "--set" ? &o.sets
                                                                 : nullptr;
    if (e.file() == "--constraint") list = &o.constraints;
    if (list != nullptr) {
      for (size_t i = 0; i < list->size(); ++i)
        if (Trim((*list)[i].substr(0, (*list)[i].find('='))) == e.path() ||
            (e.file() == "--constraint" && !e.path().empty() &&
             (*list)[i].find(e.path()) != std::string::npos)) {
          key += "." + std::to_string(i);
          break;
        }
    }
    throw InputError(o.tune_file, key,
                     (e.path().empty() ? "" : e.path() + ": ") + e.message());
  }
}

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
  for (const auto& c : b["constraints"]) {
    out += "constraint " + c["expression"].get<std::string>() + ": " +
           FormatNumber(c["value"], kMessageDigits) +
           (c["met"].get<bool>() ? " met, margin " : " NOT met, margin ") +
           FormatNumber(c["margin"], kMessageDigits) + "\n";
  }
  if (!b["constraints"].empty() && !b["feasible"].get<bool>())
    out += "no evaluation met every constraint: best is the least violating\n";
  out += "-> " + (fs::path(out_dir) / "best.json").string() + "\n";
  return out;
}

}  // namespace ortholab
