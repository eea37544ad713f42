#include "sweep/pareto.h"

#include <cstdio>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "core/error.h"
#include "core/files.h"
#include "core/text.h"

namespace ortholab {
namespace {

// A CSV cell: quoted when it holds a separator, a quote or a line break.
std::string Cell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string Number(double v) { return FormatNumber(v, kShortestDigits); }

}  // namespace

std::vector<std::string> ParsePareto(const std::string& text) {
  std::vector<std::string> parts;
  int depth = 0;
  size_t start = 0;
  for (size_t i = 0; i <= text.size(); ++i) {
    const char c = i < text.size() ? text[i] : ',';
    if (c == '(') ++depth;
    if (c == ')') --depth;
    if (c == ',' && depth == 0) {
      parts.emplace_back(Trim(text.substr(start, i - start)));
      start = i + 1;
    }
  }
  if (parts.size() != 2 || parts[0].empty() || parts[1].empty())
    throw InputError("--pareto", text,
                     "expected two objectives OBJ1,OBJ2 (e.g. "
                     "rms_error,windows.all.peak_torque_rate)");
  if (parts[0] == parts[1])
    throw InputError("--pareto", text, "expected two different objectives");
  return parts;
}

std::vector<double> EpsilonLevels(double lo, double hi, int points) {
  std::vector<double> levels;
  if (!(hi > lo)) return levels;
  for (int k = 1; k <= points; ++k)
    levels.push_back(hi - (hi - lo) * k / (points + 1));
  return levels;
}

void MarkDominated(std::vector<ParetoPoint>& points) {
  for (auto& p : points) {
    p.dominated = false;
    for (const auto& q : points) {
      if (&q == &p || !q.meets_constraints) continue;
      if (q.obj1 <= p.obj1 && q.obj2 <= p.obj2 &&
          (q.obj1 < p.obj1 || q.obj2 < p.obj2)) {
        p.dominated = true;
        break;
      }
    }
  }
}

Json ParetoJson(const std::vector<std::string>& objectives,
                const std::vector<ParetoPoint>& points) {
  Json list = Json::array();
  for (const auto& p : points) {
    Json params = Json::object();
    for (const auto& [path, v] : p.params) params[path] = v;
    list.push_back({{"tune", p.tune},
                    {"params", params},
                    {"objectives", {p.obj1, p.obj2}},
                    {"epsilon", p.epsilon ? Json(*p.epsilon) : Json(nullptr)},
                    {"feasible", p.feasible},
                    {"dominated", p.dominated},
                    {"metrics", p.metrics}});
  }
  return {{"objectives", objectives}, {"points", list}};
}

std::string ParetoCsv(const std::vector<std::string>& objectives,
                      const std::vector<ParetoPoint>& points) {
  std::vector<std::string> paths;
  if (!points.empty())
    for (const auto& kv : points.front().params) paths.push_back(kv.first);
  std::ostringstream csv;
  csv << "tune," << Cell(objectives.at(0)) << "," << Cell(objectives.at(1))
      << ",epsilon";
  for (const auto& path : paths) csv << "," << Cell(path);
  csv << ",feasible,dominated\n";
  for (const auto& p : points) {
    csv << Cell(p.tune) << "," << Number(p.obj1) << "," << Number(p.obj2) << ","
        << (p.epsilon ? Number(*p.epsilon) : "");
    for (const auto& path : paths) {
      auto it = p.params.find(path);
      csv << "," << (it == p.params.end() ? "" : Number(it->second));
    }
    csv << "," << (p.feasible ? "true" : "false") << ","
        << (p.dominated ? "true" : "false") << "\n";
  }
  return csv.str();
}

namespace {

namespace fs = std::filesystem;

// An inert bound: far above any metric, so best.json reports the
// expression's value at the best point without constraining it.
constexpr double kNoBound = 1e300;

// DIR/<name>/runs -> ../runs: the tunes share one run cache.
void LinkRuns(const fs::path& dir, const std::string& name) {
  std::error_code ec;
  fs::create_directories(dir / "runs", ec);
  if (!ec) fs::create_directories(dir / name, ec);
  if (ec)
    throw std::runtime_error("cannot create " + (dir / name).string() + ": " +
                             ec.message());
  const fs::path link = dir / name / "runs";
  if (fs::is_symlink(fs::symlink_status(link, ec))) return;
  fs::create_directory_symlink(fs::path("..") / "runs", link, ec);
  if (ec)
    throw std::runtime_error("cannot link " + link.string() + " to " +
                             (dir / "runs").string() + ": " + ec.message());
}

// The entry of best.json's constraints whose expression is `expression`.
const Json& ConstraintEntry(const Json& best, const std::string& expression) {
  for (const Json& c : best.at("constraints"))
    if (c.at("expression") == expression) return c;
  Fatal("pareto: best.json has no constraint '" + expression + "'");
}

}  // namespace

ParetoOutcome RunPareto(const ParetoOptions& o) {
  const std::vector<std::string> objs = ParsePareto(o.pareto);
  if (o.points < 1)
    throw InputError("--points", std::to_string(o.points),
                     "expected at least 1 epsilon level");
  if (o.tune.aggregate == "success")
    throw InputError("--aggregate", o.tune.aggregate,
                     "--pareto needs an aggregate of the objectives' values: "
                     "mean, max, p90, p95, cvar90 or cvar95");
  const fs::path dir(o.tune.out_dir);
  // Both objectives measured as the tune's objective is.
  const std::string agg = o.tune.aggregate;
  const std::string e1 = agg + "(" + objs[0] + ")";
  const std::string e2 = agg + "(" + objs[1] + ")";
  const size_t n_user = o.tune.constraints.size();
  ParetoOutcome out;
  auto tune = [&](const std::string& name, const std::string& objective,
                  std::optional<double> eps,
                  const std::map<std::string, double>& start) {
    TuneOptions t = o.tune;
    t.objective = objective;
    t.out_dir = (dir / name).string();
    t.constraints.push_back(e1 +
                            " <= " + FormatNumber(kNoBound, kShortestDigits));
    t.constraints.push_back(
        e2 + " <= " + FormatNumber(eps ? *eps : kNoBound, kShortestDigits));
    t.start = start;
    LinkRuns(dir, name);
    if (o.tune.progress)
      std::fprintf(stderr, "pareto: tune %s\n", name.c_str());
    const TuneOutcome r = RunTune(t);
    ++out.tunes;
    out.evaluations += r.evaluations;
    out.runs_executed += r.runs_executed;
    out.runs_reused += r.runs_reused;
    ParetoPoint p;
    p.tune = name;
    p.params = r.best_params;
    p.obj1 = ConstraintEntry(r.best, t.constraints[n_user]).at("value");
    p.obj2 = ConstraintEntry(r.best, t.constraints[n_user + 1]).at("value");
    p.epsilon = eps;
    for (size_t i = 0; i < n_user; ++i)
      p.meets_constraints =
          p.meets_constraints && r.best["constraints"][i]["met"].get<bool>();
    p.feasible = r.feasible;
    p.metrics = r.best_metrics;
    return p;
  };
  const ParetoPoint loose =
      tune("min_obj1", objs[0], std::nullopt, o.tune.start);
  const ParetoPoint tight =
      tune("min_obj2", objs[1], std::nullopt, loose.params);
  std::vector<ParetoPoint> points = {loose};
  std::map<std::string, double> start = loose.params;
  const std::vector<double> levels =
      EpsilonLevels(tight.obj2, loose.obj2, o.points);
  for (size_t k = 0; k < levels.size(); ++k) {
    points.push_back(
        tune("level_" + std::to_string(k + 1), objs[0], levels[k], start));
    start = points.back().params;
  }
  points.push_back(tight);
  MarkDominated(points);
  out.pareto = ParetoJson(objs, points);
  WriteFileAtomic((dir / "pareto.json").string(), DumpJson(out.pareto));
  WriteFileAtomic((dir / "pareto.csv").string(), ParetoCsv(objs, points));
  out.points = std::move(points);
  return out;
}

std::string ParetoSummary(const ParetoOutcome& outcome,
                          const std::string& out_dir) {
  const Json& objs = outcome.pareto["objectives"];
  std::string out = "pareto: " + std::to_string(outcome.tunes) + " tunes, " +
                    std::to_string(outcome.evaluations) + " evaluations (" +
                    std::to_string(outcome.runs_executed) +
                    " runs simulated, " + std::to_string(outcome.runs_reused) +
                    " reused)\n";
  for (const ParetoPoint& p : outcome.points) {
    out += "  " + p.tune + ": " + objs[0].get<std::string>() + " " +
           FormatNumber(p.obj1, kMessageDigits) + ", " +
           objs[1].get<std::string>() + " " +
           FormatNumber(p.obj2, kMessageDigits);
    if (p.epsilon)
      out += " (bound " + FormatNumber(*p.epsilon, kMessageDigits) + ")";
    if (!p.feasible) out += " infeasible";
    if (p.dominated) out += " dominated";
    out += "\n";
  }
  out += "-> " + (fs::path(out_dir) / "pareto.json").string() + "\n";
  return out;
}

}  // namespace ortholab
