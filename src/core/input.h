// Reading input files: specs, sweeps, thresholds, results, references.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace ortholab {

// Reads and parses a JSON file; throws InputError naming the file and the
// line/column of a syntax error.
nlohmann::json ReadJsonFile(const std::string& path);

// Reads a whole file; throws InputError if it cannot be opened.
std::string ReadTextFile(const std::string& path);

}  // namespace ortholab
