#include "experiment/uncertainty.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "core/error.h"
#include "core/files.h"
#include "core/json_path.h"
#include "core/random.h"
#include "core/text.h"

namespace ortholab {
namespace {

constexpr int kMaxDraws = 10'000'000;  // as many as a sweep may have variants

std::string Num(double v) { return FormatNumber(v, kShortestDigits); }

// The standard normal CDF, accurate in both tails (erfc, not 1 - erf).
double NormalCdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

// A truncated normal in standard units: draws are z in [a, b]. When the
// interval lies above the mean it is mirrored ([-b, -a], z negated), so the
// CDF values it inverts are small numbers, exact in double, rather than
// numbers near 1 that have lost their digits.
struct StandardInterval {
  double a = 0.0, b = 0.0;  // in the orientation sampled
  bool mirrored = false;
  double pa = 0.0, pb = 0.0;  // CDF at a and b
};

StandardInterval Standardise(const UncertainField& f) {
  StandardInterval s;
  s.a = (f.lo - f.mean) / f.sd;
  s.b = (f.hi - f.mean) / f.sd;
  if (s.a > 0) {
    s.mirrored = true;
    std::swap(s.a, s.b);
    s.a = -s.a;
    s.b = -s.b;
  }
  s.pa = NormalCdf(s.a);
  s.pb = NormalCdf(s.b);
  return s;
}

// 64 random bits of draw `index` of the stream keyed by (seed, key): a pure
// function of the three, so a draw never depends on which others ran, and
// two paths (or two elements "PATH.0", "PATH.1") have unrelated streams.
uint64_t StreamBits(uint64_t seed, const std::string& key, int64_t index) {
  Fnv1a64 h;
  h.Update(key);
  uint64_t s1 = seed;
  uint64_t s2 = SplitMix64(&s1) ^ h.value();
  uint64_t s3 = SplitMix64(&s2) ^ static_cast<uint64_t>(index);
  return SplitMix64(&s3);
}

// A draw as JSON; InputError when it is no finite number (a relative
// draw of a huge nominal value) or, rounded, no 64-bit integer.
Json NumberValue(double v, const UncertaintyBlock& block,
                 const UncertainField& f, const std::string& key) {
  const bool fits = f.integer ? std::abs(v) < 9.2e18 : std::isfinite(v);
  if (!fits) {
    throw InputError(block.file, f.json_path,
                     "the draw of " + key + " is " + Num(v) + ", not a " +
                         (f.integer ? "64-bit integer" : "finite number"));
  }
  if (f.integer) return Json(static_cast<int64_t>(std::llround(v)));
  return Json(v);
}

// One numeric draw of `f` from the stream `key`, around `nominal`.
double DrawNumber(const UncertainField& f, uint64_t seed,
                  const std::string& key, int64_t index, double nominal) {
  const uint64_t bits = StreamBits(seed, key, index);
  switch (f.distribution) {
    case Distribution::kUniform:
      return std::min(f.hi, f.lo + UnitInterval(bits) * (f.hi - f.lo));
    case Distribution::kLogUniform: {
      const double la = std::log(f.lo), lb = std::log(f.hi);
      const double v = std::exp(la + UnitInterval(bits) * (lb - la));
      return std::min(std::max(v, f.lo), f.hi);  // exp may round past an end
    }
    case Distribution::kRelative:
      return nominal *
             (1.0 + std::min(f.hi, f.lo + UnitInterval(bits) * (f.hi - f.lo)));
    case Distribution::kNormal:
      return f.mean + f.sd * NormalQuantile(OpenUnitInterval(bits));
    case Distribution::kTruncatedNormal: {
      // Inverse CDF: one uniform per draw, no rejection loop.
      const StandardInterval s = Standardise(f);
      const double p = s.pa + OpenUnitInterval(bits) * (s.pb - s.pa);
      double z = p > 0 ? NormalQuantile(p) : s.a;
      z = std::min(std::max(z, s.a), s.b);
      const double v = f.mean + f.sd * (s.mirrored ? -z : z);
      return std::min(std::max(v, f.lo), f.hi);
    }
    case Distribution::kChoice:
      break;
  }
  Fatal("DrawNumber: a choice is not a numeric distribution");
}

const char* KindOf(const Json& v) {
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_boolean()) return "true or false";
  if (v.is_array()) return "a list";
  if (v.is_object()) return "an object";
  return "null";
}

bool AllNumbers(const Json& v) {
  return v.is_array() && !v.empty() &&
         std::all_of(v.begin(), v.end(),
                     [](const Json& x) { return x.is_number(); });
}

// The field's value in the resolved spec, checked; InputError at the
// field's declaration.
const Json& Nominal(const UncertaintyBlock& block, const UncertainField& f,
                    const Json& resolved_spec) {
  const Json* base = nullptr;
  try {
    base = &GetAtPath(resolved_spec, f.path, block.file);
  } catch (const InputError& e) {
    throw InputError(block.file, f.json_path, e.message());
  }
  if (f.distribution == Distribution::kChoice) {
    for (size_t i = 0; i < f.choices.size(); ++i) {
      const Json& c = f.choices[i];
      if (std::string(KindOf(c)) != KindOf(*base)) {
        throw InputError(
            block.file, JoinPath(f.json_path, "choice." + std::to_string(i)),
            "expected " + std::string(KindOf(*base)) + " like the spec's " +
                f.path + ", got " + DescribeJson(c));
      }
    }
  } else if (!base->is_number() && !AllNumbers(*base)) {
    throw InputError(block.file, f.json_path,
                     f.path +
                         " is not a numeric field of the spec (a number or "
                         "a list of numbers): it is " +
                         DescribeJson(*base));
  }
  return *base;
}

// [LO, HI] at `path`: two numbers with LO < HI.
std::pair<double, double> ParsePair(const Json& v, const std::string& file,
                                    const std::string& path) {
  if (!v.is_array() || v.size() != 2) {
    throw InputError(file, path, "expected [LO, HI], got " + DescribeJson(v));
  }
  const double lo = JsonReader::AsNumber(v[0], file, JoinPath(path, "0"));
  const double hi = JsonReader::AsNumber(v[1], file, JoinPath(path, "1"));
  if (!(lo < hi)) {
    throw InputError(
        file, path,
        "expected LO < HI, got LO = " + Num(lo) + ", HI = " + Num(hi) +
            (lo == hi ? " (fix the value instead of drawing it)" : ""));
  }
  if (!std::isfinite(hi - lo)) {
    throw InputError(file, path,
                     "expected a range whose width HI - LO is a finite "
                     "number, got LO = " +
                         Num(lo) + ", HI = " + Num(hi));
  }
  return {lo, hi};
}

const std::vector<std::string>& DistributionNames() {
  static const std::vector<std::string> names = {
      "uniform", "log_uniform", "normal", "choice", "relative"};
  return names;
}

UncertainField ParseField(const std::string& path, const Json& v,
                          const std::string& file,
                          const std::string& json_path) {
  UncertainField f;
  f.path = path;
  f.json_path = json_path;
  try {
    SplitPath(path, file);
  } catch (const InputError& e) {
    throw InputError(file, json_path, e.message());
  }
  JsonReader r(v, file, json_path);
  std::string names;
  for (const auto& n : DistributionNames())
    names += (names.empty() ? "" : ", ") + n;
  std::string given;
  for (auto it = v.begin(); it != v.end(); ++it) {
    const std::string& k = it.key();
    if (k == "integer") continue;
    if (std::find(DistributionNames().begin(), DistributionNames().end(), k) ==
        DistributionNames().end()) {
      r.Fail(k, "unknown distribution " + QuoteForMessage(k) +
                    ": expected one of " + names + " (or \"integer\": true)");
    }
    if (!given.empty()) {
      throw InputError(
          file, json_path,
          "expected exactly one distribution, got " + given + " and " + k);
    }
    given = k;
  }
  if (given.empty()) {
    throw InputError(file, json_path,
                     "expected one distribution: one of " + names);
  }
  f.integer = r.Bool("integer", false);
  const Json& d = r.Required(given);
  const std::string dpath = r.PathOf(given);
  r.Finish();
  if (given == "uniform" || given == "log_uniform" || given == "relative") {
    std::tie(f.lo, f.hi) = ParsePair(d, file, dpath);
    f.distribution = given == "uniform"       ? Distribution::kUniform
                     : given == "log_uniform" ? Distribution::kLogUniform
                                              : Distribution::kRelative;
    if (f.distribution == Distribution::kLogUniform && f.lo <= 0) {
      throw InputError(file, dpath,
                       "log_uniform needs LO > 0, got LO = " + Num(f.lo));
    }
  } else if (given == "normal") {
    JsonReader n(d, file, dpath);
    f.mean = n.RequiredNumber("mean");
    f.sd = n.RequiredNumber("sd", Range::Positive());
    const Json* bounds = n.Optional("bounds");
    n.Finish();
    f.distribution = Distribution::kNormal;
    // Draws reach about 8.3 sd (the smallest uniform, 2^-54); 40 sd leaves
    // room, and keeps every draw a finite number.
    if (!std::isfinite(std::abs(f.mean) + 40 * f.sd)) {
      throw InputError(file, dpath,
                       "expected mean +- 40 sd to be finite numbers, got "
                       "mean = " +
                           Num(f.mean) + ", sd = " + Num(f.sd));
    }
    if (bounds != nullptr) {
      f.distribution = Distribution::kTruncatedNormal;
      std::tie(f.lo, f.hi) = ParsePair(*bounds, file, n.PathOf("bounds"));
      const StandardInterval s = Standardise(f);
      if (!(s.pb > s.pa)) {
        throw InputError(
            file, n.PathOf("bounds"),
            "expected bounds that hold probability mass of N(" + Num(f.mean) +
                ", " + Num(f.sd) + "^2): [" + Num(f.lo) + ", " + Num(f.hi) +
                "] lies " +
                FormatNumber(std::min(std::abs((f.lo - f.mean) / f.sd),
                                      std::abs((f.hi - f.mean) / f.sd)),
                             kMessageDigits) +
                " sd from the mean, where the mass is 0 in double precision");
      }
    }
  } else {  // choice
    if (!d.is_array() || d.empty()) {
      throw InputError(
          file, dpath,
          "expected a non-empty list of values, got " + DescribeJson(d));
    }
    if (f.integer) {
      r.Fail("integer",
             "expected no \"integer\" with choice (list the "
             "values you want)");
    }
    f.distribution = Distribution::kChoice;
    f.choices.assign(d.begin(), d.end());
  }
  return f;
}

}  // namespace

double NormalQuantile(double p) {
  ORTHOLAB_CHECK(p > 0 && p < 1, "NormalQuantile(" + Num(p) + ")");
  // Acklam's coefficients.
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                 -2.759285104469687e+02, 1.383577518672690e+02,
                                 -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                 -1.556989798598866e+02, 6.680131188771972e+01,
                                 -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                 -2.400758277161838e+00, -2.549732539343734e+00,
                                 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                                 2.445134137142996e+00, 3.754408661907416e+00};
  constexpr double kLow = 0.02425;
  double x;
  if (p < kLow || p > 1 - kLow) {
    const double q = std::sqrt(-2 * std::log(p < kLow ? p : 1 - p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    if (p >= kLow) x = -x;
  } else {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) *
        q / (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  }
  // One Halley step on the exact CDF (erfc) takes the 1e-9 approximation to
  // full precision.
  const double e = NormalCdf(x) - p;
  const double u = e * std::sqrt(2 * M_PI) * std::exp(x * x / 2);
  return x - u / (1 + x * u / 2);
}

UncertaintyBlock ParseUncertainty(const Json& block, const std::string& file,
                                  const std::string& json_path) {
  JsonReader r(block, file, json_path);
  UncertaintyBlock out;
  out.file = file;
  if (const Json* seed = r.Optional("seed"); seed != nullptr) {
    if (!seed->is_number_integer() ||
        (!seed->is_number_unsigned() && seed->get<int64_t>() < 0)) {
      r.Fail("seed", "expected an integer >= 0, got " + DescribeJson(*seed));
    }
    out.seed = seed->get<uint64_t>();
  }
  if (r.Has("draws"))
    out.draws = r.Int("draws", 0, Range::Closed(1, kMaxDraws));
  if (!r.Has("parameters")) {
    r.Optional("parameters");
    r.Fail("parameters",
           "missing required field (an object from spec path to "
           "distribution)");
  }
  const Json& params = r.Required("parameters");
  JsonReader pr(params, file, r.PathOf("parameters"));
  if (params.empty())
    r.Fail("parameters", "expected at least one path to draw");
  r.Finish();
  for (auto it = params.begin(); it != params.end(); ++it) {
    out.fields.push_back(
        ParseField(it.key(), it.value(), file, pr.PathOf(it.key())));
  }
  return out;
}

void CheckUncertaintyPaths(const UncertaintyBlock& block,
                           const Json& resolved_spec) {
  for (const UncertainField& f : block.fields) Nominal(block, f, resolved_spec);
}

std::vector<std::pair<std::string, Json>> UncertaintyDraw(
    const UncertaintyBlock& block, const Json& resolved_spec, int64_t index) {
  ORTHOLAB_CHECK(index >= 0, "draw index " + std::to_string(index));
  std::vector<std::pair<std::string, Json>> out;
  for (const UncertainField& f : block.fields) {
    const Json& base = Nominal(block, f, resolved_spec);
    if (f.distribution == Distribution::kChoice) {
      const uint64_t bits = StreamBits(block.seed, f.path, index);
      const size_t n = f.choices.size();
      const size_t k =
          std::min(n - 1, static_cast<size_t>(UnitInterval(bits) * n));
      out.emplace_back(f.path, f.choices[k]);
    } else if (base.is_array()) {
      Json values = Json::array();
      for (size_t i = 0; i < base.size(); ++i) {
        const std::string key = f.path + "." + std::to_string(i);
        values.push_back(NumberValue(
            DrawNumber(f, block.seed, key, index, base[i].get<double>()), block,
            f, key));
      }
      out.emplace_back(f.path, std::move(values));
    } else {
      out.emplace_back(f.path,
                       NumberValue(DrawNumber(f, block.seed, f.path, index,
                                              base.get<double>()),
                                   block, f, f.path));
    }
  }
  return out;
}

}  // namespace ortholab
