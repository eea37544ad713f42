// Reads one JSON object into a config struct, Drake-style: every field has a
// default or is required, unknown keys are rejected, and every error names the
// file and the dotted JSON path ("controller.kd: expected a number > 0, got
// -3").
#pragma once

#include <ortholab/export.h>

#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace ortholab {

using Json = nlohmann::json;

// Short description of a JSON value for error messages: `string "abc"`,
// `number 3`, `null`. Bounded whatever the value: a string is cut after 80
// bytes (`string "xxx"... (N bytes)`), a container after about 80 bytes of
// JSON, nesting past a few levels shown as [...].
ORTHOLAB_API std::string DescribeJson(const Json& value);

// Joins a parent path and a key or index: ("controller", "kd") ->
// "controller.kd"; ("", "name") -> "name".
ORTHOLAB_API std::string JoinPath(const std::string& parent,
                                  const std::string& key);

struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_exclusive = false;
  static Range Positive() { return {0.0, Range().max, true}; }
  static Range NonNegative() { return {0.0, Range().max, false}; }
  static Range Closed(double lo, double hi) { return {lo, hi, false}; }
};

class ORTHOLAB_API JsonReader {
 public:
  // `value` must outlive the reader. Throws InputError unless it is an object.
  JsonReader(const Json& value, std::string file, std::string path);

  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  std::string PathOf(const std::string& key) const {
    return JoinPath(path_, key);
  }
  bool Has(const std::string& key) const;

  double Number(const std::string& key, double fallback, Range range = {});
  double RequiredNumber(const std::string& key, Range range = {});
  std::optional<double> OptionalNumber(const std::string& key,
                                       Range range = {});
  int Int(const std::string& key, int fallback, Range range = {});
  bool Bool(const std::string& key, bool fallback);
  std::string String(const std::string& key, const std::string& fallback);
  std::string RequiredString(const std::string& key);
  // One of `choices`.
  std::string Choice(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& choices);
  std::vector<double> NumberArray(const std::string& key,
                                  const std::vector<double>& fallback,
                                  std::optional<size_t> size = std::nullopt,
                                  Range range = {});
  std::vector<std::string> StringArray(
      const std::string& key, const std::vector<std::string>& fallback);
  // The raw value under `key` (marks it as read); throws if missing.
  const Json& Required(const std::string& key);
  // The raw value, or nullptr when missing (marks it as read).
  const Json* Optional(const std::string& key);
  JsonReader Object(const std::string& key);

  // Throws for any key that no accessor asked for, listing the known ones.
  void Finish() const;

  [[noreturn]] void Fail(const std::string& key,
                         const std::string& message) const;

  // Checks a number against a range; `path` names it in the error.
  static void CheckRange(double v, const Range& range, const std::string& file,
                         const std::string& path);
  static double AsNumber(const Json& v, const std::string& file,
                         const std::string& path);

 private:
  const Json& value_;
  std::string file_;
  std::string path_;
  mutable std::set<std::string> seen_;
};

}  // namespace ortholab
