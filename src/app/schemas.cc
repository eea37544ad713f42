#include "app/schemas.h"

#include <cstdio>
#include <filesystem>

#include "app/commands.h"
#include "core/error.h"
#include "core/files.h"
#include "experiment/runner.h"
#include "experiment/spec.h"
#include "papers/verdict.h"
#include "report/result.h"

namespace ortholab {
namespace {

constexpr const char* kDraft = "https://json-schema.org/draft/2020-12/schema";

Json Str() { return {{"type", "string"}}; }
Json Num() { return {{"type", "number"}}; }
Json Obj(Json properties, std::vector<std::string> required = {},
         bool closed = true) {
  Json s = {{"type", "object"}, {"properties", std::move(properties)}};
  if (!required.empty()) s["required"] = required;
  if (closed) s["additionalProperties"] = false;
  return s;
}
Json ArrayOf(Json items, bool nonempty = false) {
  Json s = {{"type", "array"}, {"items", std::move(items)}};
  if (nonempty) s["minItems"] = 1;
  return s;
}
Json Enum(const std::vector<std::string>& values) {
  return {{"type", "string"}, {"enum", values}};
}
Json Described(Json s, const std::string& doc) {
  s["description"] = doc;
  return s;
}

// The `sweep` object (sweep/sweep_spec.h ParseSweep).
Json SweepObjectSchema() {
  const Json range = {{"type", "array"},
                      {"prefixItems", {Num(), Num(), {{"type", "integer"}}}},
                      {"minItems", 3},
                      {"maxItems", 3}};
  const Json axis = {
      {"anyOf",
       {ArrayOf(Json::object(), true), Obj({{"linspace", range}}, {"linspace"}),
        Obj({{"logspace", range}}, {"logspace"}),
        Obj({{"values", ArrayOf(Json::object(), true)}}, {"values"})}}};
  const Json axes = {{"type", "object"},
                     {"additionalProperties", axis},
                     {"description", "spec path -> its values"}};
  const Json pair = {
      {"type", "array"}, {"items", Num()}, {"minItems", 2}, {"maxItems", 2}};
  const Json param = {
      {"type", "object"},
      {"properties",
       {{"uniform", pair},
        {"loguniform", pair},
        {"integer", {{"type", "boolean"}}}}},
      {"additionalProperties", false},
      {"oneOf",
       {Json{{"required", {"uniform"}}}, Json{{"required", {"loguniform"}}}}}};
  const Json random =
      Obj({{"samples", {{"type", "integer"}, {"minimum", 1}}},
           {"seed", {{"type", "integer"}, {"minimum", 0}}},
           {"params", {{"type", "object"}, {"additionalProperties", param}}}},
          {"samples", "params"});
  Json s = Obj({{"grid", axes}, {"zip", axes}, {"random", random}});
  s["minProperties"] = 1;
  return s;
}

// The `uncertainty` block (experiment/uncertainty.h ParseUncertainty).
Json UncertaintySchema() {
  const Json pair = {
      {"type", "array"}, {"items", Num()}, {"minItems", 2}, {"maxItems", 2}};
  const Json normal =
      Obj({{"mean", Num()},
           {"sd", {{"type", "number"}, {"exclusiveMinimum", 0}}},
           {"bounds", pair}},
          {"mean", "sd"});
  const Json param = {
      {"type", "object"},
      {"properties",
       {{"uniform", pair},
        {"log_uniform", pair},
        {"normal", normal},
        {"choice", ArrayOf(Json::object(), true)},
        {"relative", pair},
        {"integer", {{"type", "boolean"}}}}},
      {"additionalProperties", false},
      {"oneOf",
       {Json{{"required", {"uniform"}}}, Json{{"required", {"log_uniform"}}},
        Json{{"required", {"normal"}}}, Json{{"required", {"choice"}}},
        Json{{"required", {"relative"}}}}}};
  return Obj({{"seed", {{"type", "integer"}, {"minimum", 0}}},
              {"draws", {{"type", "integer"}, {"minimum", 1}}},
              {"parameters",
               {{"type", "object"},
                {"minProperties", 1},
                {"additionalProperties", param}}}},
             {"parameters"});
}

// A sweep file's `pivot` (sweep_runner.cc CheckPivotHint).
Json PivotSchema() {
  return Obj({{"rows", Described(Str(), "a swept path or status")},
              {"cols", Described(Str(), "a swept path or status")},
              {"metrics", ArrayOf(Str())},
              {"agg", Enum({"mean", "min", "max", "ci95"})},
              {"higher_is_better", {{"type", "boolean"}}},
              {"all", {{"type", "boolean"}}},
              {"title", Str()}},
             {"rows"});
}

Json SpecSchema() {
  Json s = ExperimentJsonSchema();
  s["$defs"]["sweep"] = SweepObjectSchema();
  s["$defs"]["uncertainty"] = UncertaintySchema();
  s["title"] = "ortholab experiment spec";
  return s;
}

Json SweepSchema() {
  Json s = Obj({{"base", Described(Str(),
                                   "the experiment spec swept, "
                                   "relative to this file")},
                {"sweep", SweepObjectSchema()},
                {"uncertainty", UncertaintySchema()},
                {"pivot", PivotSchema()}},
               {"base"});
  s["title"] = "ortholab sweep file";
  return s;
}

Json ThresholdsSchema() {
  const Json check =
      Obj({{"experiment", Str()},
           {"metric", Described(Str(), "a result key (metrics.KEY path)")},
           {"min", Num()},
           {"max", Num()},
           {"less_than",
            Obj({{"experiment", Str()}, {"metric", Str()}, {"factor", Num()}},
                {"experiment"})},
           {"status", Enum(RunStatusNames())},
           {"note", Str()}},
          {"experiment"});
  const Json claims = Obj({{"claims", Described(Str(), "a claims file")},
                           {"results", Str()},
                           {"note", Str()}},
                          {"claims"});
  Json s =
      Obj({{"checks", ArrayOf(Json{{"anyOf", {check, claims}}})}}, {"checks"});
  s["title"] = "ortholab check thresholds";
  return s;
}

Json ClaimsSchema() {
  const Json verdicts =
      Enum({kReproduced, kDiffers, kNotReproduced, kCalibrated});
  std::vector<std::string> failed;
  for (const std::string& st : RunStatusNames())
    if (st != "ok") failed.push_back(st);
  // A reason with the table, window and direction it explains
  // (docs/verdicts.md: check fails a row it does not fit).
  const Json why =
      Obj({{"text", Str()},
           {"table", Str()},
           {"window", Str()},
           {"direction", Enum({"above", "below", "equal", "no value"})}},
          {"text", "table", "window", "direction"});
  const Json ours = Obj(
      {{"protocol", Str()},
       {"experiment", Str()},
       {"metric", Str()},
       {"than", Obj({{"experiment", Str()},
                     {"metric", Str()},
                     {"factor", {{"type", "number"}, {"exclusiveMinimum", 0}}}},
                    {"experiment"})},
       {"why", why},
       {"expect", verdicts},
       {"status", Enum(failed)},
       {"calibrated", Described(Str(), "what was calibrated to the paper")},
       {"reading", Described(Str(), "the alternative set-up the row reads")},
       {"parts_metrics",
        Obj({{"overshoot_pct", Str()},
             {"steady_error_N", Str()},
             {"settling_time_s", Str()}},
            {"overshoot_pct", "steady_error_N", "settling_time_s"})}},
      {"protocol", "experiment", "metric"});
  const Json nonneg = {{"type", "number"}, {"minimum", 0}};
  const Json claim = Obj(
      {{"id", Str()},
       {"claim", Str()},
       {"unit", Str()},
       {"compare", Enum({"equal", "at_most", "at_least", "fills_band",
                         "less_than", "greater_than"})},
       {"fill",
        {{"type", "array"},
         {"items", nonneg},
         {"minItems", 2},
         {"maxItems", 2}}},
       {"parts", Obj({{"overshoot_pct", nonneg},
                      {"steady_error_N", nonneg},
                      {"settling_time_s", nonneg}},
                     {"overshoot_pct", "steady_error_N", "settling_time_s"})},
       {"part_weights",
        {{"type", "array"},
         {"items", nonneg},
         {"minItems", 3},
         {"maxItems", 3}}},
       {"paper", Num()},
       {"tolerance", Obj({{"abs", nonneg}, {"rel", nonneg}})},
       {"differs_factor",
        {{"type", "number"}, {"minimum", 1}, {"maximum", 1e6}}},
       {"paper_text", Str()},
       {"why", why},
       {"ours", ArrayOf(ours, true)}},
      {"id", "claim", "ours"});
  Json s = Obj({{"title", Str()}, {"claims", ArrayOf(claim, true)}},
               {"title", "claims"});
  s["title"] = "ortholab reproduction claims";
  return s;
}

Json Checksum() { return {{"type", "string"}, {"pattern", "^[0-9a-f]{16}$"}}; }

Json ResultSchema() {
  Json spec = SpecSchema();
  const Json defs = spec["$defs"];
  spec.erase("$defs");
  spec.erase("$schema");
  spec.erase("title");
  const Json file_hashes = {{"type", "object"},
                            {"additionalProperties", Checksum()}};
  const Json identity = Obj({{"files", file_hashes},
                             {"plugins", {{"type", "object"}}},
                             {"modules", {{"type", "object"}}},
                             {"ortholab", {{"type", "object"}}},
                             {"mujoco", Str()}},
                            {"ortholab", "mujoco"}, false);
  Json s =
      Obj({{"schema_version", {{"const", kResultSchemaVersion}}},
           {"experiment", Str()},
           {"identity", identity},
           {"spec", Described({{"type", "object"}},
                              "the resolved spec (the document as given for a "
                              "spec that was rejected)")},
           {"status", Enum(RunStatusNames())},
           {"message", Str()},
           {"metrics", {{"type", "object"}}},
           {"steps", {{"type", "integer"}, {"minimum", 0}}},
           {"sim_time_s", {{"type", "number"}, {"minimum", 0}}},
           {"versions",
            Obj({{"ortholab", Str()}, {"git_commit", Str()}, {"mujoco", Str()}},
                {"ortholab", "mujoco"}, false)},
           {"trace_csv", Obj({{"bytes", {{"type", "integer"}, {"minimum", 0}}},
                              {"fnv1a64", Checksum()}},
                             {"bytes", "fnv1a64"})},
           {"spec_fnv1a64", Checksum()},
           {"content_fnv1a64", Checksum()}},
          {"schema_version", "experiment", "spec", "status", "metrics"}, false);
  // A spec that was read is the resolved spec; a rejected one is as given.
  s["if"] = {{"properties", {{"status", {{"const", "error"}}}}}};
  s["else"] = {{"properties", {{"spec", spec["else"]}}}};
  s["$defs"] = defs;
  s["title"] = "ortholab result.json";
  return s;
}

Json SummarySchema() {
  const Json variant =
      Obj({{"index", {{"type", "integer"}, {"minimum", 0}}},
           {"id", {{"type", "string"}, {"pattern", "^[0-9a-f]{16}$"}}},
           {"params", {{"type", "object"}}},
           {"status", Enum(RunStatusNames())},
           {"message", Str()},
           {"metrics", {{"type", "object"}}}},
          {"index", "id", "params", "status", "metrics"});
  const Json head = Obj({{"schema_version", {{"type", "integer"}}},
                         {"experiment", Str()},
                         {"paths", ArrayOf(Str())},
                         {"metrics", ArrayOf(Str())},
                         {"size", {{"type", "integer"}, {"minimum", 0}}},
                         {"pivot", PivotSchema()}},
                        {"schema_version", "paths", "metrics", "size"});
  Json s =
      Obj({{"head", head},
           {"variants", ArrayOf(variant)},
           {"summary_csv",
            Obj({{"bytes", {{"type", "integer"}}}, {"fnv1a64", Checksum()}},
                {"bytes", "fnv1a64"})},
           {"content_fnv1a64", Checksum()}},
          {"head", "variants"});
  s["title"] = "ortholab sweep summary.json";
  return s;
}

}  // namespace

const std::vector<std::string>& SchemaKinds() {
  static const std::vector<std::string> kKinds = {
      "spec", "sweep", "thresholds", "claims", "result", "summary"};
  return kKinds;
}

Json JsonSchemaFor(const std::string& kind) {
  Json s = kind == "spec"         ? SpecSchema()
           : kind == "sweep"      ? SweepSchema()
           : kind == "thresholds" ? ThresholdsSchema()
           : kind == "claims"     ? ClaimsSchema()
           : kind == "result"     ? ResultSchema()
           : kind == "summary"    ? SummarySchema()
                                  : Json();
  if (s.is_null()) {
    std::string kinds;
    for (const auto& k : SchemaKinds())
      kinds += (kinds.empty() ? "" : ", ") + k;
    throw InputError("schema", "",
                     "expected one of " + kinds + ", got '" + kind + "'");
  }
  Json out = {{"$schema", kDraft}};
  for (auto it = s.begin(); it != s.end(); ++it) out[it.key()] = it.value();
  return out;
}

}  // namespace ortholab

namespace ortholab {

int CommandSchema(const SchemaOptions& o) {
  if (o.out.empty()) {
    if (o.kind.empty())
      throw InputError("schema", "", "give a KIND or --out DIR");
    std::printf("%s\n", JsonSchemaFor(o.kind).dump(2).c_str());
    return kExitOk;
  }
  std::error_code ec;
  std::filesystem::create_directories(o.out, ec);
  for (const std::string& kind : SchemaKinds()) {
    if (!o.kind.empty() && kind != o.kind) continue;
    WriteFileAtomic(
        (std::filesystem::path(o.out) / (kind + ".schema.json")).string(),
        JsonSchemaFor(kind).dump(2) + "\n");
  }
  return kExitOk;
}

}  // namespace ortholab
