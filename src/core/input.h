// Reading input files: specs, sweeps, thresholds, results, references.
// Every JSON input goes through ParseJsonText, which bounds what a hostile
// file can do (docs/spec.md, "Input limits"): nesting depth, number range,
// duplicate keys; files are regular files of bounded size.
#pragma once

#include <cstddef>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace ortholab {

// The deepest nesting of arrays and objects a JSON input may have.
inline constexpr int kMaxJsonDepth = 100;
// The largest JSON file read (64 MiB).
inline constexpr size_t kMaxJsonBytes = size_t{64} << 20;
// ReadTextFile without a limit of its own.
inline constexpr size_t kNoSizeLimit = std::numeric_limits<size_t>::max();

// Parses `text` as one JSON document. Throws InputError naming `name` for a
// syntax error (path empty, "invalid JSON at line L, column C: ..."), and
// naming the JSON path and the line and column for nesting deeper than
// kMaxJsonDepth, a number beyond the range of a double (1e999) and a key
// given twice in one object. Never recurses on the input's nesting.
nlohmann::json ParseJsonText(const std::string& text, const std::string& name);

// A command-line value (--set, --grid): its JSON value, or nullopt when it
// is not JSON syntax (the caller then takes it as a string). Throws
// InputError naming `name` and `path` for JSON that ParseJsonText refuses
// for a limit: nesting, number range, duplicate keys.
std::optional<nlohmann::json> ParseJsonValue(const std::string& text,
                                             const std::string& name,
                                             const std::string& path);

// Reads the regular file `path` whole. Throws InputError naming it when it
// cannot be opened, is a directory or not a regular file (a FIFO, a device:
// refused before anything is read), or holds more than `max_bytes`.
std::string ReadTextFile(const std::string& path,
                         size_t max_bytes = kNoSizeLimit);

// ReadTextFile(path, kMaxJsonBytes), then ParseJsonText.
nlohmann::json ReadJsonFile(const std::string& path);

}  // namespace ortholab
