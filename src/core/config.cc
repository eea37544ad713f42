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
  if (shape.kind == ListShape::kPerJoint && !v.empty()) {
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
      if (!j->is_array()) {
        r_.Fail(name, "expected a number or an array of " + m +
                          " numbers, got " + DescribeJson(*j));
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
