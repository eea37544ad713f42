#include "sweep/fit.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <memory>
#include <nlopt.hpp>
#include <optional>
#include <set>

#include "core/error.h"
#include "core/files.h"
#include "core/json_path.h"
#include "core/text.h"
#include "experiment/spec.h"
#include "experiment/spec_fields.h"
#include "report/result.h"
#include "report/results_dir.h"
#include "sweep/pool_setup.h"
#include "sweep/tune.h"
#include "sweep/worker_pool.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

constexpr int kFitSchema = 1;

struct FitAlgorithm {
  const char* name;
  nlopt::algorithm id;
};
// The local derivative-free methods of tune (docs/tune.md): a fit starts
// from a plausible set-up and polishes it.
constexpr FitAlgorithm kFitAlgorithms[] = {
    {"bobyqa", nlopt::LN_BOBYQA},
    {"neldermead", nlopt::LN_NELDERMEAD},
    {"sbplx", nlopt::LN_SBPLX},
    {"cobyla", nlopt::LN_COBYLA},
};

// One experiment the claims name, with the params it has.
struct FitExperiment {
  std::string name, file;
  Json document;
  std::vector<int> param;  // index into params_ of each param it has
  std::vector<bool> integer;
};

// A discrete field (`--param PATH=V1,V2,...`): every value is tried, each
// with its own continuous fit (a unit reading: xi1 = 50 or 5e7).
struct ChoiceParam {
  std::string path;
  std::vector<double> values;
};

// "PATH=V1,V2[,...]": at least two distinct finite numbers.
ChoiceParam ParseChoiceParam(const std::string& text) {
  const size_t eq = text.find('=');
  ChoiceParam c;
  c.path = text.substr(0, eq);
  const std::string list = text.substr(eq + 1);
  size_t from = 0;
  while (from <= list.size()) {
    const size_t comma = std::min(list.find(',', from), list.size());
    const std::string item = list.substr(from, comma - from);
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(v))
      throw InputError("--param", c.path,
                       "expected PATH=V1,V2,... (numbers), got '" + item + "'");
    if (std::find(c.values.begin(), c.values.end(), v) != c.values.end())
      throw InputError("--param", c.path,
                       "the value " + item + " is listed twice");
    c.values.push_back(v);
    from = comma + 1;
  }
  if (c.values.size() < 2)
    throw InputError("--param", c.path,
                     "expected at least two values for a discrete field");
  return c;
}

// A --param of the discrete form: a value list, no range.
bool IsChoiceText(const std::string& text) {
  const size_t eq = text.find('=');
  return eq != std::string::npos && text.find(',', eq) != std::string::npos &&
         text.find(':', eq) == std::string::npos;
}

struct TargetValue {
  double residual = kFitPenalty;
  Json ours;           // our value, null when there is none
  std::string status;  // the run's status, or "null_metric"
};

struct FitEval {
  std::vector<double> values;
  double objective = 0.0;
  std::vector<TargetValue> targets;
  std::map<std::string, std::string> runs;  // experiment -> run id
};

// One combination of the discrete fields' values and its own fit.
struct FitBranch {
  std::vector<double> choice;  // a value per ChoiceParam
  size_t best = 0;             // its best evaluation (index into history_)
  std::string nlopt_result;
};

class Fitter {
 public:
  explicit Fitter(const FitOptions& o) : o_(o) {}
  FitOutcome Run();

 private:
  void Validate();
  double Evaluate(const std::vector<double>& values);
  // The continuous fit from the start, the discrete fields at `choice`.
  FitBranch RunBranch(const std::vector<double>& choice);
  const std::string& PathOf(size_t i) const {
    return i < params_.size() ? params_[i].path
                              : choices_[i - params_.size()].path;
  }
  size_t ParamCount() const { return params_.size() + choices_.size(); }
  double ToValue(size_t i, double x) const;
  double ToInternal(size_t i, double v) const {
    return params_[i].log ? std::log(v) : v;
  }
  Json ParamsJson(const std::vector<double>& values) const;
  Json TargetJson(size_t t, const TargetValue& v) const;
  void Write(const std::vector<FitBranch>& branches);

  const FitOptions& o_;
  std::vector<TuneParam> params_;
  std::vector<ChoiceParam> choices_;
  std::vector<FitExperiment> experiments_;
  nlopt::algorithm algorithm_ = nlopt::LN_BOBYQA;
  std::vector<double> start_values_, start_internal_;
  ModelCache models_;
  std::unique_ptr<RunCache> cache_;
  std::vector<FitEval> history_;
  std::vector<double> best_residual_;  // per target, over every evaluation
  size_t best_ = 0;
  FitOutcome outcome_;
};

void Fitter::Validate() {
  std::vector<std::string> ranges;
  std::set<std::string> seen;
  for (const auto& text : o_.params) {
    if (!IsChoiceText(text)) {
      ranges.push_back(text);
      continue;
    }
    choices_.push_back(ParseChoiceParam(text));
    if (!seen.insert(choices_.back().path).second)
      throw InputError("--param", choices_.back().path, "given twice");
  }
  if (!ranges.empty() || choices_.empty()) params_ = ParseTuneParams(ranges);
  for (const auto& p : params_)
    if (!seen.insert(p.path).second)
      throw InputError("--param", p.path, "given twice");
  bool found = false;
  for (const auto& a : kFitAlgorithms) {
    if (o_.algorithm == a.name) {
      algorithm_ = a.id;
      found = true;
    }
  }
  if (!found)
    throw InputError("--algorithm", o_.algorithm,
                     "expected bobyqa, neldermead, sbplx or cobyla");
  if (o_.loss != "sum" && o_.loss != "squares")
    throw InputError("--loss", o_.loss, "expected squares or sum");
  if (o_.jobs < 1)
    throw InputError("--jobs", std::to_string(o_.jobs), "expected >= 1");
  if (o_.max_evals < 1)
    throw InputError("--max-evals", std::to_string(o_.max_evals),
                     "expected at least 1 (the start point)");
  bool fitted = false;
  for (const auto& t : o_.targets) fitted = fitted || !t.holdout;
  if (!fitted)
    throw InputError("--holdout", "",
                     "every claim is held out: nothing left to fit");

  // The experiments in name order (std::map), each loaded once.
  std::vector<std::optional<double>> start(ParamCount());
  for (const auto& [name, file] : o_.experiments) {
    FitExperiment e;
    e.name = name;
    e.file = file;
    const ExperimentSpec spec = LoadExperiment(file, o_.sets);
    const Json resolved = ExperimentFieldsJson(spec);
    e.document = spec.document;
    for (size_t i = 0; i < ParamCount(); ++i) {
      const Json* v = nullptr;
      try {
        v = &GetAtPath(resolved, PathOf(i), "--param");
      } catch (const InputError&) {
        continue;  // this experiment runs with the field as it is
      }
      if (!v->is_number())
        throw InputError("--param", PathOf(i),
                         "expected a numeric field, got " + DescribeJson(*v) +
                             " in " + file);
      e.param.push_back(static_cast<int>(i));
      e.integer.push_back(v->is_number_integer());
      if (!start[i]) start[i] = v->get<double>();
    }
    experiments_.push_back(std::move(e));
  }
  for (size_t i = 0; i < ParamCount(); ++i) {
    if (!start[i]) {
      std::string names;
      for (const auto& e : experiments_)
        names += (names.empty() ? "" : ", ") + e.name;
      throw InputError("--param", PathOf(i),
                       "no experiment the claims name has this field "
                       "(experiments: " +
                           names + ")");
    }
    if (i >= params_.size()) continue;  // a discrete field: every value
    auto it = o_.start.find(params_[i].path);
    double v = it != o_.start.end() ? it->second : *start[i];
    v = std::clamp(v, params_[i].lo, params_[i].hi);
    start_values_.push_back(v);
    start_internal_.push_back(ToInternal(i, v));
  }
}

double Fitter::ToValue(size_t i, double x) const {
  // The exact start value when the optimiser returns to it (cached run).
  if (x == start_internal_[i]) return start_values_[i];
  const double v = params_[i].log ? std::exp(x) : x;
  return std::clamp(v, params_[i].lo, params_[i].hi);
}

double Fitter::Evaluate(const std::vector<double>& values) {
  FitEval ev;
  ev.values = values;
  std::vector<CacheCase> cases;
  for (const FitExperiment& e : experiments_) {
    CacheCase c{e.document, e.file,
                "fit: eval " + std::to_string(history_.size()) + " " + e.name};
    for (size_t k = 0; k < e.param.size(); ++k) {
      const double v = values[e.param[k]];
      SetSpecAtPath(
          c.doc, PathOf(e.param[k]),
          e.integer[k] ? Json(static_cast<int64_t>(std::llround(v))) : Json(v),
          "--param");
      c.what +=
          ", " + PathOf(e.param[k]) + "=" + FormatNumber(v, kShortestDigits);
    }
    cases.push_back(std::move(c));
  }
  // The experiments of one evaluation run in parallel (--jobs).
  const std::vector<CachedRun> runs = cache_->Evaluate(cases);
  std::map<std::string, Json> results;
  for (size_t k = 0; k < experiments_.size(); ++k) {
    ev.runs[experiments_[k].name] = runs[k].id;
    results[experiments_[k].name] = runs[k].result;
  }
  for (size_t t = 0; t < o_.targets.size(); ++t) {
    const FitTarget& target = o_.targets[t];
    const Json& result = results.at(target.experiment);
    TargetValue tv;
    tv.status = result.value("status", "error");
    if (tv.status == "ok") {
      const Json* v = FindResultValue(result, target.metric);
      if (v != nullptr && v->is_number() && std::isfinite(v->get<double>())) {
        tv.ours = *v;
        tv.residual = std::min(kFitPenalty, target.residual(v->get<double>()));
      } else {
        tv.status = "null_metric";
      }
    }
    if (!target.holdout)
      ev.objective +=
          o_.loss == "squares" ? tv.residual * tv.residual : tv.residual;
    best_residual_[t] = std::min(best_residual_[t], tv.residual);
    ev.targets.push_back(tv);
  }
  history_.push_back(ev);
  // Strictly better only: ties keep the earliest evaluation.
  if (ev.objective < history_[best_].objective) best_ = history_.size() - 1;
  if (o_.progress)
    std::fprintf(stderr, "fit: eval %zu/%d objective %.6g (best %.6g)\n",
                 history_.size() - 1, o_.max_evals, ev.objective,
                 history_[best_].objective);
  return ev.objective;
}

Json Fitter::ParamsJson(const std::vector<double>& values) const {
  Json p = Json::object();
  for (size_t i = 0; i < ParamCount(); ++i) p[PathOf(i)] = values[i];
  return p;
}

Json Fitter::TargetJson(size_t t, const TargetValue& v) const {
  const FitTarget& target = o_.targets[t];
  return {{"id", target.id},
          {"protocol", target.protocol},
          {"experiment", target.experiment},
          {"metric", target.metric},
          {"compare", target.compare},
          {"paper", target.paper},
          {"tolerance", target.tolerance},
          {"ours", v.ours},
          {"status", v.status},
          {"residual", v.residual},
          {"within", v.residual <= 1.0},
          {"best_residual", best_residual_[t]}};
}

void Fitter::Write(const std::vector<FitBranch>& branches) {
  const fs::path dir(o_.out_dir);
  Json bounds = Json::array();
  for (size_t i = 0; i < ParamCount(); ++i) {
    Json has = Json::array(), lacks = Json::array();
    for (const auto& e : experiments_) {
      const bool in = std::find(e.param.begin(), e.param.end(),
                                static_cast<int>(i)) != e.param.end();
      (in ? has : lacks).push_back(e.name);
    }
    if (i >= params_.size()) {
      const ChoiceParam& c = choices_[i - params_.size()];
      bounds.push_back(
          {{"path", c.path},
           {"values", c.values},
           {"lo", *std::min_element(c.values.begin(), c.values.end())},
           {"hi", *std::max_element(c.values.begin(), c.values.end())},
           {"log", false},
           {"experiments", has},
           {"unchanged_in", lacks}});
      continue;
    }
    bounds.push_back({{"path", params_[i].path},
                      {"lo", params_[i].lo},
                      {"hi", params_[i].hi},
                      {"log", params_[i].log},
                      {"experiments", has},
                      {"unchanged_in", lacks}});
  }
  // The branch holding the best evaluation gives the result's nlopt_result.
  std::string nlopt_result = branches.front().nlopt_result;
  Json choice_rows = Json::array();
  for (const FitBranch& b : branches) {
    if (b.best == best_) nlopt_result = b.nlopt_result;
    Json values = Json::object();
    for (size_t c = 0; c < choices_.size(); ++c)
      values[choices_[c].path] = b.choice[c];
    choice_rows.push_back({{"choice", values},
                           {"objective", history_[b.best].objective},
                           {"best_eval", b.best},
                           {"params", ParamsJson(history_[b.best].values)},
                           {"nlopt_result", b.nlopt_result}});
  }
  Json rows = Json::array();
  for (size_t k = 0; k < history_.size(); ++k) {
    Json residuals = Json::array();
    for (const auto& tv : history_[k].targets) residuals.push_back(tv.residual);
    rows.push_back({{"eval", k},
                    {"params", ParamsJson(history_[k].values)},
                    {"objective", history_[k].objective},
                    {"residuals", residuals},
                    {"runs", history_[k].runs}});
  }
  Json targets = Json::array();
  for (const auto& t : o_.targets)
    targets.push_back(
        {{"id", t.id}, {"protocol", t.protocol}, {"holdout", t.holdout}});
  WriteFileAtomic((dir / "history.json").string(),
                  DumpJson({{"schema_version", kFitSchema},
                            {"targets", targets},
                            {"evaluations", rows}}));

  const FitEval& best = history_[best_];
  Json fitted = Json::array(), held = Json::array(),
       unreachable = Json::array();
  for (size_t t = 0; t < o_.targets.size(); ++t) {
    (o_.targets[t].holdout ? held : fitted)
        .push_back(TargetJson(t, best.targets[t]));
    if (best_residual_[t] > 1.0)
      unreachable.push_back({{"id", o_.targets[t].id},
                             {"protocol", o_.targets[t].protocol},
                             {"holdout", o_.targets[t].holdout},
                             {"best_residual", best_residual_[t]}});
  }
  Json skipped = Json::array();
  for (const auto& [id, why] : o_.skipped)
    skipped.push_back({{"id", id}, {"why", why}});
  Json doc = {{"schema_version", kFitSchema},
              {"claims_file", o_.claims_file},
              {"params", ParamsJson(best.values)},
              {"objective", best.objective},
              {"loss", o_.loss},
              {"best_eval", best_},
              {"runs", best.runs},
              {"start",
               {{"params", ParamsJson(history_.front().values)},
                {"objective", history_.front().objective}}},
              {"fitted", fitted},
              {"holdout", held},
              {"unreachable", unreachable},
              {"skipped", skipped},
              {"evaluations", history_.size()},
              {"max_evals", o_.max_evals},
              {"algorithm", o_.algorithm},
              {"nlopt_result", nlopt_result},
              {"seed", o_.seed},
              {"penalty", kFitPenalty},
              {"param_bounds", bounds}};
  // Each combination of the discrete fields with its own best (only when
  // there are discrete fields).
  if (!choices_.empty()) doc["choices"] = choice_rows;
  WriteFileAtomic((dir / "fit.json").string(), DumpJson(doc));
  outcome_.fit = doc;
}

double NloptObjective(const std::vector<double>& x, std::vector<double>&,
                      void* data) {
  return (*static_cast<std::function<double(const std::vector<double>&)>*>(
      data))(x);
}

FitBranch Fitter::RunBranch(const std::vector<double>& choice) {
  FitBranch branch;
  branch.choice = choice;
  const size_t first = history_.size();
  std::vector<double> start = start_values_;
  start.insert(start.end(), choice.begin(), choice.end());
  Evaluate(start);
  branch.nlopt_result = "maxeval_reached";
  const size_t n = params_.size();
  if (o_.max_evals > 1 && n > 0) {
    nlopt::opt opt(algorithm_, static_cast<unsigned>(n));
    std::vector<double> lo(n), hi(n), step(n);
    for (size_t i = 0; i < n; ++i) {
      lo[i] = ToInternal(i, params_[i].lo);
      hi[i] = ToInternal(i, params_[i].hi);
      step[i] = 0.1 * (hi[i] - lo[i]);
    }
    opt.set_lower_bounds(lo);
    opt.set_upper_bounds(hi);
    opt.set_initial_step(step);
    opt.set_maxeval(o_.max_evals - 1);
    opt.set_xtol_rel(1e-8);
    std::exception_ptr error;
    std::function<double(const std::vector<double>&)> f =
        [&](const std::vector<double>& x) {
          if (error) return kFitPenalty;
          try {
            std::vector<double> v(n);
            for (size_t i = 0; i < n; ++i) v[i] = ToValue(i, x[i]);
            v.insert(v.end(), choice.begin(), choice.end());
            return Evaluate(v);
          } catch (...) {
            error = std::current_exception();
            opt.force_stop();
            return kFitPenalty;
          }
        };
    opt.set_min_objective(NloptObjective, &f);
    nlopt::srand(static_cast<unsigned long>(o_.seed));
    std::vector<double> x = start_internal_;
    double fx = 0.0;
    try {
      const nlopt::result r = opt.optimize(x, fx);
      branch.nlopt_result = r == nlopt::MAXEVAL_REACHED   ? "maxeval_reached"
                            : r == nlopt::XTOL_REACHED    ? "xtol_reached"
                            : r == nlopt::FTOL_REACHED    ? "ftol_reached"
                            : r == nlopt::STOPVAL_REACHED ? "stopval_reached"
                                                          : "success";
    } catch (const nlopt::roundoff_limited&) {
      branch.nlopt_result = "roundoff_limited";
    } catch (const nlopt::forced_stop&) {
      if (!error) branch.nlopt_result = "forced_stop";
    }
    if (error) std::rethrow_exception(error);
  }
  // Strictly better only: ties keep the branch's earliest evaluation.
  branch.best = first;
  for (size_t k = first; k < history_.size(); ++k)
    if (history_[k].objective < history_[branch.best].objective)
      branch.best = k;
  return branch;
}

FitOutcome Fitter::Run() {
  Validate();
  const RunCacheOptions co{o_.out_dir, o_.jobs, o_.isolation,
                           o_.layout_folders};
  cache_ = std::make_unique<RunCache>(co, experiments_.size(), &models_);
  best_residual_.assign(o_.targets.size(), kFitPenalty);
  // Every combination of the discrete fields' values, the first field's
  // values outermost, each with its own fit (--max-evals each).
  std::vector<FitBranch> branches;
  std::vector<size_t> index(choices_.size(), 0);
  while (true) {
    std::vector<double> choice;
    for (size_t c = 0; c < choices_.size(); ++c)
      choice.push_back(choices_[c].values[index[c]]);
    branches.push_back(RunBranch(choice));
    size_t c = choices_.size();
    while (c > 0 && ++index[c - 1] == choices_[c - 1].values.size())
      index[--c] = 0;
    if (c == 0) break;
  }
  outcome_.evaluations = static_cast<int>(history_.size());
  outcome_.runs_executed = static_cast<int>(cache_->executed());
  outcome_.runs_reused = static_cast<int>(cache_->reused());
  Write(branches);
  return outcome_;
}

std::string ResidualLines(const Json& rows) {
  std::string out;
  for (const auto& r : rows) {
    out += "  " + r["id"].get<std::string>() + " (" +
           r["experiment"].get<std::string>() + " " +
           r["metric"].get<std::string>() + "): ours " +
           (r["ours"].is_null() ? r["status"].get<std::string>()
                                : FormatNumber(r["ours"], kMessageDigits)) +
           ", paper " + FormatNumber(r["paper"], kMessageDigits) + " +- " +
           FormatNumber(r["tolerance"], kMessageDigits) + ": residual " +
           FormatNumber(r["residual"], kMessageDigits) + "\n";
  }
  return out;
}

}  // namespace

FitOutcome RunFit(const FitOptions& o) { return Fitter(o).Run(); }

std::string FitSummary(const FitOutcome& outcome, const std::string& out_dir) {
  const Json& f = outcome.fit;
  std::string out =
      "fit: " + std::to_string(outcome.evaluations) + " evaluations (" +
      std::to_string(outcome.runs_executed) + " runs simulated, " +
      std::to_string(outcome.runs_reused) + " reused), " +
      f["loss"].get<std::string>() + " of residuals " +
      FormatNumber(f["start"]["objective"], kMessageDigits) + " -> " +
      FormatNumber(f["objective"], kMessageDigits) + "\nbest set-up:";
  for (auto it = f["params"].begin(); it != f["params"].end(); ++it)
    out += "  " + it.key() + "=" + FormatNumber(*it, kMessageDigits);
  out += "\nfitted claims (residual in tolerance units):\n" +
         ResidualLines(f["fitted"]);
  if (!f["holdout"].empty())
    out += "held-out claims (not fitted):\n" + ResidualLines(f["holdout"]);
  if (f["unreachable"].empty()) {
    out += "every claim was within tolerance at some evaluated point\n";
  } else {
    out += "no evaluated point brought within tolerance:\n";
    for (const auto& u : f["unreachable"])
      out += "  " + u["id"].get<std::string>() + " (" +
             u["protocol"].get<std::string>() + "): best residual " +
             FormatNumber(u["best_residual"], kMessageDigits) + "\n";
  }
  out += "-> " + (fs::path(out_dir) / "fit.json").string() + "\n";
  return out;
}

}  // namespace ortholab
