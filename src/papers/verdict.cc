#include "papers/verdict.h"

#include <algorithm>
#include <array>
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

enum class Compare {
  kEqual,
  kAtMost,
  kAtLeast,
  kFillsBand,
  kLessThan,
  kGreaterThan
};

// The parts of an AH value, in the order of their weights (`part_weights`,
// the paper's 0.3 M_p + 0.5 e_ss + 0.2 t_s by default).
const std::array<std::string, 3> kParts = {"overshoot_pct", "steady_error_N",
                                           "settling_time_s"};
using Parts = std::array<double, 3>;

struct Than {
  std::string experiment, metric;
  double factor = 1.0;  // x < factor * y (less_than), x > factor * y
};

// A reason with what it explains, so that a reason put on the wrong row can
// be caught: the claim group (`table`, the claim id up to its first dot),
// the metric's window ("whole run" when the metric has none) and the side
// ours falls on (docs/verdicts.md).
struct Why {
  std::string text, table, window, direction;
};

const std::vector<std::string> kDirections = {"above", "below", "equal",
                                              "no value"};
constexpr const char* kWholeRun = "whole run";

struct Protocol {
  // `status`: the run's status the row expects when it is not ok ("" = ok).
  std::string protocol, experiment, metric, expect, status;
  std::optional<Why> why;
  std::optional<Than> than;
  std::string path;  // JSON path of the entry ("claims.0.ours.1")
  // What was calibrated to the paper (the verdict is then kCalibrated), and
  // the alternative set-up a reading row reads; "" = neither.
  std::string calibrated, reading;
  // The result keys of the AH's parts, in kParts order (claims with parts).
  std::optional<std::array<std::string, 3>> parts_metrics;
};

struct Claim {
  std::string id, claim, unit, paper_text;
  std::optional<Why> why;
  Compare compare = Compare::kEqual;
  std::optional<double> paper;
  double tol_abs = 0.0, tol_rel = 0.0, differs_factor = 2.0;
  // fills_band: ours must lie in [fill_lo, fill_hi] x paper.
  double fill_lo = 0.5, fill_hi = 1.0;
  // The paper's AH parts (kParts order) and their weights in the AH.
  std::optional<Parts> parts;
  Parts part_weights = {0.3, 0.5, 0.2};
  std::vector<Protocol> ours;
};

struct Claims {
  std::string title;
  std::vector<Claim> claims;
};

const std::vector<std::string> kVerdicts = {kReproduced, kDiffers,
                                            kNotReproduced, kCalibrated};

// The tolerance band of a claim with a number: max(abs, rel |paper|); for
// fills_band the half-width of [fill_lo, fill_hi] x paper.
double Band(const Claim& c) {
  if (c.compare == Compare::kFillsBand)
    return 0.5 * (c.fill_hi - c.fill_lo) * *c.paper;
  return std::max(c.tol_abs, c.tol_rel * std::fabs(*c.paper));
}

// The index (kParts order) of the largest weighted share w_k x_k of an AH;
// a tie goes to the first.
size_t DominantPart(const Parts& weights, const Parts& parts) {
  size_t best = 0;
  for (size_t k = 1; k < parts.size(); ++k)
    if (weights[k] * parts[k] > weights[best] * parts[best]) best = k;
  return best;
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

// The `why` of a claim or a row: {"text", "table", "window", "direction"},
// every field required (nullopt when there is none).
std::optional<Why> ReadWhy(JsonReader& r) {
  if (!r.Has("why")) return std::nullopt;
  if (!r.Required("why").is_object()) {
    r.Fail("why",
           "expected {\"text\", \"table\", \"window\", \"direction\"}: the "
           "reason and the table, window and direction it explains");
  }
  JsonReader wr = r.Object("why");
  Why w;
  w.text = wr.RequiredString("text");
  w.table = wr.RequiredString("table");
  w.window = wr.RequiredString("window");
  if (!wr.Has("direction")) wr.Required("direction");
  w.direction = wr.Choice("direction", "", kDirections);
  wr.Finish();
  return w;
}

// The window a result key is scored over: "windows.NAME.x" -> NAME.
std::string WindowOf(const std::string& metric) {
  const std::string prefix = "windows.";
  if (metric.rfind(prefix, 0) != 0) return kWholeRun;
  const size_t end = metric.find('.', prefix.size());
  return metric.substr(prefix.size(), end - prefix.size());
}

// The side ours falls on: of ours - paper, or of ours - factor x than.
std::string DirectionOf(double difference) {
  return difference > 0.0 ? "above" : difference < 0.0 ? "below" : "equal";
}

// Empty when `w` fits the row (claim id, window of its metric, direction);
// else what disagrees. No reason at all on a row that is not reproduced is
// a disagreement too: every failed claim says why.
std::string ReasonMismatch(const Claim& c, const Protocol& p,
                           const std::optional<Why>& w,
                           const std::string& direction) {
  if (!w) return "no why states the cause";
  std::vector<std::string> wrong;
  const std::string table = c.id.substr(0, c.id.find('.'));
  if (w->table != table)
    wrong.push_back("table " + w->table + " (the claim is " + table + ")");
  const std::string window = WindowOf(p.metric);
  if (w->window != window)
    wrong.push_back("window " + w->window + " (the row scores " + window + ")");
  if (w->direction != direction)
    wrong.push_back("direction " + w->direction + " (ours is " + direction +
                    ")");
  std::string out;
  for (const std::string& s : wrong) out += (out.empty() ? "" : "; ") + s;
  return out;
}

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
    const std::string compare =
        cr.Choice("compare", "equal",
                  {"equal", "at_most", "at_least", "fills_band", "less_than",
                   "greater_than"});
    c.compare = compare == "equal"        ? Compare::kEqual
                : compare == "at_most"    ? Compare::kAtMost
                : compare == "at_least"   ? Compare::kAtLeast
                : compare == "fills_band" ? Compare::kFillsBand
                : compare == "less_than"  ? Compare::kLessThan
                                          : Compare::kGreaterThan;
    const bool relation =
        c.compare == Compare::kLessThan || c.compare == Compare::kGreaterThan;
    if (c.compare == Compare::kFillsBand) {
      // The band's half-width; ours must fill [LO, HI] of it.
      c.paper = cr.RequiredNumber("paper", Range::Positive());
      const std::vector<double> fill =
          cr.NumberArray("fill", {0.5, 1.0}, 2, Range::NonNegative());
      if (fill[0] > fill[1]) cr.Fail("fill", "expected [LO, HI] with LO <= HI");
      c.fill_lo = fill[0];
      c.fill_hi = fill[1];
    } else if (!relation) {
      c.paper = cr.RequiredNumber("paper");
      const Json& tol = cr.Required("tolerance");
      JsonReader tr(tol, file, cr.PathOf("tolerance"));
      c.tol_abs = tr.Number("abs", 0.0, Range::NonNegative());
      c.tol_rel = tr.Number("rel", 0.0, Range::NonNegative());
      tr.Finish();
    }
    if (!relation) {
      c.differs_factor =
          cr.Number("differs_factor", 2.0, Range::Closed(1.0, 1e6));
    }
    if (cr.Has("parts")) {
      if (relation || c.compare == Compare::kFillsBand)
        cr.Fail("parts",
                "parts go with an AH value (equal, at_most or "
                "at_least), not with " +
                    compare);
      JsonReader partr = cr.Object("parts");
      Parts parts{};
      for (size_t k = 0; k < kParts.size(); ++k)
        parts[k] = partr.RequiredNumber(kParts[k], Range::NonNegative());
      partr.Finish();
      c.parts = parts;
      const std::vector<double> w = cr.NumberArray(
          "part_weights", {0.3, 0.5, 0.2}, 3, Range::NonNegative());
      std::copy(w.begin(), w.end(), c.part_weights.begin());
    }
    c.paper_text = relation ? cr.RequiredString("paper_text")
                            : cr.String("paper_text", "");
    c.why = ReadWhy(cr);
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
      p.why = ReadWhy(pr);
      p.calibrated = pr.String("calibrated", "");
      p.reading = pr.String("reading", "");
      if (pr.Has("calibrated") && p.calibrated.empty())
        pr.Fail("calibrated", "expected what was calibrated to the paper");
      if (pr.Has("reading") && p.reading.empty())
        pr.Fail("reading", "expected the set-up the row reads");
      if (!p.calibrated.empty() && !p.reading.empty())
        pr.Fail("reading",
                "a calibrated row is no reading of the set-up: give one of "
                "calibrated and reading");
      if (c.parts) {
        if (!pr.Has("parts_metrics"))
          pr.Required("parts_metrics");  // the claim compares its AH's parts
        JsonReader mr = pr.Object("parts_metrics");
        std::array<std::string, 3> keys;
        for (size_t k = 0; k < kParts.size(); ++k) {
          keys[k] = mr.RequiredString(kParts[k]);
          ValidateResultKey(keys[k], file, mr.PathOf(kParts[k]));
        }
        mr.Finish();
        p.parts_metrics = keys;
      } else if (pr.Has("parts_metrics")) {
        pr.Fail("parts_metrics", "only a claim with parts has part metrics");
      }
      if (pr.Has("expect")) p.expect = pr.Choice("expect", "", kVerdicts);
      if (pr.Has("status")) {
        std::vector<std::string> failed;
        for (const std::string& s : RunStatusNames())
          if (s != "ok") failed.push_back(s);
        p.status = pr.Choice("status", "", failed);
      }
      c.ours.push_back(p);
    });
    // A reading is shown beside the default reading, never instead of it.
    if (std::all_of(c.ours.begin(), c.ours.end(),
                    [](const Protocol& p) { return !p.reading.empty(); }))
      cr.Fail("ours",
              "every row is a reading: a claim needs a default row "
              "(without \"reading\") beside its readings");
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

// The reason of a row that is not reproduced: its (or its claim's) why, then
// the facts; and whether that why fits the row (`direction`: where ours
// falls, "no value" when there is no number).
void Explain(const Claim& c, const Protocol& p, const std::string& facts,
             const std::string& direction, ClaimVerdict& v) {
  const std::optional<Why>& given = p.why ? p.why : c.why;
  v.reason = !given ? facts : given->text + " (" + facts + ")";
  v.reason_check = ReasonMismatch(c, p, given, direction);
}

std::string PartShares(const Parts& weights, const Parts& parts) {
  std::string out;
  for (size_t k = 0; k < parts.size(); ++k) {
    out += (k == 0 ? "" : " + ") +
           FormatNumber(weights[k] * parts[k], kTableDigits);
  }
  return out;
}

// An AH agrees only when made of the same parts: the dominant part
// (DominantPart) of ours must be the paper's, else a "reproduced" AH is
// "differs". `facts` gains both sides' weighted parts.
void JudgeParts(const Claim& c, const Protocol& p, const Json& result,
                ClaimVerdict& v, std::string& facts) {
  Parts ours{};
  std::string missing;
  for (size_t k = 0; k < kParts.size(); ++k) {
    std::string why;
    bool failed = false;
    const std::optional<double> x =
        Value(result, (*p.parts_metrics)[k], why, &failed);
    if (!x) {
      missing = kParts[k] + ": " + why;
      break;
    }
    ours[k] = *x;
  }
  const size_t paper_part = DominantPart(c.part_weights, *c.parts);
  const std::string paper_side = "the paper's " +
                                 PartShares(c.part_weights, *c.parts) +
                                 " (mostly " + kParts[paper_part] + ")";
  std::string parts_fact;
  if (!missing.empty()) {
    parts_fact = "AH parts (M_p, e_ss, t_s weighted): ours has no " + missing +
                 ", " + paper_side;
  } else {
    const size_t our_part = DominantPart(c.part_weights, ours);
    if (our_part == paper_part && v.verdict == kReproduced) return;
    parts_fact = "AH parts (M_p, e_ss, t_s weighted): ours " +
                 PartShares(c.part_weights, ours) + " (mostly " +
                 kParts[our_part] + "), " + paper_side;
    if (our_part == paper_part) {
      facts += "; " + parts_fact;
      return;
    }
  }
  if (v.verdict == kReproduced) {
    v.verdict = kDiffers;
    facts = "the AH agrees but its dominant part does not; " + parts_fact;
  } else {
    facts += "; " + parts_fact;
  }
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
    Explain(c, p, why, "no value", v);
    return;
  }
  v.ours = WithUnit(FormatNumber(*ours, kTableDigits), c.unit);
  const double x = *ours;
  std::string facts;
  double difference = 0.0;  // ours - paper, or ours - factor x than
  if (c.compare == Compare::kLessThan || c.compare == Compare::kGreaterThan) {
    std::string other_why;
    const Json* other = lookup(p.than->experiment, other_why);
    std::optional<double> y;
    bool other_failed = other == nullptr;
    if (other != nullptr)
      y = Value(*other, p.than->metric, other_why, &other_failed);
    if (!y) {
      v.verdict = kNotReproduced;
      const std::string fact = p.than->experiment + ": " + other_why;
      if (other_failed) v.run = fact;
      Explain(c, p, fact, "no value", v);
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
    difference = x - bound;
    v.verdict = holds ? kReproduced : kNotReproduced;
    facts = FormatNumber(x, kTableDigits) +
            (less ? " is not below " : " is not above ") + times +
            FormatNumber(*y, kTableDigits);
  } else {
    const double paper = *c.paper;
    const double tol = Band(c);
    const double f = c.differs_factor;
    difference = x - paper;
    bool within = false, near = false;
    if (c.compare == Compare::kEqual) {
      const double d = std::fabs(x - paper);
      within = d <= tol;
      const double ratio = paper != 0.0 ? x / paper : 0.0;
      // Zero on one side only (no overshoot against an overshoot, settled
      // at once against a settling time) is a different behaviour, not a
      // different number: it cannot "differ", only fail.
      const bool one_side_zero = (paper == 0.0) != (x == 0.0);
      near =
          !one_side_zero &&
          (d <= 3.0 * tol || (paper != 0.0 && ratio >= 1.0 / f && ratio <= f));
      facts = "ours " + FormatNumber(x, kTableDigits) + " against " +
              FormatNumber(paper, kTableDigits) + " +- " +
              FormatNumber(tol, kTableDigits);
      if (one_side_zero && !within) facts += ", zero on one side only";
    } else if (c.compare == Compare::kFillsBand) {
      // The symmetric reading of "the error stays within +- paper": it
      // fills the band, neither far inside it nor outside.
      const double lo = c.fill_lo * paper, hi = c.fill_hi * paper;
      within = x >= lo && x <= hi;
      near = x != 0.0 && x >= lo / f && x <= f * hi;
      difference = x < lo ? x - lo : x > hi ? x - hi : 0.0;
      facts = "ours " + FormatNumber(x, kTableDigits) + " outside " +
              FormatNumber(lo, kTableDigits) + " to " +
              FormatNumber(hi, kTableDigits) + " (" +
              FormatNumber(c.fill_lo, kTableDigits) + " to " +
              FormatNumber(c.fill_hi, kTableDigits) + " of the band +- " +
              FormatNumber(paper, kTableDigits) + ")";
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
    if (c.parts) JudgeParts(c, p, *result, v, facts);
  }
  if (v.verdict != kReproduced)
    Explain(c, p, facts, DirectionOf(difference), v);
}

std::string PaperCell(const Claim& c) {
  if (!c.paper_text.empty()) return c.paper_text;
  if (!c.paper) return "-";
  const double tol = Band(c);
  if (c.compare == Compare::kFillsBand) {
    return "fills +- " +
           WithUnit(FormatNumber(*c.paper, kTableDigits), c.unit) + " (" +
           FormatNumber(c.fill_lo * *c.paper, kTableDigits) + " to " +
           FormatNumber(c.fill_hi * *c.paper, kTableDigits) + ")";
  }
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
    // A reason that does not fit its row fails too (docs/verdicts.md).
    o.passed = !v.expect.empty() && v.verdict == v.expect && v.run.empty() &&
               v.reason_check.empty();
    o.detail =
        "verdict " + v.verdict + ": ours " + v.ours + ", paper " + v.paper;
    if (!v.run.empty()) o.detail += "; no usable run: " + v.run;
    if (!v.reason_check.empty())
      o.detail += "; the reason does not fit the row: " + v.reason_check;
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
      t.compare = c.compare == Compare::kAtMost      ? "at_most"
                  : c.compare == Compare::kAtLeast   ? "at_least"
                  : c.compare == Compare::kFillsBand ? "fills_band"
                                                     : "equal";
      // fills_band: the band's centre, and its half-width as the band.
      t.paper = c.compare == Compare::kFillsBand
                    ? 0.5 * (c.fill_lo + c.fill_hi) * *c.paper
                    : *c.paper;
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
      v.group = c.id.substr(0, c.id.find('.'));
      v.reading = p.reading;
      v.calibrated = p.calibrated;
      Judge(c, p, lookup, v);
      if (!p.calibrated.empty()) {
        // Calibrated to the paper: agreement there is no evidence; the
        // numbers' own verdict is kept in the reason for the reader.
        v.reason = "calibrated: " + p.calibrated +
                   " (the numbers alone: " + v.verdict + ")";
        v.verdict = kCalibrated;
        v.reason_check.clear();
      }
      out.push_back(v);
    }
  }
  return out;
}

std::string VerdictCounts(const std::vector<ClaimVerdict>& verdicts,
                          bool readings) {
  int rows = 0, reproduced = 0, differs = 0, not_reproduced = 0, calibrated = 0;
  for (const ClaimVerdict& v : verdicts) {
    if (v.reading.empty() == readings) continue;
    ++rows;
    if (v.verdict == kReproduced) ++reproduced;
    if (v.verdict == kDiffers) ++differs;
    if (v.verdict == kNotReproduced) ++not_reproduced;
    if (v.verdict == kCalibrated) ++calibrated;
  }
  if (readings && rows == 0) return "";
  return std::string(readings ? "readings (beside the default rows, not "
                                "counted with them): "
                              : "") +
         std::to_string(rows) + (rows == 1 ? " row: " : " rows: ") +
         std::to_string(reproduced) + " reproduced, " +
         std::to_string(differs) + (differs == 1 ? " differs, " : " differ, ") +
         std::to_string(not_reproduced) + " not reproduced, " +
         std::to_string(calibrated) + " calibrated";
}

namespace {

// The protocol cell: a reading row says which set-up it reads.
std::string VerdictProtocol(const ClaimVerdict& v) {
  return v.reading.empty() ? v.protocol
                           : v.protocol + "; reading: " + v.reading;
}

}  // namespace

std::string VerdictTable(const std::string& title,
                         const std::vector<ClaimVerdict>& verdicts,
                         TableFormat format) {
  std::vector<std::vector<std::string>> rows;
  for (const ClaimVerdict& v : verdicts) {
    std::string reason = v.reason.empty() ? "-" : v.reason;
    if (!v.reason_check.empty())
      reason += " [the reason does not fit: " + v.reason_check + "]";
    rows.push_back(
        {v.claim, v.paper, VerdictProtocol(v), v.ours, v.verdict, reason});
  }
  std::string out;
  std::string count = VerdictCounts(verdicts, false);
  const std::string readings = VerdictCounts(verdicts, true);
  if (!readings.empty()) count += "; " + readings;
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
