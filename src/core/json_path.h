// Dotted paths into a JSON document: "controller.kd",
// "environment.events.0.value". Used by --set overrides and sweeps.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace ortholab {

// Splits "a.b.0.c" into {"a", "b", "0", "c"}. Throws InputError (naming
// `origin`) for an empty path or an empty component.
std::vector<std::string> SplitPath(const std::string& path,
                                   const std::string& origin);

// Replaces the value at `path`, which must already exist in `doc` (arrays are
// indexed by number). Throws InputError naming `origin` (e.g. "--set") and the
// path, and listing the keys that do exist at the level that failed.
void SetAtPath(nlohmann::json& doc, const std::string& path,
               const nlohmann::json& value, const std::string& origin);

// The value at `path`, or throws InputError as SetAtPath does.
const nlohmann::json& GetAtPath(const nlohmann::json& doc,
                                const std::string& path,
                                const std::string& origin);

// "PATH=VALUE": VALUE is parsed as JSON when it parses (numbers, true, [1,2],
// {"a":1}), otherwise taken as a string. Throws InputError without '=', for
// JSON beyond the input limits (nesting, 1e999, a duplicate key: named as
// AssignmentName, with line and column) and for a string that is not UTF-8.
std::pair<std::string, nlohmann::json> ParseAssignment(
    const std::string& text, const std::string& origin);

// How errors name one assignment: "--set controller.kd=abc", the text cut
// to a short length (core/text.h ShortForMessage).
std::string AssignmentName(const std::string& origin, const std::string& path,
                           const std::string& value);
std::string AssignmentName(const std::string& origin, const std::string& path,
                           const nlohmann::json& value);

}  // namespace ortholab
