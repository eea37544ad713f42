// Configs as structs with defaults and one field list, in the manner of
// Drake's Serialize(Archive*): a config declares each field once, with its
// unit, range and doc, and that list drives reading (with the checks and
// the error messages), writing the resolved spec, and the documentation
// that `ortholab controllers TYPE` prints.
//
//   struct PiForceConfig {
//     double kp = 1e-4;  // m/N
//     std::string force_signal = "force";
//     template <class Archive>
//     void Serialize(Archive* a) {
//       a->Visit(ORTHOLAB_NVP(kp), {"m/N", "proportional gain",
//                                   Range::NonNegative()});
//       a->Visit(ORTHOLAB_NVP(force_signal), {"", "measured force channel"});
//     }
//   };
//
// Cross-field checks go in an optional `void Validate(JsonReader& r) const`
// (called after reading; fail with r.Fail(key, message)), or in
// a->OnRead(f) between two Visits: the reader calls f(JsonReader&) there,
// once the fields above it are read (a check in declaration order, a
// default that follows an earlier field); the writer and the documenter
// skip it. Neither may touch anything outside the struct (files, plugins):
// that is the resolve step's job, after reading.
//
// Field kinds beyond numbers, strings and lists of them: a nested config
// (a struct with Serialize), a list of them (std::vector<T>, each entry
// read from a copy of `prototype` when one is given), an optional one
// (std::optional<T>: absent or null is none), an optional index
// (std::optional<int>), a fixed array of numbers, a value that is a trace
// column or a number (VisitStringOrNumber), one entry or a list of them
// (VisitOneOrList), and a custom value (a type with
// ReadJson(const Json&, file, path) and ToJson()).
#pragma once

#include <ortholab/error.h>
#include <ortholab/export.h>
#include <ortholab/json_reader.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace ortholab {

// How a list of numbers is read.
struct ListShape {
  enum Kind {
    kAny,       // an array of any length
    kExactly,   // an array of `size` numbers
    kPerJoint,  // one number for all `size` entries or an array of `size`;
                // written back as one number when all entries are equal
    kEmptyOrExactly,  // [] (the documented default) or `size` numbers
  };
  Kind kind = kAny;
  size_t size = 0;
  // kPerJoint: the joints' names, so an entry can be given by name as well
  // as by index ({"*": 40, "joint3": 100, "1": 20}: see ConfigReader).
  std::vector<std::string> names = {};
  // kPerJoint: written back as one number when all entries are equal.
  bool collapse = true;
  static ListShape Any() { return {kAny, 0}; }
  static ListShape Exactly(size_t n) { return {kExactly, n}; }
  static ListShape PerJoint(size_t m) { return {kPerJoint, m}; }
  static ListShape PerJoint(const std::vector<std::string>& joints) {
    return {kPerJoint, joints.size(), joints};
  }
  static ListShape EmptyOr(size_t m) { return {kEmptyOrExactly, m}; }
  // Always written back as a list (a resolved spec that stays as it was).
  ListShape KeepList() const {
    ListShape s = *this;
    s.collapse = false;
    return s;
  }
};

// What a field is: its unit ("" when it has none), a one-line doc, the
// range of each number, and for strings the allowed values.
struct FieldMeta {
  std::string unit;
  std::string doc;
  Range range = {};
  ListShape shape = {};
  std::vector<std::string> choices = {};  // strings: the allowed values
  bool nonempty = false;                  // lists: at least one entry
  // The key must be present (no default is written for it to fall back on).
  bool required = false;
  // Strings: the path of a file the controller reads (resolved like the
  // spec's `model`, ResolveControllerModelPath); its content is part of the
  // run's identity, so a changed file reruns a resumed sweep.
  bool file = false;

  // Copies with one more property, for field lists:
  // {"s", "doc"}.Require(), {"", "doc"}.Choices({"a", "b"}).
  FieldMeta Require() const {
    FieldMeta m = *this;
    m.required = true;
    return m;
  }
  FieldMeta Choices(std::vector<std::string> c) const {
    FieldMeta m = *this;
    m.choices = std::move(c);
    return m;
  }
  FieldMeta Shape(ListShape s) const {
    FieldMeta m = *this;
    m.shape = s;
    return m;
  }
};

// One documented field: what `ortholab controllers TYPE` prints.
struct FieldDoc {
  std::string name;
  std::string type;  // number, integer, boolean, string, number list, ...
  std::string unit;
  std::string range;  // "> 0", "[1, 1000]", "one of riccati, alglib", ""
  std::string doc;
  Json default_value;
  bool file = false;  // FieldMeta::file
};

// Text of a range as the field docs show it ("" for an unbounded one).
ORTHOLAB_API std::string RangeText(const Range& range);

// A field's name and address: a->Visit(ORTHOLAB_NVP(kd), meta).
#define ORTHOLAB_NVP(field) #field, &(field)

// Reads fields from a JSON object; every check the meta describes is made,
// and errors name the file and the dotted path.
class ORTHOLAB_API ConfigReader {
 public:
  explicit ConfigReader(JsonReader& reader) : r_(reader) {}
  JsonReader& reader() { return r_; }

  void Visit(const char* name, double* v, const FieldMeta& meta = {});
  void Visit(const char* name, int* v, const FieldMeta& meta = {});
  void Visit(const char* name, bool* v, const FieldMeta& meta = {});
  void Visit(const char* name, std::string* v, const FieldMeta& meta = {});
  void Visit(const char* name, std::optional<double>* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, std::vector<double>* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, std::vector<std::string>* v,
             const FieldMeta& meta = {});
  // null entries are "none"; meta.shape.size entries when kExactly.
  void Visit(const char* name, std::vector<std::optional<double>>* v,
             const FieldMeta& meta = {});
  // A raw JSON value kept as it is; absent keeps the default.
  void Visit(const char* name, Json* v, const FieldMeta& meta = {});
  // null or absent: none.
  void Visit(const char* name, std::optional<int>* v,
             const FieldMeta& meta = {});
  template <size_t N>
  void Visit(const char* name, std::array<double, N>* v,
             const FieldMeta& meta = {}) {
    std::vector<double> x(v->begin(), v->end());
    x = r_.NumberArray(name, x, N, meta.range);
    std::copy(x.begin(), x.end(), v->begin());
  }
  // A trace column (a string) or a constant (a number): one of the two is
  // set.
  void VisitStringOrNumber(const char* name, std::string* text,
                           std::optional<double>* number,
                           const FieldMeta& meta = {});
  // A nested config as a JSON object of its own.
  template <class T>
  auto Visit(const char* name, T* v, const FieldMeta& meta = {})
      -> decltype(v->Serialize(this), void()) {
    if (!r_.Has(name)) {
      if (meta.required) r_.Required(name);
      r_.Optional(name);
      return;
    }
    JsonReader sub = r_.Object(name);
    ReadNested(sub, v);
  }
  template <class T>
  auto Visit(const char* name, std::optional<T>* v, const FieldMeta& = {})
      -> decltype(std::declval<T*>()->Serialize(this), void()) {
    const Json* j = r_.Optional(name);
    if (j == nullptr || j->is_null()) {
      v->reset();
      return;
    }
    JsonReader sub(*j, r_.file(), r_.PathOf(name));
    T t;
    ReadNested(sub, &t);
    *v = std::move(t);
  }
  // A list of nested configs; each entry starts from `prototype` (or T()).
  template <class T>
  auto Visit(const char* name, std::vector<T>* v, const FieldMeta& meta = {},
             const T* prototype = nullptr)
      -> decltype(std::declval<T*>()->Serialize(this), void()) {
    const Json* j = r_.Optional(name);
    if (j == nullptr) {
      if (meta.required) r_.Required(name);
      return;
    }
    ReadList(*j, r_.PathOf(name), meta, v, prototype);
  }
  // One entry (an object) or a list of them; `is_list` records which.
  template <class T>
  void VisitOneOrList(const char* name, std::vector<T>* v, bool* is_list,
                      const FieldMeta& meta = {}) {
    const Json* j = r_.Optional(name);
    if (j == nullptr) {
      if (meta.required) r_.Required(name);
      return;
    }
    *is_list = j->is_array();
    if (*is_list) {
      ReadList(*j, r_.PathOf(name), meta, v, static_cast<const T*>(nullptr));
      return;
    }
    JsonReader sub(*j, r_.file(), r_.PathOf(name));
    v->assign(1, T());
    ReadNested(sub, &v->front());
  }
  // A custom value: T::ReadJson(json, file, path) reads it whole.
  template <class T>
  auto Visit(const char* name, T* v, const FieldMeta& meta = {})
      -> decltype(v->ReadJson(std::declval<const Json&>(), std::string(),
                              std::string()),
                  void()) {
    const Json* j = meta.required ? &r_.Required(name) : r_.Optional(name);
    if (j != nullptr) v->ReadJson(*j, r_.file(), r_.PathOf(name));
  }
  // A config whose fields sit at this level (shared fields of a family).
  template <class T>
  void Inline(T* v) {
    v->Serialize(this);
  }
  // Runs f(reader()) now: the fields visited so far are read.
  template <class F>
  void OnRead(F&& f) {
    f(r_);
  }

  // Reads T's fields from `sub`, runs its Validate, rejects unknown keys.
  template <class T>
  static void ReadNested(JsonReader& sub, T* v);

 private:
  template <class T>
  void ReadList(const Json& j, const std::string& path, const FieldMeta& meta,
                std::vector<T>* v, const T* prototype) {
    if (!j.is_array()) {
      throw InputError(r_.file(), path,
                       "expected an array, got " + DescribeJson(j));
    }
    if (meta.shape.kind == ListShape::kExactly && j.size() != meta.shape.size) {
      throw InputError(r_.file(), path,
                       "expected " + std::to_string(meta.shape.size) +
                           " entries, got " + DescribeJson(j));
    }
    if (meta.nonempty && j.empty()) {
      throw InputError(r_.file(), path, "expected at least one entry");
    }
    v->clear();
    for (size_t i = 0; i < j.size(); ++i) {
      JsonReader sub(j[i], r_.file(), JoinPath(path, std::to_string(i)));
      v->push_back(prototype != nullptr ? *prototype : T());
      ReadNested(sub, &v->back());
    }
  }

  JsonReader& r_;
};

// Writes fields into a JSON object (the resolved spec).
class ORTHOLAB_API ConfigWriter {
 public:
  const Json& json() const { return json_; }

  void Visit(const char* name, const double* v, const FieldMeta& = {}) {
    json_[name] = *v;
  }
  void Visit(const char* name, const int* v, const FieldMeta& = {}) {
    json_[name] = *v;
  }
  void Visit(const char* name, const bool* v, const FieldMeta& = {}) {
    json_[name] = *v;
  }
  void Visit(const char* name, const std::string* v, const FieldMeta& = {}) {
    json_[name] = *v;
  }
  void Visit(const char* name, const std::optional<double>* v,
             const FieldMeta& = {}) {
    json_[name] = *v ? Json(**v) : Json(nullptr);
  }
  void Visit(const char* name, const std::vector<double>* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, const std::vector<std::string>* v,
             const FieldMeta& = {}) {
    json_[name] = *v;
  }
  void Visit(const char* name, const std::vector<std::optional<double>>* v,
             const FieldMeta& = {});
  void Visit(const char* name, const Json* v, const FieldMeta& = {}) {
    json_[name] = *v;
  }
  void Visit(const char* name, const std::optional<int>* v,
             const FieldMeta& = {}) {
    json_[name] = *v ? Json(**v) : Json(nullptr);
  }
  template <size_t N>
  void Visit(const char* name, const std::array<double, N>* v,
             const FieldMeta& = {}) {
    json_[name] = *v;
  }
  void VisitStringOrNumber(const char* name, const std::string* text,
                           const std::optional<double>* number,
                           const FieldMeta& = {}) {
    json_[name] = *number ? Json(**number) : Json(*text);
  }
  template <class T>
  auto Visit(const char* name, const T* v, const FieldMeta& = {})
      -> decltype(const_cast<T*>(v)->Serialize(this), void()) {
    json_[name] = Write(*v);
  }
  template <class T>
  auto Visit(const char* name, const std::optional<T>* v, const FieldMeta& = {})
      -> decltype(std::declval<T*>()->Serialize(this), void()) {
    json_[name] = *v ? Write(**v) : Json(nullptr);
  }
  template <class T>
  auto Visit(const char* name, const std::vector<T>* v, const FieldMeta& = {},
             const T* = nullptr)
      -> decltype(std::declval<T*>()->Serialize(this), void()) {
    json_[name] = WriteList(*v);
  }
  template <class T>
  void VisitOneOrList(const char* name, const std::vector<T>* v,
                      const bool* is_list, const FieldMeta& = {}) {
    json_[name] = *is_list || v->empty() ? WriteList(*v) : Write(v->front());
  }
  template <class T>
  auto Visit(const char* name, const T* v, const FieldMeta& = {})
      -> decltype(v->ToJson(),
                  std::declval<T&>().ReadJson(std::declval<const Json&>(),
                                              std::string(), std::string()),
                  void()) {
    json_[name] = v->ToJson();
  }
  template <class T>
  void Inline(const T* v) {
    const_cast<T*>(v)->Serialize(this);
  }
  template <class F>
  void OnRead(F&&) {}

 private:
  template <class T>
  static Json Write(const T& v) {
    ConfigWriter nested;
    const_cast<T&>(v).Serialize(&nested);
    return nested.json();
  }
  template <class T>
  static Json WriteList(const std::vector<T>& v) {
    Json list = Json::array();
    for (const T& t : v) list.push_back(Write(t));
    return list;
  }
  Json json_ = Json::object();
};

// Lists the fields with their defaults (the values of the struct visited).
class ORTHOLAB_API ConfigDocumenter {
 public:
  const std::vector<FieldDoc>& fields() const { return fields_; }

  void Visit(const char* name, const double* v, const FieldMeta& meta = {});
  void Visit(const char* name, const int* v, const FieldMeta& meta = {});
  void Visit(const char* name, const bool* v, const FieldMeta& meta = {});
  void Visit(const char* name, const std::string* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, const std::optional<double>* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, const std::vector<double>* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, const std::vector<std::string>* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, const std::vector<std::optional<double>>* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, const Json* v, const FieldMeta& meta = {});
  void Visit(const char* name, const std::optional<int>* v,
             const FieldMeta& meta = {});
  template <size_t N>
  void Visit(const char* name, const std::array<double, N>* v,
             const FieldMeta& meta = {}) {
    Add(name, "number list", meta, Json(*v));
  }
  void VisitStringOrNumber(const char* name, const std::string* text,
                           const std::optional<double>* number,
                           const FieldMeta& meta = {});
  // A nested config is documented as "name.field", a list's entries as
  // "name[].field".
  template <class T>
  auto Visit(const char* name, const T* v, const FieldMeta& = {})
      -> decltype(const_cast<T*>(v)->Serialize(this), void()) {
    Nest(std::string(name), *v);
  }
  template <class T>
  auto Visit(const char* name, const std::optional<T>* v,
             const FieldMeta& meta = {})
      -> decltype(std::declval<T*>()->Serialize(this), void()) {
    Add(name, "object or null", meta, Json(nullptr));
    Nest(std::string(name), v->value_or(T()));
  }
  template <class T>
  auto Visit(const char* name, const std::vector<T>* v,
             const FieldMeta& meta = {}, const T* prototype = nullptr)
      -> decltype(std::declval<T*>()->Serialize(this), void()) {
    Add(name, "list", meta, Json::array());
    Nest(std::string(name) + "[]", prototype != nullptr ? *prototype : T());
    (void)v;
  }
  template <class T>
  void VisitOneOrList(const char* name, const std::vector<T>* v,
                      const bool* is_list, const FieldMeta& meta = {}) {
    Add(name, "object or list", meta, Json::array());
    Nest(std::string(name) + "[]", T());
    (void)v;
    (void)is_list;
  }
  template <class T>
  auto Visit(const char* name, const T* v, const FieldMeta& meta = {})
      -> decltype(v->ToJson(),
                  std::declval<T&>().ReadJson(std::declval<const Json&>(),
                                              std::string(), std::string()),
                  void()) {
    Add(name, "object", meta, v->ToJson());
  }
  template <class T>
  void Inline(const T* v) {
    const_cast<T*>(v)->Serialize(this);
  }
  template <class F>
  void OnRead(F&&) {}

 private:
  template <class T>
  void Nest(const std::string& prefix, const T& v) {
    ConfigDocumenter nested;
    const_cast<T&>(v).Serialize(&nested);
    for (FieldDoc f : nested.fields()) {
      f.name = prefix + "." + f.name;
      fields_.push_back(std::move(f));
    }
  }
  void Add(const char* name, const char* type, const FieldMeta& meta,
           Json default_value);
  std::vector<FieldDoc> fields_;
};

namespace internal {
template <class T, class = void>
struct HasSchemaVariants : std::false_type {};
template <class T>
struct HasSchemaVariants<T, decltype(T::SchemaVariants(), void())>
    : std::true_type {};
template <class T, class = void>
struct HasJsonSchema : std::false_type {};
template <class T>
struct HasJsonSchema<T, decltype(T::JsonSchema(), void())> : std::true_type {};
}  // namespace internal

// Writes a JSON Schema (draft 2020-12) of the fields: each key with its
// type, range (minimum, exclusiveMinimum, maximum), choices (enum), doc
// (description), unit ("x-unit") and default; required keys; no other key
// (additionalProperties false). A struct whose fields depend on one of them
// (a signal's `type`) gives its variants in
// `static std::vector<T> SchemaVariants()`: the schema is their anyOf, the
// first field with choices fixed to each variant's value. A custom value
// gives its schema in `static Json JsonSchema()` (else any value). What a
// schema cannot say (cross-field checks, OnRead, list lengths that follow
// another field) stays the reader's.
class ORTHOLAB_API ConfigSchema {
 public:
  // The object schema of the fields visited so far.
  Json json() const;

  void Visit(const char* name, const double* v, const FieldMeta& meta = {});
  void Visit(const char* name, const int* v, const FieldMeta& meta = {});
  void Visit(const char* name, const bool* v, const FieldMeta& meta = {});
  void Visit(const char* name, const std::string* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, const std::optional<double>* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, const std::vector<double>* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, const std::vector<std::string>* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, const std::vector<std::optional<double>>* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, const Json* v, const FieldMeta& meta = {});
  void Visit(const char* name, const std::optional<int>* v,
             const FieldMeta& meta = {});
  template <size_t N>
  void Visit(const char* name, const std::array<double, N>* v,
             const FieldMeta& meta = {}) {
    Json s = NumberListSchema(meta.range);
    s["minItems"] = N;
    s["maxItems"] = N;
    Add(name, std::move(s), meta, Json(*v));
  }
  void VisitStringOrNumber(const char* name, const std::string* text,
                           const std::optional<double>* number,
                           const FieldMeta& meta = {});
  template <class T>
  auto Visit(const char* name, const T* v, const FieldMeta& meta = {})
      -> decltype(const_cast<T*>(v)->Serialize(this), void()) {
    Add(name, Of(*v), meta, nullptr);
  }
  template <class T>
  auto Visit(const char* name, const std::optional<T>* v,
             const FieldMeta& meta = {})
      -> decltype(std::declval<T*>()->Serialize(this), void()) {
    (void)v;
    Add(name, Json{{"anyOf", {Of(T()), Json{{"type", "null"}}}}}, meta,
        nullptr);
  }
  template <class T>
  auto Visit(const char* name, const std::vector<T>* v,
             const FieldMeta& meta = {}, const T* prototype = nullptr)
      -> decltype(std::declval<T*>()->Serialize(this), void()) {
    (void)v;
    Json s = {{"type", "array"},
              {"items", Of(prototype != nullptr ? *prototype : T())}};
    if (meta.nonempty) s["minItems"] = 1;
    Add(name, std::move(s), meta, nullptr);
  }
  template <class T>
  void VisitOneOrList(const char* name, const std::vector<T>* v,
                      const bool* is_list, const FieldMeta& meta = {}) {
    (void)v;
    (void)is_list;
    const Json one = Of(T());
    Add(name, Json{{"anyOf", {one, Json{{"type", "array"}, {"items", one}}}}},
        meta, nullptr);
  }
  template <class T>
  auto Visit(const char* name, const T* v, const FieldMeta& meta = {})
      -> decltype(v->ToJson(),
                  std::declval<T&>().ReadJson(std::declval<const Json&>(),
                                              std::string(), std::string()),
                  void()) {
    (void)v;
    if constexpr (internal::HasJsonSchema<T>::value) {
      Add(name, T::JsonSchema(), meta, nullptr);
    } else {
      Add(name, Json::object(), meta, nullptr);
    }
  }
  template <class T>
  void Inline(const T* v) {
    const_cast<T*>(v)->Serialize(this);
  }
  template <class F>
  void OnRead(F&&) {}

  // The object schema of T (its variants' anyOf when it has some).
  template <class T>
  static Json Of(const T& v) {
    if constexpr (internal::HasSchemaVariants<T>::value) {
      Json any = Json::array();
      for (const T& variant : T::SchemaVariants()) {
        ConfigSchema nested;
        const_cast<T&>(variant).Serialize(&nested);
        ConfigWriter values;
        const_cast<T&>(variant).Serialize(&values);
        any.push_back(nested.Discriminated(values.json()));
      }
      (void)v;
      return Json{{"anyOf", any}};
    } else {
      ConfigSchema nested;
      const_cast<T&>(v).Serialize(&nested);
      return nested.json();
    }
  }
  // {"type": "array", "items": a number in `range`}.
  static Json NumberListSchema(const Range& range);
  // A number in `range`.
  static Json NumberSchema(const Range& range);

 private:
  void Add(const char* name, Json schema, const FieldMeta& meta,
           Json default_value);
  // json() with the first field that has an enum fixed to its value in
  // `values`.
  Json Discriminated(const Json& values) const;
  Json properties_ = Json::object();
  std::vector<std::string> required_;
  std::string discriminator_;
};

// The JSON Schema of a config's fields (ConfigSchema).
template <class Config>
Json ConfigJsonSchema() {
  return ConfigSchema::Of(Config());
}

namespace internal {
template <class T, class = void>
struct HasValidate : std::false_type {};
template <class T>
struct HasValidate<T, decltype(std::declval<const T&>().Validate(
                                   std::declval<JsonReader&>()),
                               void())> : std::true_type {};
}  // namespace internal

template <class T>
void ConfigReader::ReadNested(JsonReader& sub, T* v) {
  ConfigReader nested(sub);
  v->Serialize(&nested);
  if constexpr (internal::HasValidate<T>::value) v->Validate(sub);
  sub.Finish();
}

// Reads a config from `r` (its defaults where a key is absent), then runs
// its Validate. Does not call r.Finish(): the caller may read more keys.
template <class Config>
Config ReadConfig(JsonReader& r) {
  Config c;
  ConfigReader archive(r);
  c.Serialize(&archive);
  if constexpr (internal::HasValidate<Config>::value) c.Validate(r);
  return c;
}

// The config as JSON, every field present.
template <class Config>
Json WriteConfig(const Config& c) {
  ConfigWriter archive;
  archive.Inline(&c);
  return archive.json();
}

// The fields of a config with their defaults.
template <class Config>
std::vector<FieldDoc> DescribeConfig() {
  Config c;
  ConfigDocumenter archive;
  archive.Inline(&c);
  return archive.fields();
}

}  // namespace ortholab
