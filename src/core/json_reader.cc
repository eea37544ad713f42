#include "core/json_reader.h"

#include <ortholab/config.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/text.h"

namespace ortholab {

namespace {

// Containers deeper than this are shown as [...] / {...} in messages.
constexpr int kMessageDepth = 4;

// Appends `v` to `out`, stopping once `out` is longer than `max_bytes`;
// recursion is bounded by kMessageDepth, not by the value's nesting.
void AppendJson(const Json& v, size_t max_bytes, int depth, std::string* out) {
  if (out->size() > max_bytes) return;
  if (v.is_string()) {
    // Only as much of a long string as can show; dump escapes it and
    // replaces a UTF-8 sequence cut in half.
    const std::string& s = v.get_ref<const std::string&>();
    const size_t room = max_bytes - out->size() + 1;
    *out += Json(s.substr(0, std::min(s.size(), room)))
                .dump(-1, ' ', false, Json::error_handler_t::replace);
    return;
  }
  if (!v.is_array() && !v.is_object()) {
    *out += v.dump(-1, ' ', false, Json::error_handler_t::replace);
    return;
  }
  const bool array = v.is_array();
  if (depth >= kMessageDepth && !v.empty()) {
    *out += array ? "[...]" : "{...}";
    return;
  }
  *out += array ? '[' : '{';
  bool first = true;
  for (auto it = v.begin(); it != v.end() && out->size() <= max_bytes; ++it) {
    if (!first) *out += ',';
    first = false;
    if (!array) {
      AppendJson(Json(it.key()), max_bytes, depth + 1, out);
      *out += ':';
    }
    AppendJson(*it, max_bytes, depth + 1, out);
  }
  *out += array ? ']' : '}';
}

}  // namespace

std::string JsonForMessage(const Json& value, size_t max_bytes) {
  std::string text;
  AppendJson(value, max_bytes, 0, &text);
  if (text.size() <= max_bytes) return text;
  size_t end = max_bytes;
  while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xC0) == 0x80)
    --end;
  return text.substr(0, end) + "...";
}

std::string DescribeJson(const Json& value) {
  if (value.is_null()) return "null";
  std::string out = std::string(value.type_name()) + " ";
  if (value.is_string()) {
    return out + QuoteForMessage(value.get_ref<const std::string&>(), '"');
  }
  out += JsonForMessage(value, kMessageValueBytes);
  if ((value.is_array() || value.is_object()) &&
      out.compare(out.size() - 3, 3, "...") == 0) {
    out += " (" + std::to_string(value.size()) + " entries)";
  }
  return out;
}

std::string JoinPath(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

JsonReader::JsonReader(const Json& value, std::string file, std::string path)
    : value_(value), file_(std::move(file)), path_(std::move(path)) {
  if (!value_.is_object()) {
    throw InputError(file_, path_.empty() ? "(top level)" : path_,
                     "expected an object, got " + DescribeJson(value_));
  }
}

bool JsonReader::Has(const std::string& key) const {
  return value_.contains(key);
}

void JsonReader::Fail(const std::string& key,
                      const std::string& message) const {
  throw InputError(file_, PathOf(key), message);
}

double JsonReader::AsNumber(const Json& v, const std::string& file,
                            const std::string& path) {
  if (!v.is_number()) {
    throw InputError(file, path, "expected a number, got " + DescribeJson(v));
  }
  double d = v.get<double>();
  if (!std::isfinite(d)) {
    throw InputError(file, path, "expected a finite number");
  }
  return d;
}

void JsonReader::CheckRange(double v, const Range& r, const std::string& file,
                            const std::string& path) {
  bool low_ok = r.min_exclusive ? v > r.min : v >= r.min;
  if (low_ok && v <= r.max) return;
  const bool both = std::isfinite(r.min) && std::isfinite(r.max);
  throw InputError(file, path,
                   std::string("expected a number ") + (both ? "in " : "") +
                       RangeText(r) + ", got " +
                       FormatNumber(v, kMessageDigits));
}

const Json& JsonReader::Required(const std::string& key) {
  seen_.insert(key);
  auto it = value_.find(key);
  if (it == value_.end()) Fail(key, "missing required field");
  return *it;
}

const Json* JsonReader::Optional(const std::string& key) {
  seen_.insert(key);
  auto it = value_.find(key);
  return it == value_.end() ? nullptr : &*it;
}

double JsonReader::Number(const std::string& key, double fallback,
                          Range range) {
  const Json* v = Optional(key);
  if (v == nullptr) return fallback;
  // null is "unset" only for nullable fields (OptionalNumber): here it
  // would silently mean the default.
  if (v->is_null()) {
    Fail(key,
         "expected a number, got null (not a nullable field: leave it out "
         "for the default)");
  }
  double d = AsNumber(*v, file_, PathOf(key));
  CheckRange(d, range, file_, PathOf(key));
  return d;
}

double JsonReader::RequiredNumber(const std::string& key, Range range) {
  double d = AsNumber(Required(key), file_, PathOf(key));
  CheckRange(d, range, file_, PathOf(key));
  return d;
}

std::optional<double> JsonReader::OptionalNumber(const std::string& key,
                                                 Range range) {
  const Json* v = Optional(key);
  if (v == nullptr || v->is_null()) return std::nullopt;
  double d = AsNumber(*v, file_, PathOf(key));
  CheckRange(d, range, file_, PathOf(key));
  return d;
}

int JsonReader::Int(const std::string& key, int fallback, Range range) {
  const Json* v = Optional(key);
  if (v == nullptr) return fallback;
  if (!v->is_number_integer() &&
      !(v->is_number_float() &&
        std::floor(v->get<double>()) == v->get<double>())) {
    Fail(key, "expected an integer, got " + DescribeJson(*v));
  }
  double d = v->get<double>();
  CheckRange(d, range, file_, PathOf(key));
  if (d < std::numeric_limits<int>::min() ||
      d > std::numeric_limits<int>::max()) {
    Fail(key, "expected an integer within the range of int, got " +
                  DescribeJson(*v));
  }
  return static_cast<int>(d);
}

bool JsonReader::Bool(const std::string& key, bool fallback) {
  const Json* v = Optional(key);
  if (v == nullptr) return fallback;
  if (!v->is_boolean())
    Fail(key, "expected true or false, got " + DescribeJson(*v));
  return v->get<bool>();
}

std::string JsonReader::String(const std::string& key,
                               const std::string& fallback) {
  const Json* v = Optional(key);
  if (v == nullptr) return fallback;
  if (!v->is_string()) Fail(key, "expected a string, got " + DescribeJson(*v));
  return v->get<std::string>();
}

std::string JsonReader::RequiredString(const std::string& key) {
  const Json& v = Required(key);
  if (!v.is_string()) Fail(key, "expected a string, got " + DescribeJson(v));
  std::string s = v.get<std::string>();
  if (s.empty()) Fail(key, "expected a non-empty string");
  return s;
}

std::string JsonReader::Choice(const std::string& key,
                               const std::string& fallback,
                               const std::vector<std::string>& choices) {
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
  if (fallback.empty() && !Has(key)) {
    Optional(key);
    Fail(key, "missing required field (one of " + list + ")");
  }
  std::string s = String(key, fallback);
  for (const auto& c : choices) {
    if (c == s) return s;
  }
  Fail(key, "expected one of " + list + ", got " + QuoteForMessage(s, '"'));
}

std::vector<double> JsonReader::NumberArray(const std::string& key,
                                            const std::vector<double>& fallback,
                                            std::optional<size_t> size,
                                            Range range) {
  const Json* v = Optional(key);
  if (v == nullptr) return fallback;
  if (!v->is_array())
    Fail(key, "expected an array of numbers, got " + DescribeJson(*v));
  if (size && v->size() != *size) {
    Fail(key, "expected " + std::to_string(*size) + " numbers, got " +
                  std::to_string(v->size()));
  }
  std::vector<double> out;
  for (size_t i = 0; i < v->size(); ++i) {
    std::string p = JoinPath(PathOf(key), std::to_string(i));
    double d = AsNumber((*v)[i], file_, p);
    CheckRange(d, range, file_, p);
    out.push_back(d);
  }
  return out;
}

std::vector<std::string> JsonReader::StringArray(
    const std::string& key, const std::vector<std::string>& fallback) {
  const Json* v = Optional(key);
  if (v == nullptr) return fallback;
  if (!v->is_array())
    Fail(key, "expected an array of strings, got " + DescribeJson(*v));
  std::vector<std::string> out;
  for (size_t i = 0; i < v->size(); ++i) {
    if (!(*v)[i].is_string()) {
      throw InputError(file_, JoinPath(PathOf(key), std::to_string(i)),
                       "expected a string, got " + DescribeJson((*v)[i]));
    }
    out.push_back((*v)[i].get<std::string>());
  }
  return out;
}

JsonReader JsonReader::Object(const std::string& key) {
  return JsonReader(Required(key), file_, PathOf(key));
}

void JsonReader::Finish() const {
  for (auto it = value_.begin(); it != value_.end(); ++it) {
    if (seen_.count(it.key())) continue;
    std::string known;
    for (const auto& k : seen_) known += (known.empty() ? "" : ", ") + k;
    throw InputError(file_, PathOf(it.key()),
                     known.empty()
                         ? "unknown key (this object takes no keys)"
                         : "unknown key (expected one of: " + known + ")");
  }
}

}  // namespace ortholab
