#include <ortholab/config.h>
#include <ortholab/error.h>

#include <cmath>
#include <sstream>

#include "core/text.h"

namespace ortholab {
namespace {

std::string JoinChoices(const std::vector<std::string>& choices) {
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
  return list;
}

Json NumbersToJson(const std::vector<double>& v, const ListShape& shape) {
  if (shape.kind == ListShape::kPerJoint && shape.collapse && !v.empty()) {
    bool equal = true;
    for (double x : v) equal = equal && x == v[0];
    if (equal) return v[0];
  }
  return v;
}

Json OptionalsToJson(const std::vector<std::optional<double>>& v) {
  Json j = Json::array();
  for (const auto& x : v) j.push_back(x ? Json(*x) : Json(nullptr));
  return j;
}

std::string ShapeText(const ListShape& shape) {
  return EnumName(shape.kind, {"", "one per entry",
                               "per joint: one number for all or one each",
                               "[] for the default, or one per joint"});
}

}  // namespace

std::string RangeText(const Range& r) {
  bool has_min = std::isfinite(r.min), has_max = std::isfinite(r.max);
  const auto num = [](double v) { return FormatNumber(v, kMessageDigits); };
  if (has_min && has_max) {
    return (r.min_exclusive ? "(" : "[") + num(r.min) + ", " + num(r.max) + "]";
  }
  if (has_min) return (r.min_exclusive ? "> " : ">= ") + num(r.min);
  if (has_max) return "<= " + num(r.max);
  return "";
}

// ------------------------------------------------------------------ reader

namespace {
// The joint a key of a per-joint object names: its index ("3") or its name
// ("joint3"); -1 when it names none.
int PerJointIndex(const std::string& key, const ListShape& shape) {
  for (size_t i = 0; i < shape.names.size(); ++i) {
    if (shape.names[i] == key) return static_cast<int>(i);
  }
  if (key.empty() || key.size() > 6 ||
      key.find_first_not_of("0123456789") != std::string::npos)
    return -1;
  const size_t i = std::stoul(key);
  return i < shape.size ? static_cast<int>(i) : -1;
}

// A per-joint field written as an object: "*" for every joint (one number,
// or a list of one each), then entries by index or joint name (what --set makes
// of a number or a list when one joint is set). Starts from the default (one
// number expands).
std::vector<double> ReadPerJointObject(JsonReader& r, const char* name,
                                       const Json& j,
                                       const std::vector<double>& fallback,
                                       const FieldMeta& meta) {
  const ListShape& shape = meta.shape;
  std::vector<std::optional<double>> out(shape.size);
  if (fallback.size() == shape.size) {
    for (size_t i = 0; i < shape.size; ++i) out[i] = fallback[i];
  } else if (fallback.size() == 1) {
    out.assign(shape.size, fallback[0]);
  }
  const std::string path = r.PathOf(name);
  auto number = [&](const Json& x, const std::string& at) {
    double d = JsonReader::AsNumber(x, r.file(), at);
    JsonReader::CheckRange(d, meta.range, r.file(), at);
    return d;
  };
  if (j.contains("*") && j["*"].is_array()) {
    const Json& all = j["*"];
    if (all.size() != shape.size) {
      throw InputError(r.file(), JoinPath(path, "*"),
                       "expected " + std::to_string(shape.size) +
                           " numbers, one per joint, got " + DescribeJson(all));
    }
    for (size_t i = 0; i < shape.size; ++i)
      out[i] = number(all[i], JoinPath(path, "*." + std::to_string(i)));
  } else if (j.contains("*")) {
    out.assign(shape.size, number(j["*"], JoinPath(path, "*")));
  }
  std::vector<std::string> given(shape.size);
  for (const auto& [key, value] : j.items()) {
    if (key == "*") continue;
    const int i = PerJointIndex(key, shape);
    if (i < 0) {
      std::string joints;
      for (const auto& n : shape.names) joints += ", " + n;
      throw InputError(
          r.file(), JoinPath(path, key),
          "expected \"*\", a joint index (below " + std::to_string(shape.size) +
              ") or a joint name" +
              (joints.empty() ? "" : " (" + joints.substr(2) + ")") + ", got " +
              QuoteForMessage(key, '"'));
    }
    if (!given[i].empty()) {
      throw InputError(r.file(), JoinPath(path, key),
                       "names the same joint as '" + given[i] + "'");
    }
    given[i] = key;
    out[i] = number(value, JoinPath(path, key));
  }
  std::vector<double> v(shape.size);
  for (size_t i = 0; i < shape.size; ++i) {
    if (!out[i]) {
      throw InputError(r.file(), path,
                       "expected a value for joint " + std::to_string(i) +
                           (i < shape.names.size() ? " (" + shape.names[i] + ")"
                                                   : std::string()) +
                           ": give \"*\" for every joint (the default has " +
                           std::to_string(fallback.size()) + " entries)");
    }
    v[i] = *out[i];
  }
  return v;
}

// A required key that is absent fails as JsonReader::Required does.
void CheckRequired(JsonReader& r, const char* name, const FieldMeta& meta) {
  if (meta.required && !r.Has(name)) r.Required(name);
}
}  // namespace

void ConfigReader::Visit(const char* name, double* v, const FieldMeta& meta) {
  CheckRequired(r_, name, meta);
  *v = r_.Number(name, *v, meta.range);
}

void ConfigReader::Visit(const char* name, int* v, const FieldMeta& meta) {
  CheckRequired(r_, name, meta);
  *v = r_.Int(name, *v, meta.range);
}

void ConfigReader::Visit(const char* name, bool* v, const FieldMeta&) {
  *v = r_.Bool(name, *v);
}

void ConfigReader::Visit(const char* name, std::string* v,
                         const FieldMeta& meta) {
  if (!meta.choices.empty()) {
    *v = r_.Choice(name, meta.required ? std::string() : *v, meta.choices);
  } else {
    CheckRequired(r_, name, meta);
    *v = r_.String(name, *v);
  }
  if (meta.nonempty && v->empty()) r_.Fail(name, "expected a non-empty string");
}

void ConfigReader::Visit(const char* name, std::optional<double>* v,
                         const FieldMeta& meta) {
  if (!r_.Has(name)) {
    r_.Optional(name);
    return;
  }
  *v = r_.OptionalNumber(name, meta.range);
}

void ConfigReader::Visit(const char* name, std::vector<double>* v,
                         const FieldMeta& meta) {
  const ListShape& shape = meta.shape;
  const std::string m = std::to_string(shape.size);
  switch (shape.kind) {
    case ListShape::kAny:
      *v = r_.NumberArray(name, *v, std::nullopt, meta.range);
      break;
    case ListShape::kExactly:
      if (!r_.Has(name) && v->size() != shape.size) {
        r_.Fail(name, "expected " + m + " numbers (the default has " +
                          std::to_string(v->size()) + ")");
      }
      *v = r_.NumberArray(name, *v, shape.size, meta.range);
      break;
    case ListShape::kPerJoint: {
      const Json* j = r_.Optional(name);
      if (j == nullptr) {
        if (v->size() == 1 && shape.size != 1) {
          *v = std::vector<double>(shape.size, (*v)[0]);
        } else if (v->size() != shape.size) {
          r_.Fail(name, "expected " + m +
                            " numbers, one per joint (the default has " +
                            std::to_string(v->size()) + ")");
        }
        break;
      }
      if (j->is_number()) {
        double x = JsonReader::AsNumber(*j, r_.file(), r_.PathOf(name));
        JsonReader::CheckRange(x, meta.range, r_.file(), r_.PathOf(name));
        *v = std::vector<double>(shape.size, x);
        break;
      }
      if (j->is_object()) {
        *v = ReadPerJointObject(r_, name, *j, *v, meta);
        break;
      }
      if (!j->is_array()) {
        r_.Fail(name, "expected a number, an array of " + m +
                          " numbers or an object by joint, got " +
                          DescribeJson(*j));
      }
      *v = r_.NumberArray(name, {}, shape.size, meta.range);
      break;
    }
    case ListShape::kEmptyOrExactly:
      *v = r_.NumberArray(name, *v, std::nullopt, meta.range);
      if (!v->empty() && v->size() != shape.size) {
        r_.Fail(name, "expected " + m +
                          " entries (one per joint) or [] for the default, "
                          "got " +
                          std::to_string(v->size()));
      }
      break;
  }
  if (meta.nonempty && v->empty()) {
    r_.Fail(name, "expected at least one entry");
  }
}

void ConfigReader::Visit(const char* name, std::vector<std::string>* v,
                         const FieldMeta& meta) {
  *v = r_.StringArray(name, *v);
  if (meta.shape.kind == ListShape::kExactly && v->size() != meta.shape.size) {
    r_.Fail(name, "expected " + std::to_string(meta.shape.size) +
                      " entries (one per joint), got " +
                      std::to_string(v->size()));
  }
  if (!meta.choices.empty()) {
    for (size_t i = 0; i < v->size(); ++i) {
      bool ok = false;
      for (const auto& c : meta.choices) ok = ok || c == (*v)[i];
      if (!ok) {
        r_.Fail(std::string(name) + "." + std::to_string(i),
                "expected one of " + JoinChoices(meta.choices) + ", got " +
                    QuoteForMessage((*v)[i], '"'));
      }
    }
  }
  if (meta.nonempty && v->empty()) {
    r_.Fail(name, "expected at least one entry");
  }
}

void ConfigReader::Visit(const char* name,
                         std::vector<std::optional<double>>* v,
                         const FieldMeta& meta) {
  const size_t n = meta.shape.kind == ListShape::kAny ? 0 : meta.shape.size;
  const Json* j = r_.Optional(name);
  if (j == nullptr) {
    if (meta.shape.kind != ListShape::kAny) v->resize(n);
    return;
  }
  if (!j->is_array() ||
      (meta.shape.kind != ListShape::kAny && j->size() != n)) {
    r_.Fail(name, "expected " + std::to_string(n) +
                      " entries (null = none), got " + DescribeJson(*j));
  }
  v->assign(j->size(), std::nullopt);
  for (size_t i = 0; i < j->size(); ++i) {
    if ((*j)[i].is_null()) continue;
    std::string path = JoinPath(r_.PathOf(name), std::to_string(i));
    double x = JsonReader::AsNumber((*j)[i], r_.file(), path);
    JsonReader::CheckRange(x, meta.range, r_.file(), path);
    (*v)[i] = x;
  }
}

void ConfigReader::Visit(const char* name, Json* v, const FieldMeta& meta) {
  CheckRequired(r_, name, meta);
  if (const Json* j = r_.Optional(name)) *v = *j;
}

void ConfigReader::Visit(const char* name, std::optional<int>* v,
                         const FieldMeta& meta) {
  const Json* j = r_.Optional(name);
  if (j == nullptr) return;
  if (j->is_null()) {
    v->reset();
    return;
  }
  *v = r_.Int(name, 0, meta.range);
}

void ConfigReader::VisitStringOrNumber(const char* name, std::string* text,
                                       std::optional<double>* number,
                                       const FieldMeta& meta) {
  CheckRequired(r_, name, meta);
  const Json* j = r_.Optional(name);
  if (j == nullptr) return;
  if (j->is_string()) {
    *text = j->get<std::string>();
    number->reset();
  } else if (j->is_number()) {
    *number = JsonReader::AsNumber(*j, r_.file(), r_.PathOf(name));
    text->clear();
  } else {
    r_.Fail(name, "expected a trace column name or a number, got " +
                      DescribeJson(*j));
  }
}

// ------------------------------------------------------------------ writer

void ConfigWriter::Visit(const char* name, const std::vector<double>* v,
                         const FieldMeta& meta) {
  json_[name] = NumbersToJson(*v, meta.shape);
}

void ConfigWriter::Visit(const char* name,
                         const std::vector<std::optional<double>>* v,
                         const FieldMeta&) {
  json_[name] = OptionalsToJson(*v);
}

// -------------------------------------------------------------- documenter

void ConfigDocumenter::Add(const char* name, const char* type,
                           const FieldMeta& meta, Json default_value) {
  FieldDoc f;
  f.name = name;
  f.type = type;
  f.unit = meta.unit;
  f.range = meta.choices.empty() ? RangeText(meta.range)
                                 : "one of " + JoinChoices(meta.choices);
  std::string shape = ShapeText(meta.shape);
  if (!shape.empty()) f.range += (f.range.empty() ? "" : "; ") + shape;
  if (meta.nonempty) f.range += f.range.empty() ? "non-empty" : "; non-empty";
  if (meta.required) f.range += f.range.empty() ? "required" : "; required";
  f.doc = meta.doc;
  f.default_value = std::move(default_value);
  f.file = meta.file;
  fields_.push_back(std::move(f));
}

void ConfigDocumenter::Visit(const char* name, const double* v,
                             const FieldMeta& meta) {
  Add(name, "number", meta, *v);
}
void ConfigDocumenter::Visit(const char* name, const int* v,
                             const FieldMeta& meta) {
  Add(name, "integer", meta, *v);
}
void ConfigDocumenter::Visit(const char* name, const bool* v,
                             const FieldMeta& meta) {
  Add(name, "boolean", meta, *v);
}
void ConfigDocumenter::Visit(const char* name, const std::string* v,
                             const FieldMeta& meta) {
  Add(name, "string", meta, *v);
}
void ConfigDocumenter::Visit(const char* name, const std::optional<double>* v,
                             const FieldMeta& meta) {
  Add(name, "number or null", meta, *v ? Json(**v) : Json(nullptr));
}
void ConfigDocumenter::Visit(const char* name, const std::vector<double>* v,
                             const FieldMeta& meta) {
  Add(name,
      meta.shape.kind == ListShape::kPerJoint ? "number or number list"
                                              : "number list",
      meta, NumbersToJson(*v, meta.shape));
}
void ConfigDocumenter::Visit(const char* name,
                             const std::vector<std::string>* v,
                             const FieldMeta& meta) {
  Add(name, "string list", meta, *v);
}
void ConfigDocumenter::Visit(const char* name,
                             const std::vector<std::optional<double>>* v,
                             const FieldMeta& meta) {
  Add(name, "list of numbers or nulls", meta, OptionalsToJson(*v));
}
void ConfigDocumenter::Visit(const char* name, const Json* v,
                             const FieldMeta& meta) {
  Add(name, "JSON value", meta, *v);
}
void ConfigDocumenter::Visit(const char* name, const std::optional<int>* v,
                             const FieldMeta& meta) {
  Add(name, "integer or null", meta, *v ? Json(**v) : Json(nullptr));
}
void ConfigDocumenter::VisitStringOrNumber(const char* name,
                                           const std::string* text,
                                           const std::optional<double>* number,
                                           const FieldMeta& meta) {
  Add(name, "string or number", meta, *number ? Json(**number) : Json(*text));
}

}  // namespace ortholab

// ------------------------------------------------------------------ schema

namespace ortholab {

Json ConfigSchema::NumberSchema(const Range& r) {
  Json s = {{"type", "number"}};
  if (std::isfinite(r.min))
    s[r.min_exclusive ? "exclusiveMinimum" : "minimum"] = r.min;
  if (std::isfinite(r.max)) s["maximum"] = r.max;
  return s;
}

Json ConfigSchema::NumberListSchema(const Range& range) {
  return Json{{"type", "array"}, {"items", NumberSchema(range)}};
}

Json ConfigSchema::json() const {
  Json s = {{"type", "object"},
            {"properties", properties_},
            {"additionalProperties", false}};
  if (!required_.empty()) s["required"] = required_;
  return s;
}

Json ConfigSchema::Discriminated(const Json& values) const {
  Json s = json();
  if (!discriminator_.empty() && values.contains(discriminator_)) {
    Json& p = s["properties"][discriminator_];
    p.erase("enum");
    p["const"] = values[discriminator_];
  }
  return s;
}

void ConfigSchema::Add(const char* name, Json schema, const FieldMeta& meta,
                       Json default_value) {
  if (!meta.doc.empty()) schema["description"] = meta.doc;
  if (!meta.unit.empty()) schema["x-unit"] = meta.unit;
  if (!default_value.is_null() && !meta.required)
    schema["default"] = std::move(default_value);
  if (meta.required) required_.push_back(name);
  if (discriminator_.empty() && schema.contains("enum") &&
      schema["type"] == "string")
    discriminator_ = name;
  properties_[name] = std::move(schema);
}

void ConfigSchema::Visit(const char* name, const double* v,
                         const FieldMeta& meta) {
  Add(name, NumberSchema(meta.range), meta, *v);
}
void ConfigSchema::Visit(const char* name, const int* v,
                         const FieldMeta& meta) {
  Json s = NumberSchema(meta.range);
  s["type"] = "integer";
  Add(name, std::move(s), meta, *v);
}
void ConfigSchema::Visit(const char* name, const bool* v,
                         const FieldMeta& meta) {
  Add(name, Json{{"type", "boolean"}}, meta, *v);
}
void ConfigSchema::Visit(const char* name, const std::string* v,
                         const FieldMeta& meta) {
  Json s = {{"type", "string"}};
  if (!meta.choices.empty()) s["enum"] = meta.choices;
  if (meta.nonempty) s["minLength"] = 1;
  Add(name, std::move(s), meta, *v);
}
void ConfigSchema::Visit(const char* name, const std::optional<double>* v,
                         const FieldMeta& meta) {
  Json s = NumberSchema(meta.range);
  s["type"] = {"number", "null"};
  Add(name, std::move(s), meta, *v ? Json(**v) : Json(nullptr));
}
void ConfigSchema::Visit(const char* name, const std::vector<double>* v,
                         const FieldMeta& meta) {
  Json list = NumberListSchema(meta.range);
  if (meta.nonempty) list["minItems"] = 1;
  if (meta.shape.kind != ListShape::kPerJoint) {
    Add(name, std::move(list), meta, Json(*v));
    return;
  }
  // One number for every joint, one each, or an object by joint.
  const Json number = NumberSchema(meta.range);
  const Json by_joint = {
      {"type", "object"},
      {"properties", {{"*", Json{{"anyOf", {number, list}}}}}},
      {"additionalProperties", number}};
  Add(name, Json{{"anyOf", {number, list, by_joint}}}, meta,
      NumbersToJson(*v, meta.shape));
}
void ConfigSchema::Visit(const char* name, const std::vector<std::string>* v,
                         const FieldMeta& meta) {
  Json item = {{"type", "string"}};
  if (!meta.choices.empty()) item["enum"] = meta.choices;
  Json s = {{"type", "array"}, {"items", item}};
  if (meta.nonempty) s["minItems"] = 1;
  Add(name, std::move(s), meta, *v);
}
void ConfigSchema::Visit(const char* name,
                         const std::vector<std::optional<double>>* v,
                         const FieldMeta& meta) {
  Json item = NumberSchema(meta.range);
  item["type"] = {"number", "null"};
  Add(name, Json{{"type", "array"}, {"items", item}}, meta,
      OptionalsToJson(*v));
}
void ConfigSchema::Visit(const char* name, const Json* v,
                         const FieldMeta& meta) {
  Add(name, Json::object(), meta, *v);
}
void ConfigSchema::Visit(const char* name, const std::optional<int>* v,
                         const FieldMeta& meta) {
  Json s = NumberSchema(meta.range);
  s["type"] = {"integer", "null"};
  Add(name, std::move(s), meta, *v ? Json(**v) : Json(nullptr));
}
void ConfigSchema::VisitStringOrNumber(const char* name,
                                       const std::string* text,
                                       const std::optional<double>* number,
                                       const FieldMeta& meta) {
  Add(name, Json{{"type", {"string", "number"}}}, meta,
      *number ? Json(**number) : Json(*text));
}

}  // namespace ortholab
