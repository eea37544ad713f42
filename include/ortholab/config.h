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
// skip it.
#pragma once

#include <ortholab/export.h>
#include <ortholab/json_reader.h>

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
  static ListShape Any() { return {kAny, 0}; }
  static ListShape Exactly(size_t n) { return {kExactly, n}; }
  static ListShape PerJoint(size_t m) { return {kPerJoint, m}; }
  static ListShape EmptyOr(size_t m) { return {kEmptyOrExactly, m}; }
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
  // Strings and lists: left out of the written config while empty (an
  // optional field that leaves resolved specs without it as they were).
  bool omit_when_empty = false;
  // Strings: the path of a file the controller reads (resolved like the
  // spec's `model`, ResolveControllerModelPath); its content is part of the
  // run's identity, so a changed file reruns a resumed sweep.
  bool file = false;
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
  // A raw JSON value kept as it is (a nested controller spec, say); absent
  // keeps the default.
  void Visit(const char* name, Json* v, const FieldMeta& meta = {});
  // A nested config as a JSON object of its own.
  template <class T>
  auto Visit(const char* name, T* v, const FieldMeta& = {})
      -> decltype(v->Serialize(this), void()) {
    if (!r_.Has(name)) {
      r_.Optional(name);
      return;
    }
    JsonReader sub = r_.Object(name);
    ConfigReader nested(sub);
    v->Serialize(&nested);
    sub.Finish();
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

 private:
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
  void Visit(const char* name, const std::string* v,
             const FieldMeta& meta = {}) {
    if (!(meta.omit_when_empty && v->empty())) json_[name] = *v;
  }
  void Visit(const char* name, const std::optional<double>* v,
             const FieldMeta& = {}) {
    json_[name] = *v ? Json(**v) : Json(nullptr);
  }
  void Visit(const char* name, const std::vector<double>* v,
             const FieldMeta& meta = {});
  void Visit(const char* name, const std::vector<std::string>* v,
             const FieldMeta& meta = {}) {
    if (!(meta.omit_when_empty && v->empty())) json_[name] = *v;
  }
  void Visit(const char* name, const std::vector<std::optional<double>>* v,
             const FieldMeta& = {});
  void Visit(const char* name, const Json* v, const FieldMeta& = {}) {
    json_[name] = *v;
  }
  template <class T>
  auto Visit(const char* name, const T* v, const FieldMeta& = {})
      -> decltype(const_cast<T*>(v)->Serialize(this), void()) {
    ConfigWriter nested;
    const_cast<T*>(v)->Serialize(&nested);
    json_[name] = nested.json();
  }
  template <class T>
  void Inline(const T* v) {
    const_cast<T*>(v)->Serialize(this);
  }
  template <class F>
  void OnRead(F&&) {}

 private:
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
  // A nested config is documented as "name.field".
  template <class T>
  auto Visit(const char* name, const T* v, const FieldMeta& = {})
      -> decltype(const_cast<T*>(v)->Serialize(this), void()) {
    ConfigDocumenter nested;
    const_cast<T*>(v)->Serialize(&nested);
    for (FieldDoc f : nested.fields()) {
      f.name = std::string(name) + "." + f.name;
      fields_.push_back(std::move(f));
    }
  }
  template <class T>
  void Inline(const T* v) {
    const_cast<T*>(v)->Serialize(this);
  }
  template <class F>
  void OnRead(F&&) {}

 private:
  void Add(const char* name, const char* type, const FieldMeta& meta,
           Json default_value);
  std::vector<FieldDoc> fields_;
};

namespace internal {
template <class T, class = void>
struct HasValidate : std::false_type {};
template <class T>
struct HasValidate<T, decltype(std::declval<const T&>().Validate(
                                   std::declval<JsonReader&>()),
                               void())> : std::true_type {};
}  // namespace internal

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
