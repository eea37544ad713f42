#include "sweep/sweep_plan_io.h"

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/input.h"
#include "experiment/spec.h"

namespace ortholab::internal {
namespace {

namespace fs = std::filesystem;

// In Distribution's order (experiment/uncertainty.h).
constexpr const char* kDistributionNames[] = {"uniform", "log_uniform",
                                              "normal",  "truncated_normal",
                                              "choice",  "relative"};

// The line an older ortholab's plan (schema 1) has after its head.
constexpr const char* kSchema1Rows = "\"variants\": [";

// The head of DIR/sweep.json: nullopt when there is no file, a discarded
// Json when it is not a plan of this schema (*old: one of schema 1).
std::optional<Json> ReadHead(const std::string& path, bool* old) {
  *old = false;
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(path, ec))) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  std::string line, second;
  const Json bad(Json::value_t::discarded);
  if (!in || !std::getline(in, line) || line.rfind("{\"head\": ", 0) != 0 ||
      line.size() > kMaxJsonBytes)
    return bad;
  if (line.back() == ',') {
    *old = std::getline(in, second) && second == kSchema1Rows;
    return bad;
  }
  if (std::getline(in, second) || line.back() != '}') return bad;
  Json head;
  try {
    head = ParseJsonText(line.substr(9, line.size() - 10), path);
  } catch (const InputError&) {
    return bad;
  }
  // An older schema's head (2: axes as full value lists) is old too.
  if (head.is_object() && head.value("schema_version", Json()).is_number() &&
      head["schema_version"] != kPlanSchema)
    *old = head["schema_version"].get<double>() < kPlanSchema;
  if (!head.is_object() ||
      head.value("schema_version", Json()) != kPlanSchema ||
      !head.contains("paths") || !head["paths"].is_array() ||
      !head.contains("size") || !head["size"].is_number_integer())
    return bad;
  return head;
}

std::string OldSchemaMessage() {
  return "a plan of an older ortholab (plan schema 1, one row per variant, "
         "or 2, its axes as value lists; this ortholab writes schema " +
         std::to_string(kPlanSchema) +
         ", the head with generated axes as their generator): run the sweep "
         "with --force to rewrite it (the "
         "complete results of its variants are reused)";
}

// An axis is written as its generator when its values are exactly the ones
// one makes: {"path", "linspace" (or "logspace"): [a, b, n]}; any other
// axis as {"path", "values"}. A list of the same values as a grid is the
// same axis, so the same plan.
std::vector<SweepAxis> AxesFromJson(const Json& list) {
  std::vector<SweepAxis> axes;
  for (const Json& a : list) {
    const bool log = a.contains("logspace");
    if (log || a.contains("linspace")) {
      const Json& g = a.at(log ? "logspace" : "linspace");
      axes.push_back({a.at("path").get<std::string>(),
                      SpacedValues(g.at(0).get<double>(), g.at(1).get<double>(),
                                   g.at(2).get<int64_t>(), log)});
    } else {
      axes.push_back({a.at("path").get<std::string>(),
                      a.at("values").get<std::vector<Json>>()});
    }
  }
  return axes;
}

// The same value of the same kind: a float is not the integer it equals
// (1.0 and 1 make other specs), a signed integer is the unsigned one (both
// dump as the same digits).
bool SameJson(const Json& x, const Json& y) {
  return x.is_number_float() == y.is_number_float() && x == y;
}

// The generator that makes exactly `values` (linspace, then logspace), or
// null.
Json GeneratorOf(const std::vector<Json>& values) {
  if (values.size() < 3 || !values.front().is_number() ||
      !values.back().is_number())
    return Json();
  const double a = values.front().get<double>();
  const double b = values.back().get<double>();
  const auto n = static_cast<int64_t>(values.size());
  for (const bool log : {false, true}) {
    std::vector<Json> made;
    try {
      made = SpacedValues(a, b, n, log);
    } catch (const std::invalid_argument&) {
      continue;
    }
    bool same = true;
    for (size_t i = 0; i < values.size() && same; ++i)
      same = SameJson(made[i], values[i]);
    if (same)
      return {{log ? "logspace" : "linspace",
               Json::array({values.front(), values.back(), n})}};
  }
  return Json();
}

Json AxesToJson(const std::vector<SweepAxis>& axes) {
  Json list = Json::array();
  for (const SweepAxis& a : axes) {
    Json axis = GeneratorOf(a.values);
    if (axis.is_null()) axis = {{"values", a.values}};
    axis["path"] = a.path;
    list.push_back(std::move(axis));
  }
  return list;
}

}  // namespace

std::string PlanPath(const std::string& dir) {
  return (fs::path(dir) / "sweep.json").string();
}
std::string ResultPath(const std::string& dir, const std::string& id) {
  return (fs::path(dir) / id / "result.json").string();
}

Json SweepAxesJson(const SweepSpec& s) {
  Json axes = {{"grid", AxesToJson(s.grid)}, {"zip", AxesToJson(s.zip)}};
  if (s.random.samples > 0) {
    Json params = Json::array();
    for (const RandomParam& p : s.random.params)
      params.push_back({{"path", p.path},
                        {"min", p.min},
                        {"max", p.max},
                        {"log", p.log},
                        {"integer", p.integer}});
    axes["random"] = {{"samples", s.random.samples},
                      {"seed", s.random.seed},
                      {"params", params}};
  }
  const UncertaintyBlock& u = s.uncertainty;
  if (!u.fields.empty()) {
    Json fields = Json::array();
    for (const UncertainField& f : u.fields)
      fields.push_back({{"path", f.path},
                        {"json_path", f.json_path},
                        {"distribution",
                         kDistributionNames[static_cast<int>(f.distribution)]},
                        {"lo", f.lo},
                        {"hi", f.hi},
                        {"mean", f.mean},
                        {"sd", f.sd},
                        {"choices", f.choices},
                        {"integer", f.integer}});
    axes["uncertainty"] = {{"seed", u.seed},
                           {"draws", u.draws},
                           {"file", u.file},
                           {"fields", fields}};
  }
  return axes;
}

SweepSpec SweepAxesFromJson(const Json& axes, const std::string& file) {
  SweepSpec s;
  try {
    s.grid = AxesFromJson(axes.at("grid"));
    s.zip = AxesFromJson(axes.at("zip"));
    if (axes.contains("random")) {
      const Json& r = axes["random"];
      s.random.samples = r.at("samples").get<int>();
      s.random.seed = r.at("seed").get<uint64_t>();
      for (const Json& p : r.at("params"))
        s.random.params.push_back(
            {p.at("path").get<std::string>(), p.at("min").get<double>(),
             p.at("max").get<double>(), p.at("log").get<bool>(),
             p.at("integer").get<bool>()});
    }
    if (axes.contains("uncertainty")) {
      const Json& u = axes["uncertainty"];
      s.uncertainty.seed = u.at("seed").get<uint64_t>();
      s.uncertainty.draws = u.at("draws").get<int>();
      s.uncertainty.file = u.at("file").get<std::string>();
      for (const Json& j : u.at("fields")) {
        UncertainField f;
        f.path = j.at("path").get<std::string>();
        f.json_path = j.at("json_path").get<std::string>();
        const std::string d = j.at("distribution").get<std::string>();
        int k = 0;
        while (k < 6 && d != kDistributionNames[k]) ++k;
        if (k == 6) throw InputError(file, "head.axes", "unknown distribution");
        f.distribution = static_cast<Distribution>(k);
        f.lo = j.at("lo").get<double>();
        f.hi = j.at("hi").get<double>();
        f.mean = j.at("mean").get<double>();
        f.sd = j.at("sd").get<double>();
        f.choices = j.at("choices").get<std::vector<Json>>();
        f.integer = j.at("integer").get<bool>();
        s.uncertainty.fields.push_back(std::move(f));
      }
    }
  } catch (const Json::exception&) {
    throw InputError(file, "head.axes", "not the axes of a sweep plan");
  }
  return s;
}

Json PlanHead(const SweepPlan& plan) {
  std::error_code ec;
  const fs::path spec_file = fs::absolute(plan.spec_file, ec);
  Json head = {{"schema_version", kPlanSchema},
               {"experiment", plan.base.value("name", "")},
               {"source", plan.file},
               {"spec_file", ec ? plan.spec_file : spec_file.string()},
               {"paths", plan.sweep.paths()},
               {"size", plan.sweep.size()},
               {"base", plan.base},
               {"document", plan.document},
               {"axes", SweepAxesJson(plan.sweep)}};
  if (!plan.pivot.is_null()) head["pivot"] = plan.pivot;
  return head;
}

std::string PlanIdentity(const Json& head) {
  Json anonymous = head;
  for (const char* where : {"source", "spec_file", "pivot"})
    anonymous.erase(where);
  Fnv1a64 identity;
  identity.Update(anonymous.dump() + "\n");
  return identity.Hex();
}

std::string VariantDocumentId(const Json& doc, const std::string& spec_file) {
  try {
    return VariantId(ExperimentToJson(ParseExperiment(doc, spec_file)));
  } catch (const InputError&) {
    return VariantId(doc);
  }
}

std::optional<std::string> ExistingPlanIdentity(const std::string& dir,
                                                Json* pivot) {
  bool old = false;
  const std::optional<Json> head = ReadHead(PlanPath(dir), &old);
  if (!head) return std::nullopt;
  if (head->is_discarded()) return "";
  if (pivot != nullptr) *pivot = head->value("pivot", Json());
  return PlanIdentity(*head);
}

[[noreturn]] void PlanClash(const std::string& dir, bool suggest_force) {
  bool old = false;
  ReadHead(PlanPath(dir), &old);
  if (old) throw InputError(PlanPath(dir), "", OldSchemaMessage());
  throw InputError(
      "--out", "",
      dir +
          " holds a different sweep (its sweep.json is another plan than this "
          "one): use another --out" +
          std::string(suggest_force
                          ? ", or --force to replace that plan and its summary"
                          : ""));
}

PlanReader::PlanReader(const std::string& dir) : path_(PlanPath(dir)) {
  bool old = false;
  std::optional<Json> head = ReadHead(path_, &old);
  if (old) Bad(OldSchemaMessage());
  if (!head) ReadTextFile(path_);  // names the missing file
  if (!head || head->is_discarded())
    Bad("not a complete sweep plan written by ortholab sweep");
  head_ = std::move(*head);
  size_ = head_["size"].get<int64_t>();
}

bool PlanReader::Next(PlanRow* row) {
  if (next_ >= size_) return false;
  if (!plan_) {
    SweepPlan p;
    try {
      p.file = head_.at("source").get<std::string>();
      p.spec_file = head_.at("spec_file").get<std::string>();
      p.base = head_.at("base");
      p.document = head_.at("document");
      p.sweep = SweepAxesFromJson(head_.at("axes"), path_);
    } catch (const Json::exception&) {
      Bad("not a complete sweep plan written by ortholab sweep");
    }
    if (p.sweep.size() != size_ || Json(p.sweep.paths()) != head_["paths"])
      Bad("its axes do not make its size and paths");
    plan_ = std::move(p);
  }
  row->index = next_++;
  const Json doc = VariantDocument(*plan_, row->index);
  row->id = VariantDocumentId(doc, plan_->spec_file);
  row->values = VariantValues(plan_->sweep, row->index, plan_->base);
  return true;
}

void PlanReader::Bad(const std::string& why) const {
  throw InputError(path_, "", why);
}

}  // namespace ortholab::internal
