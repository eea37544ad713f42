#include "core/text.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdio>

namespace ortholab {

std::string FormatNumber(double v, int digits) {
  char buf[64];
  if (digits == kShortestDigits) {
    const auto r = std::to_chars(buf, buf + sizeof(buf), v);
    return std::string(buf, r.ptr);
  }
  std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
  return buf;
}

std::string_view Trim(std::string_view s) {
  const char* space = " \t\r\n";
  const size_t b = s.find_first_not_of(space);
  if (b == std::string_view::npos) return {};
  const size_t e = s.find_last_not_of(space);
  return s.substr(b, e - b + 1);
}

std::string ShellQuote(const std::string& s) {
  if (!s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) {
        return std::isalnum(c) != 0 ||
               std::string("_-./:=,+@%").find(static_cast<char>(c)) !=
                   std::string::npos;
      }))
    return s;
  std::string out = "'";
  for (char c : s) {
    if (c == '\'')
      out += "'\\''";
    else
      out += c;
  }
  return out + "'";
}

std::string FormatColumns(const std::vector<std::vector<std::string>>& rows,
                          const std::string& indent) {
  std::vector<size_t> width;
  for (const auto& r : rows) {
    width.resize(std::max(width.size(), r.size()), 0);
    for (size_t c = 0; c < r.size(); ++c)
      width[c] = std::max(width[c], r[c].size());
  }
  std::string out;
  for (const auto& r : rows) {
    std::string line = indent;
    for (size_t c = 0; c < r.size(); ++c) {
      line += r[c];
      if (c + 1 < r.size())
        line += std::string(width[c] - r[c].size() + 2, ' ');
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    out += line + "\n";
  }
  return out;
}

namespace {

// Length of the well-formed UTF-8 sequence at s[i] (1 for ASCII), or 0 when
// none starts there.
size_t Utf8Length(std::string_view s, size_t i) {
  const unsigned char c = static_cast<unsigned char>(s[i]);
  if (c < 0x80) return 1;
  size_t n = 0;
  unsigned int cp = 0, min = 0;
  if ((c & 0xE0) == 0xC0) {
    n = 1, cp = c & 0x1F, min = 0x80;
  } else if ((c & 0xF0) == 0xE0) {
    n = 2, cp = c & 0x0F, min = 0x800;
  } else if ((c & 0xF8) == 0xF0) {
    n = 3, cp = c & 0x07, min = 0x10000;
  } else {
    return 0;
  }
  for (size_t k = 1; k <= n; ++k) {
    if (i + k >= s.size()) return 0;
    const unsigned char d = static_cast<unsigned char>(s[i + k]);
    if ((d & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (d & 0x3F);
  }
  if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n + 1;
}

// The first `max_bytes` of `s` (never half a character) with control
// characters and bytes that are not UTF-8 escaped, and whether it was cut.
std::string EscapedPrefix(std::string_view s, size_t max_bytes, bool* cut) {
  std::string out;
  size_t i = 0;
  while (i < s.size()) {
    const size_t n = Utf8Length(s, i);
    if (i + std::max<size_t>(n, 1) > max_bytes) break;
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (n > 1) {
      out.append(s.data() + i, n);
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\t') {
      out += "\\t";
    } else if (n == 0 || c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
    i += std::max<size_t>(n, 1);
  }
  *cut = i < s.size();
  return out;
}

std::string SizeNote(size_t bytes) {
  return "... (" + std::to_string(bytes) + " bytes)";
}

}  // namespace

std::string ShortForMessage(std::string_view s, size_t max_bytes) {
  bool cut = false;
  std::string out = EscapedPrefix(s, max_bytes, &cut);
  return cut ? out + SizeNote(s.size()) : out;
}

std::string QuoteForMessage(std::string_view s, char quote) {
  bool cut = false;
  std::string out = quote + EscapedPrefix(s, kMessageValueBytes, &cut) + quote;
  return cut ? out + SizeNote(s.size()) : out;
}

bool IsValidUtf8(std::string_view s) {
  for (size_t i = 0; i < s.size();) {
    const size_t n = Utf8Length(s, i);
    if (n == 0) return false;
    i += n;
  }
  return true;
}

void LineColumn(std::string_view text, size_t offset, size_t* line,
                size_t* column) {
  *line = 1;
  *column = 1;
  for (size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++*line;
      *column = 1;
    } else {
      ++*column;
    }
  }
}

}  // namespace ortholab
