#include "sweep/pareto.h"

#include <sstream>

#include "core/error.h"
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

}  // namespace ortholab
