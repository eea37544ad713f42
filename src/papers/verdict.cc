#include "papers/verdict.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>

#include "core/error.h"
#include "core/input.h"
#include "core/text.h"
#include "report/result.h"
#include "report/results_dir.h"

namespace ortholab {
namespace {

namespace fs = std::filesystem;

enum class Compare { kEqual, kAtMost, kAtLeast, kLessThan, kGreaterThan };

struct Than {
  std::string experiment, metric;
  double factor = 1.0;  // x < factor * y (less_than), x > factor * y
};

struct Protocol {
  // `status`: the run's status the row expects when it is not ok ("" = ok).
  std::string protocol, experiment, metric, why, expect, status;
  std::optional<Than> than;
  std::string path;  // JSON path of the entry ("claims.0.ours.1")
};

struct Claim {
  std::string id, claim, unit, paper_text, why;
  Compare compare = Compare::kEqual;
  std::optional<double> paper;
  double tol_abs = 0.0, tol_rel = 0.0, differs_factor = 2.0;
  std::vector<Protocol> ours;
};

struct Claims {
  std::string title;
  std::vector<Claim> claims;
};

const std::vector<std::string> kVerdicts = {kReproduced, kDiffers,
                                            kNotReproduced};

// The tolerance band of a claim with a number: max(abs, rel |paper|).
double Band(const Claim& c) {
  return std::max(c.tol_abs, c.tol_rel * std::fabs(*c.paper));
}

}  // namespace

void ForEachListed(JsonReader& r, const std::string& key,
                   const std::function<void(JsonReader& element)>& each) {
  const Json& list = r.Required(key);
  if (!list.is_array() || list.empty())
    r.Fail(key, "expected a non-empty array");
  for (size_t i = 0; i < list.size(); ++i) {
    JsonReader element(list[i], r.file(),
                       r.PathOf(key + "." + std::to_string(i)));
    each(element);
    element.Finish();
  }
}

namespace {

Claims ReadClaims(const std::string& file) {
  Json doc = ReadJsonFile(file);
  JsonReader r(doc, file, "");
  Claims out;
  out.title = r.RequiredString("title");
  ForEachListed(r, "claims", [&](JsonReader& cr) {
    Claim c;
    c.id = cr.RequiredString("id");
    for (const Claim& other : out.claims) {
      if (other.id == c.id) cr.Fail("id", "duplicate claim id '" + c.id + "'");
    }
    c.claim = cr.RequiredString("claim");
    c.unit = cr.String("unit", "");
    const std::string compare = cr.Choice(
        "compare", "equal",
        {"equal", "at_most", "at_least", "less_than", "greater_than"});
    c.compare = compare == "equal"       ? Compare::kEqual
                : compare == "at_most"   ? Compare::kAtMost
                : compare == "at_least"  ? Compare::kAtLeast
                : compare == "less_than" ? Compare::kLessThan
                                         : Compare::kGreaterThan;
    const bool relation =
        c.compare == Compare::kLessThan || c.compare == Compare::kGreaterThan;
    if (!relation) {
      c.paper = cr.RequiredNumber("paper");
      const Json& tol = cr.Required("tolerance");
      JsonReader tr(tol, file, cr.PathOf("tolerance"));
      c.tol_abs = tr.Number("abs", 0.0, Range::NonNegative());
      c.tol_rel = tr.Number("rel", 0.0, Range::NonNegative());
      tr.Finish();
      c.differs_factor =
          cr.Number("differs_factor", 2.0, Range::Closed(1.0, 1e6));
    }
    c.paper_text = relation ? cr.RequiredString("paper_text")
                            : cr.String("paper_text", "");
    c.why = cr.String("why", "");
    ForEachListed(cr, "ours", [&](JsonReader& pr) {
      Protocol p;
      p.path = pr.path();
      p.protocol = pr.RequiredString("protocol");
      p.experiment = pr.RequiredString("experiment");
      p.metric = pr.RequiredString("metric");
      ValidateResultKey(p.metric, file, pr.PathOf("metric"));
      if (relation) {
        JsonReader thr(pr.Required("than"), file, pr.PathOf("than"));
        Than than{thr.RequiredString("experiment"),
                  thr.String("metric", p.metric),
                  thr.Number("factor", 1.0, Range::Positive())};
        ValidateResultKey(than.metric, file, thr.PathOf("metric"));
        thr.Finish();
        p.than = than;
      }
      p.why = pr.String("why", "");
      if (pr.Has("expect")) p.expect = pr.Choice("expect", "", kVerdicts);
      if (pr.Has("status")) {
        std::vector<std::string> failed;
        for (const std::string& s : RunStatusNames())
          if (s != "ok") failed.push_back(s);
        p.status = pr.Choice("status", "", failed);
      }
      c.ours.push_back(p);
    });
    out.claims.push_back(c);
  });
  r.Finish();
  return out;
}

// The number at `key` of the result, or nullopt with `why` saying what the
// run gave instead (and `failed_run` set when the run did not end ok).
std::optional<double> Value(const Json& result, const std::string& key,
                            std::string& why, bool* failed_run) {
  const std::string status = result.value("status", std::string("?"));
  if (status != "ok") {
    why = "the run ended with status " + status;
    *failed_run = true;
    return std::nullopt;
  }
  const Json* v = FindResultValue(result, key);
  if (v == nullptr) {
    why = "no " + key + " in the result";
    return std::nullopt;
  }
  if (v->is_null()) {
    const std::string last = key.substr(key.rfind('.') + 1);
    why = last == "settling_time_s" ? "never settles inside the band"
                                    : key + " is null (does not apply)";
    return std::nullopt;
  }
  if (!v->is_number()) {
    why = key + " is not a number";
    return std::nullopt;
  }
  return v->get<double>();
}

std::string WithUnit(const std::string& number, const std::string& unit) {
  return unit.empty() ? number : number + " " + unit;
}

void Judge(const Claim& c, const Protocol& p, const ResultLookup& lookup,
           ClaimVerdict& v) {
  std::string why;
  const Json* result = lookup(p.experiment, why);
  std::optional<double> ours;
  bool failed_run = result == nullptr;
  if (result != nullptr) ours = Value(*result, p.metric, why, &failed_run);
  const std::string status =
      result == nullptr ? "" : result->value("status", std::string("?"));
  // A row that names the failed status it expects holds only on that one.
  if (!p.status.empty() && result != nullptr && status != p.status) {
    v.run = p.experiment + ": the run ended with status " + status +
            ", the row expects " + p.status;
  } else if (failed_run && (result == nullptr || p.status.empty())) {
    v.run = p.experiment + ": " + why;
  }
  if (!ours) {
    v.ours = result == nullptr ? "no result" : why;
    v.verdict = kNotReproduced;
    v.reason = why;
    return;
  }
  v.ours = WithUnit(FormatNumber(*ours, kTableDigits), c.unit);
  const double x = *ours;
  std::string facts;
  if (c.compare == Compare::kLessThan || c.compare == Compare::kGreaterThan) {
    std::string other_why;
    const Json* other = lookup(p.than->experiment, other_why);
    std::optional<double> y;
    bool other_failed = other == nullptr;
    if (other != nullptr)
      y = Value(*other, p.than->metric, other_why, &other_failed);
    if (!y) {
      v.verdict = kNotReproduced;
      v.reason = p.than->experiment + ": " + other_why;
      if (other_failed) v.run = v.reason;
      return;
    }
    const bool less = c.compare == Compare::kLessThan;
    const double bound = p.than->factor * *y;
    const std::string times =
        p.than->factor == 1.0
            ? ""
            : FormatNumber(p.than->factor, kTableDigits) + " x ";
    v.ours += " vs " + times + FormatNumber(*y, kTableDigits) + " (" +
              p.than->experiment + ")";
    const bool holds = less ? x < bound : x > bound;
    v.verdict = holds ? kReproduced : kNotReproduced;
    facts = FormatNumber(x, kTableDigits) +
            (less ? " is not below " : " is not above ") + times +
            FormatNumber(*y, kTableDigits);
  } else {
    const double paper = *c.paper;
    const double tol = Band(c);
    const double f = c.differs_factor;
    bool within = false, near = false;
    if (c.compare == Compare::kEqual) {
      const double d = std::fabs(x - paper);
      within = d <= tol;
      const double ratio = paper != 0.0 ? x / paper : 0.0;
      near = d <= 3.0 * tol || (paper != 0.0 && ratio >= 1.0 / f && ratio <= f);
      facts = "ours " + FormatNumber(x, kTableDigits) + " against " +
              FormatNumber(paper, kTableDigits) + " +- " +
              FormatNumber(tol, kTableDigits);
    } else if (c.compare == Compare::kAtMost) {
      within = x <= paper + tol;
      near = x <= paper + 3.0 * tol || (paper > 0.0 && x <= f * paper);
      facts = "ours " + FormatNumber(x, kTableDigits) + " above the bound " +
              FormatNumber(paper, kTableDigits) + " + " +
              FormatNumber(tol, kTableDigits);
    } else {
      within = x >= paper - tol;
      near = x >= paper - 3.0 * tol || (paper > 0.0 && x >= paper / f);
      facts = "ours " + FormatNumber(x, kTableDigits) + " below the bound " +
              FormatNumber(paper, kTableDigits) + " - " +
              FormatNumber(tol, kTableDigits);
    }
    v.verdict = within ? kReproduced : near ? kDiffers : kNotReproduced;
  }
  if (v.verdict != kReproduced) {
    const std::string& given = p.why.empty() ? c.why : p.why;
    v.reason = given.empty() ? facts : given + " (" + facts + ")";
  }
}

std::string PaperCell(const Claim& c) {
  if (!c.paper_text.empty()) return c.paper_text;
  if (!c.paper) return "-";
  const double tol = Band(c);
  std::string prefix = c.compare == Compare::kAtMost    ? "<= "
                       : c.compare == Compare::kAtLeast ? ">= "
                                                        : "";
  return prefix + WithUnit(FormatNumber(*c.paper, kTableDigits), c.unit) +
         " (+- " + FormatNumber(tol, kTableDigits) + ")";
}

}  // namespace

bool HasClaims(const std::string& dir) {
  std::error_code ec;
  return fs::is_regular_file(fs::path(dir) / "claims.json", ec);
}

std::vector<CheckOutcome> CheckClaims(const ClaimsCheck& c,
                                      const ResultLookup& lookup) {
  std::vector<CheckOutcome> out;
  for (const ClaimVerdict& v : ComputeVerdicts(c.file, lookup)) {
    CheckOutcome o;
    o.experiment = v.experiment;
    o.metric = v.id;
    o.condition = "verdict " +
                  (v.expect.empty() ? std::string("(no expect)") : v.expect) +
                  " (" + v.protocol + ")";
    // A run that is missing or did not end ok fails whatever the row
    // expects: "not reproduced" must come from numbers, not from no run.
    o.passed = !v.expect.empty() && v.verdict == v.expect && v.run.empty();
    o.detail =
        "verdict " + v.verdict + ": ours " + v.ours + ", paper " + v.paper;
    if (!v.run.empty()) o.detail += "; no usable run: " + v.run;
    if (v.expect.empty()) o.detail += "; the row has no expect";
    if (!c.note.empty()) o.detail += "; " + c.note;
    out.push_back(std::move(o));
  }
  return out;
}

ClaimTargets ReadClaimTargets(const std::string& claims_file) {
  ClaimTargets out;
  for (const Claim& c : ReadClaims(claims_file).claims) {
    out.ids.push_back(c.id);
    if (!c.paper) {
      out.relations.push_back(c.id);
      continue;
    }
    for (const Protocol& p : c.ours) {
      ClaimTarget t;
      t.id = c.id;
      t.protocol = p.protocol;
      t.experiment = p.experiment;
      t.metric = p.metric;
      t.compare = c.compare == Compare::kAtMost    ? "at_most"
                  : c.compare == Compare::kAtLeast ? "at_least"
                                                   : "equal";
      t.paper = *c.paper;
      t.band = Band(c);
      t.json_path = p.path;
      out.targets.push_back(t);
    }
  }
  return out;
}

double ClaimResidual(const ClaimTarget& t, double ours) {
  const double d = t.compare == "at_most"    ? std::max(0.0, ours - t.paper)
                   : t.compare == "at_least" ? std::max(0.0, t.paper - ours)
                                             : std::fabs(ours - t.paper);
  if (t.band > 0.0) return d / t.band;
  return d == 0.0 ? 0.0 : HUGE_VAL;
}

std::string ClaimsTitle(const std::string& claims_file) {
  return ReadClaims(claims_file).title;
}

std::vector<std::string> ClaimExperiments(const std::string& claims_file) {
  std::vector<std::string> out;
  auto add = [&](const std::string& name) {
    for (const auto& n : out) {
      if (n == name) return;
    }
    out.push_back(name);
  };
  for (const Claim& c : ReadClaims(claims_file).claims) {
    for (const Protocol& p : c.ours) {
      add(p.experiment);
      if (p.than) add(p.than->experiment);
    }
  }
  return out;
}

std::vector<ClaimVerdict> ComputeVerdicts(const std::string& claims_file,
                                          const ResultLookup& lookup) {
  std::vector<ClaimVerdict> out;
  for (const Claim& c : ReadClaims(claims_file).claims) {
    for (const Protocol& p : c.ours) {
      ClaimVerdict v;
      v.id = c.id;
      v.claim = c.claim;
      v.protocol = p.protocol;
      v.experiment = p.experiment;
      v.paper = PaperCell(c);
      v.expect = p.expect;
      Judge(c, p, lookup, v);
      out.push_back(v);
    }
  }
  return out;
}

std::string VerdictTable(const std::string& title,
                         const std::vector<ClaimVerdict>& verdicts,
                         TableFormat format) {
  std::vector<std::vector<std::string>> rows;
  int reproduced = 0, differs = 0, not_reproduced = 0;
  for (const ClaimVerdict& v : verdicts) {
    if (v.verdict == kReproduced) ++reproduced;
    if (v.verdict == kDiffers) ++differs;
    if (v.verdict == kNotReproduced) ++not_reproduced;
    rows.push_back({v.claim, v.paper, v.protocol, v.ours, v.verdict,
                    v.reason.empty() ? "-" : v.reason});
  }
  std::string out;
  const std::string count = std::to_string(verdicts.size()) +
                            " rows: " + std::to_string(reproduced) +
                            " reproduced, " + std::to_string(differs) +
                            (differs == 1 ? " differs, " : " differ, ") +
                            std::to_string(not_reproduced) + " not reproduced";
  if (format == TableFormat::kMarkdown) {
    out += "## " + title + "\n\n";
  } else {
    out += (format == TableFormat::kCsv ? "# " : "% ") + title + "\n";
  }
  out += TextTable({"claim", "paper", "protocol", "ours", "verdict", "reason"},
                   rows, format);
  if (format == TableFormat::kMarkdown) {
    out += "\n" + count + "\n";
  } else {
    out += (format == TableFormat::kCsv ? "# " : "% ") + count + "\n";
  }
  return out;
}

}  // namespace ortholab
