#include "report/check.h"

#include <cstdio>
#include <filesystem>

#include "core/error.h"
#include "core/input.h"
#include "core/paths.h"
#include "core/text.h"
#include "report/result.h"
#include "report/table.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

struct LessThan {
  std::string experiment;
  std::string metric;
  double factor = 1.0;
};

struct Check {
  // {"claims": FILE}: every verdict of a claims file (relative to the
  // thresholds file) must be the one its row expects.
  std::string claims_file;
  // The claims' runs are looked up among the results under this sub-folder
  // ("paper_a"), so sweeps elsewhere in the results cannot make a name
  // ambiguous; "" = all results.
  std::string claims_results;
  std::string experiment;
  std::string metric;  // empty: none given
  std::optional<double> min, max;
  std::optional<LessThan> less_than;
  std::optional<std::string> status;
  std::string note;
};

Check ParseCheck(const Json& value, const std::string& file,
                 const std::string& path) {
  JsonReader r(value, file, path);
  Check c;
  if (r.Has("claims")) {
    const std::string claims = r.RequiredString("claims");
    c.claims_results = r.String("results", "");
    c.note = r.String("note", "");
    r.Finish();
    fs::path p(claims);
    if (p.is_relative()) p = fs::path(DirName(file)) / p;
    c.claims_file = p.lexically_normal().string();
    std::error_code ec;
    if (!fs::is_regular_file(c.claims_file, ec) ||
        fs::path(c.claims_file).filename() != "claims.json") {
      throw InputError(file, r.PathOf("claims"),
                       "no claims file " + QuoteForMessage(claims) +
                           " (looked for " + c.claims_file + ")");
    }
    return c;
  }
  c.experiment = r.RequiredString("experiment");
  c.metric = r.String("metric", "");
  if (r.Has("metric")) ValidateResultKey(c.metric, file, r.PathOf("metric"));
  c.min = r.OptionalNumber("min");
  c.max = r.OptionalNumber("max");
  if (const Json* lt = r.Optional("less_than")) {
    JsonReader l(*lt, file, r.PathOf("less_than"));
    LessThan less;
    less.experiment = l.RequiredString("experiment");
    less.metric = l.String("metric", c.metric);
    if (l.Has("metric") || !less.metric.empty()) {
      ValidateResultKey(less.metric, file, l.PathOf("metric"));
    }
    less.factor = l.Number("factor", 1.0);
    l.Finish();
    c.less_than = less;
  }
  if (r.Optional("status")) c.status = r.Choice("status", "", RunStatusNames());
  c.note = r.String("note", "");
  r.Finish();

  bool numeric = c.min || c.max || c.less_than;
  if (!numeric && !c.status) {
    throw InputError(file, path,
                     "a check needs at least one condition: min, max, "
                     "less_than or status");
  }
  if (numeric && c.metric.empty()) {
    throw InputError(file, r.PathOf("metric"),
                     "missing required field (min, max and less_than compare "
                     "a metric)");
  }
  if (c.min && c.max && *c.min > *c.max) {
    throw InputError(file, r.PathOf("min"),
                     "min " + FormatNumber(*c.min, kMessageDigits) +
                         " is greater than max " +
                         FormatNumber(*c.max, kMessageDigits) +
                         ", so the check can never pass");
  }
  return c;
}

std::vector<Check> ParseThresholds(const Json& doc, const std::string& file) {
  JsonReader top(doc, file, "");
  const Json& checks = top.Required("checks");
  top.Finish();
  if (!checks.is_array()) {
    throw InputError(
        file, "checks",
        "expected an array of checks, got " + DescribeJson(checks));
  }
  if (checks.empty()) {
    throw InputError(file, "checks", "expected at least one check");
  }
  std::vector<Check> out;
  for (size_t i = 0; i < checks.size(); ++i) {
    out.push_back(ParseCheck(checks[i], file, "checks." + std::to_string(i)));
  }
  return out;
}

std::string StatusOf(const ResultRecord& r) {
  auto it = r.result.find("status");
  return it != r.result.end() && it->is_string() ? it->get<std::string>() : "";
}

// The record `name` refers to: by id, else by the unique "experiment" field.
// nullptr with `why` set when there is none or more than one.
const ResultRecord* Resolve(const std::string& name,
                            const std::vector<ResultRecord>& results,
                            std::string& why) {
  std::vector<const ResultRecord*> by_id, by_name;
  for (const auto& r : results) {
    if (r.id == name) by_id.push_back(&r);
    auto e = r.result.find("experiment");
    if (e != r.result.end() && e->is_string() && *e == name) {
      by_name.push_back(&r);
    }
  }
  const auto& found = by_id.empty() ? by_name : by_id;
  if (found.size() == 1) return found[0];
  if (found.empty()) {
    why = "missing: no result with id or experiment \"" + name + "\"";
  } else {
    std::string dirs;
    for (const auto* r : found) dirs += (dirs.empty() ? "" : ", ") + r->dir;
    why = "ambiguous: \"" + name + "\" matches " +
          std::to_string(found.size()) + " results (" + dirs + ")";
  }
  return nullptr;
}

// The numeric value of `key` in `record`, or nullopt with `why` set.
std::optional<double> MetricValue(const ResultRecord& record,
                                  const std::string& key, std::string& why) {
  const Json* v = FindResultValue(record.result, key);
  if (v == nullptr) {
    why = "missing: no metric " + key + " in " + record.id;
    // A window (or all metrics) that could not be scored holds an "error".
    auto metrics = record.result.find("metrics");
    const Json* node = metrics == record.result.end() ? nullptr : &*metrics;
    std::string hint;
    size_t start = 0;
    while (node != nullptr && node->is_object()) {
      auto err = node->find("error");
      if (err != node->end() && err->is_string()) hint = *err;
      size_t dot = key.find('.', start);
      auto next = node->find(key.substr(start, dot - start));
      node = next == node->end() ? nullptr : &*next;
      if (dot == std::string::npos) break;
      start = dot + 1;
    }
    if (!hint.empty()) why += " (" + hint + ")";
    return std::nullopt;
  }
  if (v->is_null()) {
    why = "missing: " + key + " is null in " + record.id;
    std::string last = key.substr(key.rfind('.') + 1);
    if (last == "settling_time_s" || last == "ah") {
      why += " (never settled)";
    }
    return std::nullopt;
  }
  if (!v->is_number()) {
    why = key + " in " + record.id + " is not a number (" + DescribeJson(*v) +
          ")";
    return std::nullopt;
  }
  return v->get<double>();
}

CheckOutcome Evaluate(const Check& c,
                      const std::vector<ResultRecord>& results) {
  CheckOutcome out;
  out.experiment = c.experiment;
  out.metric = c.metric;

  std::vector<std::string> conditions, failures;
  if (c.min) conditions.push_back(">= " + FormatNumber(*c.min, kMessageDigits));
  if (c.max) conditions.push_back("<= " + FormatNumber(*c.max, kMessageDigits));

  // The reference of less_than, resolved first so the condition shows its
  // value. It must be a number in a result whose status is ok.
  bool has_other = false, other_usable = false;
  double other = 0.0;
  std::string other_why;
  if (c.less_than) {
    const LessThan& l = *c.less_than;
    if (const ResultRecord* ref = Resolve(l.experiment, results, other_why)) {
      if (auto v = MetricValue(*ref, l.metric, other_why)) {
        has_other = true;
        other = *v;
      }
      if (StatusOf(*ref) != "ok") {
        other_why = (other_why.empty() ? "" : other_why + "; ") + "reference " +
                    ref->id + " has status " + StatusOf(*ref) + ", expected ok";
      } else {
        other_usable = has_other;
      }
    }
    conditions.push_back("< " + FormatNumber(l.factor, kMessageDigits) + " x " +
                         l.experiment + " " + l.metric + " (" +
                         (has_other ? FormatNumber(other, kMessageDigits)
                                    : std::string("missing")) +
                         ")");
  }
  if (c.status) conditions.push_back("status " + *c.status);
  for (const auto& s : conditions) {
    out.condition += (out.condition.empty() ? "" : " and ") + s;
  }

  std::string why;
  const ResultRecord* record = Resolve(c.experiment, results, why);
  if (record == nullptr) {
    failures.push_back(why);
  } else {
    const std::string want = c.status.value_or("ok");
    const std::string status = StatusOf(*record);
    if (status != want) {
      failures.push_back("status " + status + ", expected " + want);
    }
    if (!c.metric.empty()) {
      out.value = MetricValue(*record, c.metric, why);
      if (!out.value) failures.push_back(why);
    }
    if (out.value) {
      double v = *out.value;
      if (c.min && !(*c.min <= v)) {
        failures.push_back(FormatNumber(v, kMessageDigits) + " < min " +
                           FormatNumber(*c.min, kMessageDigits));
      }
      if (c.max && !(v <= *c.max)) {
        failures.push_back(FormatNumber(v, kMessageDigits) + " > max " +
                           FormatNumber(*c.max, kMessageDigits));
      }
    }
    if (c.less_than) {
      if (!other_usable) {
        failures.push_back("less_than: " + other_why);
      } else if (out.value) {
        double bound = c.less_than->factor * other;
        if (!(*out.value < bound)) {
          failures.push_back(FormatNumber(*out.value, kMessageDigits) +
                             " is not < " +
                             FormatNumber(bound, kMessageDigits));
        }
      }
    }
  }

  out.passed = failures.empty();
  for (const auto& f : failures) {
    out.detail += (out.detail.empty() ? "" : "; ") + f;
  }
  if (!c.note.empty()) out.detail += (out.detail.empty() ? "" : "; ") + c.note;
  return out;
}

// The claims check's outcomes, its runs looked up among the results under
// its sub-folder.
std::vector<CheckOutcome> EvaluateClaims(
    const Check& c, const std::vector<ResultRecord>& results,
    const ClaimsEvaluator& claims) {
  ORTHOLAB_CHECK(claims != nullptr,
                 "a claims check needs the papers' ClaimsEvaluator");
  std::vector<ResultRecord> scope;
  const std::string& prefix = c.claims_results;
  for (const ResultRecord& r : results) {
    if (prefix.empty() || r.id == prefix || r.id.rfind(prefix + "/", 0) == 0)
      scope.push_back(r);
  }
  ResultLookup lookup = [&](const std::string& name,
                            std::string& why) -> const Json* {
    const ResultRecord* r = Resolve(name, scope, why);
    return r == nullptr ? nullptr : &r->result;
  };
  return claims({c.claims_file, c.note}, lookup);
}

}  // namespace

std::vector<CheckOutcome> RunChecks(const std::string& thresholds_file,
                                    const std::vector<ResultRecord>& results,
                                    const ClaimsEvaluator& claims) {
  return RunChecksOnText(ReadTextFile(thresholds_file, kMaxJsonBytes),
                         thresholds_file, results, claims);
}

std::vector<CheckOutcome> RunChecksOnText(
    const std::string& text, const std::string& name,
    const std::vector<ResultRecord>& results, const ClaimsEvaluator& claims) {
  std::vector<CheckOutcome> out;
  for (const Check& c : ParseThresholds(ParseJsonText(text, name), name)) {
    if (c.claims_file.empty()) {
      out.push_back(Evaluate(c, results));
    } else {
      for (CheckOutcome& o : EvaluateClaims(c, results, claims))
        out.push_back(std::move(o));
    }
  }
  return out;
}

std::string CheckTable(const std::vector<CheckOutcome>& outcomes) {
  std::vector<std::vector<std::string>> rows;
  int passed = 0, failed = 0;
  for (const auto& o : outcomes) {
    (o.passed ? passed : failed)++;
    rows.push_back({o.passed ? "PASS" : "FAIL", o.experiment,
                    o.metric.empty() ? "-" : o.metric,
                    o.value ? FormatNumber(*o.value, kMessageDigits) : "-",
                    o.condition, o.detail.empty() ? "-" : o.detail});
  }
  return MarkdownTable(
             {"result", "experiment", "metric", "value", "condition", "detail"},
             rows) +
         "\n" + std::to_string(passed) + " passed, " + std::to_string(failed) +
         " failed\n";
}

}  // namespace ortholab
