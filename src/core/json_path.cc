#include "core/json_path.h"

#include <charconv>

#include "core/error.h"
#include "core/input.h"
#include "core/json_reader.h"
#include "core/text.h"

namespace ortholab {
namespace {

std::string KnownKeys(const nlohmann::json& node) {
  if (node.is_array()) {
    return node.empty() ? "an empty array"
                        : "indices 0.." + std::to_string(node.size() - 1);
  }
  if (!node.is_object()) {
    return std::string("a ") + node.type_name() + ", which has no fields";
  }
  std::string keys;
  for (auto it = node.begin(); it != node.end(); ++it) {
    keys += (keys.empty() ? "" : ", ") + it.key();
  }
  return keys.empty() ? "no keys" : "keys: " + keys;
}

// A decimal array index; false for anything else, including overflow.
bool ParseIndex(const std::string& part, size_t* index) {
  const char* end = part.data() + part.size();
  auto [ptr, ec] = std::from_chars(part.data(), end, *index);
  return ec == std::errc() && ptr == end && !part.empty();
}

// Walks to the node at `parts`; every component must exist.
template <typename JsonT>
JsonT& Walk(JsonT& doc, const std::vector<std::string>& parts,
            const std::string& path, const std::string& origin) {
  JsonT* node = &doc;
  std::string walked;
  for (const auto& part : parts) {
    std::string here = walked.empty() ? part : walked + "." + part;
    if (node->is_object() && node->contains(part)) {
      node = &(*node)[part];
    } else if (size_t index = 0; node->is_array() && ParseIndex(part, &index) &&
                                 index < node->size()) {
      node = &(*node)[index];
    } else {
      throw InputError(
          origin, path,
          "no such field " + QuoteForMessage(here) + " in the resolved spec (" +
              (walked.empty() ? "top level" : ShortForMessage(walked)) +
              " has " + KnownKeys(*node) + ")");
    }
    walked = here;
  }
  return *node;
}

}  // namespace

std::vector<std::string> SplitPath(const std::string& path,
                                   const std::string& origin) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    size_t dot = path.find('.', start);
    std::string part = path.substr(start, dot - start);
    if (part.empty()) {
      throw InputError(origin, path,
                       "expected a dotted path like controller.kd");
    }
    parts.push_back(part);
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return parts;
}

void SetAtPath(nlohmann::json& doc, const std::string& path,
               const nlohmann::json& value, const std::string& origin) {
  Walk(doc, SplitPath(path, origin), path, origin) = value;
}

const nlohmann::json& GetAtPath(const nlohmann::json& doc,
                                const std::string& path,
                                const std::string& origin) {
  return Walk(doc, SplitPath(path, origin), path, origin);
}

std::pair<std::string, nlohmann::json> ParseAssignment(
    const std::string& text, const std::string& origin) {
  size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw InputError(origin, "",
                     "expected PATH=VALUE, got " + QuoteForMessage(text));
  }
  std::string path = text.substr(0, eq);
  std::string raw = text.substr(eq + 1);
  const std::string name = AssignmentName(origin, path, raw);
  if (std::optional<nlohmann::json> value = ParseJsonValue(raw, name, path))
    return {path, std::move(*value)};
  // Not JSON: a string, which must be valid UTF-8 like every JSON string.
  if (!IsValidUtf8(raw)) {
    throw InputError(name, path, "the value is not valid UTF-8 text");
  }
  return {path, nlohmann::json(raw)};
}

std::string AssignmentName(const std::string& origin, const std::string& path,
                           const std::string& value) {
  return origin + " " + ShortForMessage(path + "=" + value);
}

std::string AssignmentName(const std::string& origin, const std::string& path,
                           const nlohmann::json& value) {
  return AssignmentName(origin, path,
                        value.is_string()
                            ? value.get_ref<const std::string&>()
                            : JsonForMessage(value, kMessageValueBytes));
}

}  // namespace ortholab
