#include "sweep/sweep_spec.h"

#include <algorithm>
#include <charconv>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>

#include "core/error.h"
#include "core/files.h"
#include "core/input.h"
#include "core/json_path.h"
#include "core/random.h"
#include "core/text.h"
#include "experiment/spec.h"

namespace ortholab {
namespace {

// Rounds to 15 significant digits, so interior points read as the user would
// write them (0.3, not 0.30000000000000004; 10, not 9.999999999999998).
double Clean(double v) {
  char buf[64];
  auto r =
      std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general, 15);
  double out = v;
  std::from_chars(buf, r.ptr, out);
  return out;
}

// Integral values become JSON integers so integer fields (a horizon) accept
// them and they print as 50, not 50.0.
Json NumberJson(double v) {
  if (std::floor(v) == v && std::abs(v) <= 9007199254740992.0) {
    return Json(static_cast<int64_t>(v));
  }
  return Json(v);
}

// Why [a, b, n] is not a range, or "" when it is one.
std::string RangeProblem(double a, double b, int64_t n, bool log) {
  if (log && a <= 0) {
    return "log range needs a > 0, got a = " + FormatNumber(a, kShortestDigits);
  }
  if (a > b) {
    return "reversed range: a = " + FormatNumber(a, kShortestDigits) +
           " > b = " + FormatNumber(b, kShortestDigits) +
           " (list the values to sweep downwards)";
  }
  if (a == b && n > 1) {
    return "empty range: a = b = " + FormatNumber(a, kShortestDigits) +
           " with n = " + std::to_string(n) + " (use n = 1 for a single value)";
  }
  if (n == 1 && a != b) {
    return "n = 1 needs a == b, got a = " + FormatNumber(a, kShortestDigits) +
           ", b = " + FormatNumber(b, kShortestDigits);
  }
  return "";
}

// n points from a to b inclusive; the ends are a and b exactly, each interior
// point is computed from its index (no accumulated rounding).
std::vector<Json> Spaced(double a, double b, int64_t n, bool log) {
  std::vector<Json> out;
  out.reserve(n);
  for (int64_t i = 0; i < n; ++i) {
    double v;
    if (i == 0) {
      v = a;
    } else if (i == n - 1) {
      v = b;
    } else {
      double t = static_cast<double>(i) / static_cast<double>(n - 1);
      v = Clean(log ? a * std::pow(b / a, t)
                    : a + (b - a) * static_cast<double>(i) /
                              static_cast<double>(n - 1));
    }
    out.push_back(NumberJson(v));
  }
  return out;
}

// Product of the axis sizes, saturating instead of overflowing.
int64_t SaturatingSize(const SweepSpec& s) {
  std::vector<int64_t> factors;
  for (const auto& a : s.grid) factors.push_back(a.values.size());
  if (!s.zip.empty()) factors.push_back(s.zip.front().values.size());
  if (!s.random.params.empty()) factors.push_back(s.random.samples);
  if (!s.uncertainty.fields.empty()) factors.push_back(s.uncertainty.draws);
  int64_t n = 1;
  for (int64_t f : factors) {
    if (f != 0 && n > std::numeric_limits<int64_t>::max() / f) {
      return std::numeric_limits<int64_t>::max();
    }
    n *= f;
  }
  return n;
}

std::string SizeProblem(const SweepSpec& s) {
  if (SaturatingSize(s) <= kMaxSweepVariants) return "";
  std::string factors;
  auto add = [&](int64_t f) {
    factors += (factors.empty() ? "" : " x ") + std::to_string(f);
  };
  for (const auto& a : s.grid) add(a.values.size());
  if (!s.zip.empty()) add(s.zip.front().values.size());
  if (!s.random.params.empty()) add(s.random.samples);
  if (!s.uncertainty.fields.empty()) add(s.uncertainty.draws);
  return "too many variants: " + factors + " is more than the limit of " +
         std::to_string(kMaxSweepVariants);
}

// Rethrows SplitPath's complaint at the JSON path of the axis.
void CheckPathSyntax(const std::string& swept, const std::string& file,
                     const std::string& json_path) {
  try {
    SplitPath(swept, file);
  } catch (const InputError& e) {
    throw InputError(file, json_path, e.message());
  }
}

// Swept path -> where it was declared, to reject a path on two axes.
using Declared = std::map<std::string, std::string>;

void Declare(const std::string& swept, const std::string& file,
             const std::string& json_path, Declared* declared) {
  CheckPathSyntax(swept, file, json_path);
  auto [it, fresh] = declared->emplace(swept, json_path);
  if (!fresh) {
    throw InputError(file, json_path,
                     swept + " is already swept by " + it->second +
                         " (a path can be on one axis only)");
  }
}

bool IsCount(const Json& v) {
  if (v.is_number_unsigned()) return true;
  if (v.is_number_integer()) return v.get<int64_t>() >= 0;
  return v.is_number_float() && std::floor(v.get<double>()) == v.get<double>();
}

// {"linspace": [a, b, n]} or {"logspace": ...}; `path` names the array.
std::vector<Json> ParseRange(const Json& v, bool log, const std::string& file,
                             const std::string& path) {
  if (!v.is_array() || v.size() != 3) {
    throw InputError(file, path, "expected [a, b, n], got " + DescribeJson(v));
  }
  double a = JsonReader::AsNumber(v[0], file, JoinPath(path, "0"));
  double b = JsonReader::AsNumber(v[1], file, JoinPath(path, "1"));
  const Json& nj = v[2];
  if (!IsCount(nj) || nj.get<double>() < 1) {
    throw InputError(
        file, JoinPath(path, "2"),
        "expected a positive integer count n, got " + DescribeJson(nj));
  }
  if (nj.get<double>() > kMaxSweepVariants) {
    throw InputError(
        file, JoinPath(path, "2"),
        "expected a count n <= " + std::to_string(kMaxSweepVariants) +
            ", got " + DescribeJson(nj));
  }
  auto n = static_cast<int64_t>(nj.get<double>());
  std::string problem = RangeProblem(a, b, n, log);
  if (!problem.empty()) throw InputError(file, path, problem);
  return Spaced(a, b, n, log);
}

std::vector<Json> ParseValueList(const Json& v, const std::string& file,
                                 const std::string& path) {
  if (!v.is_array() || v.empty()) {
    throw InputError(
        file, path,
        "expected a non-empty list of values, got " + DescribeJson(v));
  }
  return std::vector<Json>(v.begin(), v.end());
}

// One axis: [v1, v2, ...] or an object with exactly one of linspace,
// logspace, values.
std::vector<Json> ParseAxisValues(const Json& v, const std::string& file,
                                  const std::string& path) {
  if (v.is_array()) return ParseValueList(v, file, path);
  if (!v.is_object()) {
    throw InputError(file, path,
                     "expected a list of values or an object with one of "
                     "linspace, logspace, values, got " +
                         DescribeJson(v));
  }
  JsonReader r(v, file, path);
  const Json* lin = r.Optional("linspace");
  const Json* log = r.Optional("logspace");
  const Json* values = r.Optional("values");
  r.Finish();
  std::string given;
  for (auto [name, p] : {std::pair<const char*, const Json*>{"linspace", lin},
                         {"logspace", log},
                         {"values", values}}) {
    if (p != nullptr)
      given += (given.empty() ? "" : " and ") + std::string(name);
  }
  if (given.empty()) {
    throw InputError(file, path, "expected one of linspace, logspace, values");
  }
  if (given.find(" and ") != std::string::npos) {
    throw InputError(file, path,
                     "expected exactly one of linspace, logspace, values, "
                     "got " +
                         given);
  }
  if (lin) return ParseRange(*lin, false, file, r.PathOf("linspace"));
  if (log) return ParseRange(*log, true, file, r.PathOf("logspace"));
  return ParseValueList(*values, file, r.PathOf("values"));
}

// "grid" or "zip": an object from swept path to values.
std::vector<SweepAxis> ParseAxes(const Json& v, bool zip,
                                 const std::string& file,
                                 const std::string& path, Declared* declared) {
  JsonReader r(v, file, path);  // checks that it is an object
  std::vector<SweepAxis> axes;
  std::string first_path;
  for (auto it = v.begin(); it != v.end(); ++it) {
    std::string json_path = r.PathOf(it.key());
    Declare(it.key(), file, json_path, declared);
    SweepAxis axis{it.key(), ParseAxisValues(it.value(), file, json_path)};
    if (zip && !axes.empty() &&
        axis.values.size() != axes.front().values.size()) {
      throw InputError(file, json_path,
                       "expected " +
                           std::to_string(axes.front().values.size()) +
                           " values like " + axes.front().path + ", got " +
                           std::to_string(axis.values.size()));
    }
    axes.push_back(std::move(axis));
  }
  return axes;
}

RandomSpec ParseRandom(const Json& v, const std::string& file,
                       const std::string& path, Declared* declared) {
  JsonReader r(v, file, path);
  RandomSpec spec;
  if (!r.Has("samples")) {
    r.Optional("samples");
    r.Fail("samples", "missing required field (the number of draws, >= 1)");
  }
  spec.samples = r.Int("samples", 0, Range::Closed(1, kMaxSweepVariants));
  if (const Json* seed = r.Optional("seed"); seed != nullptr) {
    if (!seed->is_number_integer() ||
        (!seed->is_number_unsigned() && seed->get<int64_t>() < 0)) {
      r.Fail("seed", "expected an integer >= 0, got " + DescribeJson(*seed));
    }
    spec.seed = seed->get<uint64_t>();
  }
  const Json& params = r.Required("params");
  JsonReader pr(params, file, r.PathOf("params"));
  if (params.empty()) {
    r.Fail("params", "expected at least one path to draw");
  }
  r.Finish();
  for (auto it = params.begin(); it != params.end(); ++it) {
    std::string json_path = pr.PathOf(it.key());
    Declare(it.key(), file, json_path, declared);
    JsonReader one(it.value(), file, json_path);
    RandomParam p;
    p.path = it.key();
    const Json* uniform = one.Optional("uniform");
    const Json* loguniform = one.Optional("loguniform");
    p.integer = one.Bool("integer", false);
    one.Finish();
    if ((uniform == nullptr) == (loguniform == nullptr)) {
      throw InputError(file, json_path,
                       "expected exactly one of uniform, loguniform");
    }
    p.log = loguniform != nullptr;
    const Json& bounds = p.log ? *loguniform : *uniform;
    std::string bounds_path = one.PathOf(p.log ? "loguniform" : "uniform");
    if (!bounds.is_array() || bounds.size() != 2) {
      throw InputError(file, bounds_path,
                       "expected [min, max], got " + DescribeJson(bounds));
    }
    p.min = JsonReader::AsNumber(bounds[0], file, JoinPath(bounds_path, "0"));
    p.max = JsonReader::AsNumber(bounds[1], file, JoinPath(bounds_path, "1"));
    if (p.log && p.min <= 0) {
      throw InputError(file, bounds_path,
                       "loguniform needs min > 0, got min = " +
                           FormatNumber(p.min, kShortestDigits));
    }
    if (p.min > p.max) {
      throw InputError(
          file, bounds_path,
          "reversed range: min = " + FormatNumber(p.min, kShortestDigits) +
              " > max = " + FormatNumber(p.max, kShortestDigits));
    }
    if (p.min == p.max) {
      throw InputError(
          file, bounds_path,
          "empty range: min = max = " + FormatNumber(p.min, kShortestDigits) +
              " (fix the value instead of drawing it)");
    }
    spec.params.push_back(p);
  }
  return spec;
}

// Draws of variant k: a splitmix64 stream keyed by (seed, k), param j taking
// the j-th draw, so a variant's values never depend on which others ran.
std::vector<Json> RandomValues(const RandomSpec& r, int64_t k) {
  uint64_t key = static_cast<uint64_t>(k);
  uint64_t state = r.seed ^ SplitMix64(&key);
  std::vector<Json> out;
  for (const auto& p : r.params) {
    double u = UnitInterval(SplitMix64(&state));
    double v = p.log ? std::exp(std::log(p.min) +
                                u * (std::log(p.max) - std::log(p.min)))
                     : p.min + u * (p.max - p.min);
    v = std::min(std::max(v, p.min), p.max);  // exp may round past the end
    out.push_back(p.integer ? NumberJson(std::round(v)) : Json(v));
  }
  return out;
}

// Splits at commas outside brackets and quotes, so "[1,2],[3,4]" is two
// values.
std::vector<std::string> SplitTopLevel(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  int depth = 0;
  bool quoted = false, escaped = false;
  for (char c : s) {
    if (quoted) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        quoted = false;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == '[' || c == '{') {
      ++depth;
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    } else if (c == ',' && depth == 0) {
      out.push_back(cur);
      cur.clear();
      continue;
    }
    cur += c;
  }
  out.push_back(cur);
  return out;
}

bool ParseDouble(const std::string& s, double* v) {
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, *v);
  return ec == std::errc() && ptr == end && !s.empty() && std::isfinite(*v);
}

bool ParseCount(const std::string& s, int64_t* v) {
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, *v);
  return ec == std::errc() && ptr == end && !s.empty() && *v >= 1;
}

// The right-hand side of a shell axis: A:B:N[:log] or v1,v2,...
std::vector<Json> ParseShellValues(const std::string& rhs,
                                   const std::string& origin,
                                   const std::string& path) {
  const std::string forms = "A:B:N, A:B:N:log or v1,v2,...";
  if (Trim(rhs).empty()) {
    throw InputError(origin, path, "expected " + forms + ", got nothing");
  }
  std::vector<std::string> items = SplitTopLevel(rhs);
  char first = Trim(rhs)[0];
  bool range = items.size() == 1 && rhs.find(':') != std::string::npos &&
               first != '[' && first != '{' && first != '"';
  if (range) {
    std::vector<std::string> parts;
    size_t start = 0;
    while (true) {
      size_t colon = rhs.find(':', start);
      parts.emplace_back(Trim(rhs.substr(start, colon - start)));
      if (colon == std::string::npos) break;
      start = colon + 1;
    }
    if (parts.size() != 3 && parts.size() != 4) {
      throw InputError(origin, path,
                       "expected " + forms + ", got " + QuoteForMessage(rhs));
    }
    bool log = parts.size() == 4;
    if (log && parts[3] != "log") {
      throw InputError(
          origin, path,
          "expected 'log' after A:B:N, got " + QuoteForMessage(parts[3]));
    }
    double a = 0, b = 0;
    int64_t n = 0;
    if (!ParseDouble(parts[0], &a)) {
      throw InputError(
          origin, path,
          "expected a number for A in A:B:N, got " + QuoteForMessage(parts[0]));
    }
    if (!ParseDouble(parts[1], &b)) {
      throw InputError(
          origin, path,
          "expected a number for B in A:B:N, got " + QuoteForMessage(parts[1]));
    }
    if (!ParseCount(parts[2], &n) || n > kMaxSweepVariants) {
      throw InputError(origin, path,
                       "expected a positive integer count N in A:B:N, got " +
                           QuoteForMessage(parts[2]));
    }
    std::string problem = RangeProblem(a, b, n, log);
    if (!problem.empty()) throw InputError(origin, path, problem);
    return Spaced(a, b, n, log);
  }
  std::vector<Json> values;
  for (size_t i = 0; i < items.size(); ++i) {
    std::string item(Trim(items[i]));
    if (item.empty()) {
      throw InputError(origin, path,
                       "empty value at position " + std::to_string(i + 1) +
                           " of " + QuoteForMessage(rhs));
    }
    const std::string name = AssignmentName(origin, path, rhs);
    if (std::optional<Json> v = ParseJsonValue(item, name, path)) {
      values.push_back(std::move(*v));
    } else if (!IsValidUtf8(item)) {
      throw InputError(
          name, path,
          "value " + std::to_string(i + 1) + " is not valid UTF-8 text");
    } else {
      values.push_back(Json(item));
    }
  }
  return values;
}

std::string QuoteValue(const Json& v) {
  return v.is_string() ? QuoteForMessage(v.get_ref<const std::string&>())
                       : "'" + JsonForMessage(v) + "'";
}

// A swept value must have the kind of the base value it replaces (numbers,
// strings and booleans; other kinds are not checked).
void CheckKind(const Json& base, const Json& v, const std::string& path,
               const std::string& origin) {
  const char* expected = nullptr;
  if (base.is_number() && !v.is_number()) expected = "a number";
  if (base.is_string() && !v.is_string()) expected = "a string";
  if (base.is_boolean() && !v.is_boolean()) expected = "true or false";
  if (expected != nullptr) {
    throw InputError(origin, path,
                     "sweep value " + QuoteValue(v) + " for " + path +
                         ": expected " + expected);
  }
}

}  // namespace

int64_t SweepSpec::size() const { return SaturatingSize(*this); }

std::vector<std::string> SweepSpec::paths() const {
  std::vector<std::string> out;
  for (const auto& a : grid) out.push_back(a.path);
  for (const auto& a : zip) out.push_back(a.path);
  for (const auto& p : random.params) out.push_back(p.path);
  for (const auto& f : uncertainty.fields) out.push_back(f.path);
  return out;
}

std::vector<Json> VariantValues(const SweepSpec& spec, int64_t index,
                                const Json& resolved_base,
                                std::string* draw_error) {
  ORTHOLAB_CHECK(index >= 0 && index < spec.size(),
                 "variant index " + std::to_string(index) + " of " +
                     std::to_string(spec.size()));
  // Mixed radix, last axis fastest: index order is nested loops in axis order.
  int64_t rest = index;
  int64_t draw = 0;
  const bool uncertain = !spec.uncertainty.fields.empty();
  if (uncertain) {
    draw = rest % spec.uncertainty.draws;
    rest /= spec.uncertainty.draws;
  }
  int64_t sample = 0;
  if (!spec.random.params.empty()) {
    sample = rest % spec.random.samples;
    rest /= spec.random.samples;
  }
  int64_t zip_index = 0;
  if (!spec.zip.empty()) {
    int64_t n = spec.zip.front().values.size();
    zip_index = rest % n;
    rest /= n;
  }
  std::vector<size_t> grid_index(spec.grid.size());
  for (size_t i = spec.grid.size(); i-- > 0;) {
    int64_t n = spec.grid[i].values.size();
    grid_index[i] = rest % n;
    rest /= n;
  }
  std::vector<Json> out;
  for (size_t i = 0; i < spec.grid.size(); ++i) {
    out.push_back(spec.grid[i].values[grid_index[i]]);
  }
  for (const auto& a : spec.zip) out.push_back(a.values[zip_index]);
  if (!spec.random.params.empty()) {
    for (auto& v : RandomValues(spec.random, sample)) out.push_back(v);
  }
  if (uncertain) {
    ORTHOLAB_CHECK(resolved_base.is_object(),
                   "VariantValues of an uncertainty block needs the base");
    Json nominal = resolved_base;
    const std::vector<std::string> axis_paths = spec.paths();
    for (size_t k = 0; k < out.size(); ++k)
      SetSpecAtPath(nominal, axis_paths[k], out[k], spec.uncertainty.file);
    std::vector<std::pair<std::string, Json>> drawn;
    try {
      drawn = UncertaintyDraw(spec.uncertainty, nominal, draw);
    } catch (const InputError& e) {
      if (draw_error == nullptr) throw;
      *draw_error = e.what();
      drawn.assign(spec.uncertainty.fields.size(), {"", Json()});
    }
    for (auto& [path, v] : drawn) out.push_back(std::move(v));
  }
  return out;
}

SweepSpec ParseSweep(const Json& sweep, const std::string& file,
                     const std::string& path) {
  JsonReader r(sweep, file, path);
  const Json* grid = r.Optional("grid");
  const Json* zip = r.Optional("zip");
  const Json* random = r.Optional("random");
  r.Finish();
  SweepSpec spec;
  Declared declared;
  if (grid)
    spec.grid = ParseAxes(*grid, false, file, r.PathOf("grid"), &declared);
  if (zip) spec.zip = ParseAxes(*zip, true, file, r.PathOf("zip"), &declared);
  if (random) {
    spec.random = ParseRandom(*random, file, r.PathOf("random"), &declared);
  }
  if (spec.grid.empty() && spec.zip.empty() && spec.random.params.empty()) {
    throw InputError(file, path,
                     "expected at least one axis (a non-empty grid, zip or "
                     "random)");
  }
  std::string problem = SizeProblem(spec);
  if (!problem.empty()) throw InputError(file, path, problem);
  return spec;
}

void AddShellAxis(const std::string& text, const std::string& origin, bool zip,
                  SweepSpec* spec) {
  size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw InputError(origin, "",
                     "expected PATH=A:B:N, PATH=A:B:N:log or PATH=v1,v2,..., "
                     "got " +
                         QuoteForMessage(text));
  }
  std::string path = text.substr(0, eq);
  SplitPath(path, origin);
  for (const auto& p : spec->paths()) {
    if (p == path) {
      throw InputError(origin, path,
                       "already swept on another axis (a path can be on one "
                       "axis only)");
    }
  }
  SweepAxis axis{path, ParseShellValues(text.substr(eq + 1), origin, path)};
  std::vector<SweepAxis>& axes = zip ? spec->zip : spec->grid;
  if (zip && !axes.empty() &&
      axis.values.size() != axes.front().values.size()) {
    throw InputError(origin, path,
                     "expected " + std::to_string(axes.front().values.size()) +
                         " values like " + axes.front().path + ", got " +
                         std::to_string(axis.values.size()));
  }
  axes.push_back(std::move(axis));
  std::string problem = SizeProblem(*spec);
  if (!problem.empty()) {
    axes.pop_back();  // leave the spec as it was
    throw InputError(origin, path, problem);
  }
}

void AddUncertainty(const Json& block, const std::string& file,
                    const Json& resolved_base, SweepSpec* spec) {
  UncertaintyBlock u = ParseUncertainty(block, file, "uncertainty");
  if (u.draws < 1) {
    throw InputError(file, "uncertainty.draws",
                     "missing required field for a sweep (the number of "
                     "draws per point of the other axes, >= 1)");
  }
  const std::vector<std::string> swept = spec->paths();
  for (const UncertainField& f : u.fields) {
    if (std::find(swept.begin(), swept.end(), f.path) != swept.end()) {
      throw InputError(file, f.json_path,
                       f.path +
                           " is already swept on another axis (a path is "
                           "either an axis or drawn)");
    }
  }
  spec->uncertainty = std::move(u);
  std::string problem = SizeProblem(*spec);
  if (!problem.empty()) {
    spec->uncertainty = UncertaintyBlock();  // leave the spec as it was
    throw InputError(file, "uncertainty", problem);
  }
  VariantValues(*spec, 0, resolved_base);  // the paths, at the first point
}

void ValidateSweepPaths(const SweepSpec& spec, const Json& resolved_base,
                        const std::string& origin) {
  auto check = [&](const SweepAxis& axis) {
    // One joint of a controller's per-joint field (controller.kp.j5,
    // controller.kp.1 when kp is one number): the field is a number or a
    // list of them; each variant's read checks the joint (SetSpecAtPath,
    // ListShape::PerJoint).
    const size_t dot = axis.path.rfind('.');
    if (dot != std::string::npos && axis.path.rfind("controller.", 0) == 0) {
      const Json* parent = nullptr;
      try {
        parent = &GetAtPath(resolved_base, axis.path.substr(0, dot), origin);
      } catch (const InputError&) {
      }
      const bool numbers =
          parent != nullptr &&
          (parent->is_number() ||
           (parent->is_array() && !parent->empty() &&
            std::all_of(parent->begin(), parent->end(),
                        [](const Json& x) { return x.is_number(); })));
      if (numbers && !(parent->is_array() &&
                       axis.path.find_first_not_of("0123456789", dot + 1) ==
                           std::string::npos)) {
        for (const auto& v : axis.values)
          CheckKind(Json(0.0), v, axis.path, origin);
        return;
      }
    }
    // Every field is in the resolved spec (its defaults too).
    const Json& base = GetAtPath(resolved_base, axis.path, origin);
    for (const auto& v : axis.values) {
      CheckKind(base, v, axis.path, origin);
      // A swept name must be one a run can take, as the spec's own.
      if (axis.path == "name" && v.is_string())
        CheckRunName(v.get<std::string>(), origin, "name");
    }
  };
  for (const auto& a : spec.grid) check(a);
  for (const auto& a : spec.zip) check(a);
  // Random draws are numbers; min stands for all of them.
  for (const auto& p : spec.random.params) check({p.path, {Json(p.min)}});
}

std::string VariantId(const Json& resolved_spec) {
  return Fnv1a64Hex(resolved_spec.dump());
}

std::vector<Json> SpacedValues(double a, double b, int64_t n, bool log) {
  if (n < 1 || n > kMaxSweepVariants || !RangeProblem(a, b, n, log).empty())
    throw std::invalid_argument("not a range");
  return Spaced(a, b, n, log);
}

}  // namespace ortholab
