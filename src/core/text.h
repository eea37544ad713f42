// Small string helpers shared by the parsers, the error messages and the
// script writers.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace ortholab {

// The most bytes of a value an error message quotes (docs/spec.md, "Input
// limits"); a longer value is cut and its size given instead.
inline constexpr size_t kMessageValueBytes = 80;

// The most bytes kept of a message from code ortholab does not control (a
// controller's exception, possibly a plugin's) on its way to a result or
// stderr: ShortForMessage(what, kForeignMessageBytes).
inline constexpr size_t kForeignMessageBytes = 1000;

// Significant digits for FormatNumber.
inline constexpr int kShortestDigits = 0;  // the shortest text that reads back
inline constexpr int kMessageDigits = 6;   // error messages, terminal text
inline constexpr int kTableDigits = 4;     // tables and figure labels

// `v` as printf's %.<digits>g, or with kShortestDigits the shortest text
// that reads back as the same double ("0.3", "1e-05", "inf", "nan").
std::string FormatNumber(double v, int digits);

// The name of `value` among `names`, given in the enum's declaration order
// (enumerators numbered from 0); `unknown` for a value past the list.
template <class Enum, size_t N>
const char* EnumName(Enum value, const char* const (&names)[N],
                     const char* unknown = "?") {
  const auto i = static_cast<size_t>(value);
  return i < N ? names[i] : unknown;
}

// `s` without leading and trailing spaces, tabs, CRs and newlines (a view
// into `s`).
std::string_view Trim(std::string_view s);

// `s` as one POSIX shell word: unchanged when it holds only safe characters,
// else in single quotes ('\'' for a quote).
std::string ShellQuote(const std::string& s);

// Rows as left-aligned text columns two spaces apart, each line starting
// with `indent` and ending without trailing spaces, one per row.
std::string FormatColumns(const std::vector<std::vector<std::string>>& rows,
                          const std::string& indent = "");

// `s` for a one-line message: control characters escaped (\n, \t, \x1b),
// and when longer than `max_bytes` cut at a UTF-8 character boundary and
// followed by "... (N bytes)", N the size of `s`.
std::string ShortForMessage(std::string_view s,
                            size_t max_bytes = kMessageValueBytes);

// ShortForMessage(s) between two `quote`s; the "... (N bytes)" of a cut
// value comes after the closing quote: 'abc', "xxxx"... (10000000 bytes).
std::string QuoteForMessage(std::string_view s, char quote = '\'');

// Whether `s` is well-formed UTF-8 (no overlong forms, no surrogates, at
// most U+10FFFF): what JSON strings must be.
bool IsValidUtf8(std::string_view s);

// 1-based line and column of the byte at `offset` in `text`, counting bytes
// and '\n' as the line break.
void LineColumn(std::string_view text, size_t offset, size_t* line,
                size_t* column);

}  // namespace ortholab
