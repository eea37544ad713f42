// Small string helpers shared by the parsers and the script writers.
#pragma once

#include <string>
#include <vector>

namespace ortholab {

// `s` without leading and trailing spaces and tabs.
std::string Trim(const std::string& s);

// `s` as one POSIX shell word: unchanged when it holds only safe characters,
// else in single quotes ('\'' for a quote).
std::string ShellQuote(const std::string& s);

// Rows as left-aligned text columns two spaces apart, each line starting
// with `indent` and ending without trailing spaces, one per row.
std::string FormatColumns(const std::vector<std::vector<std::string>>& rows,
                          const std::string& indent = "");

}  // namespace ortholab
