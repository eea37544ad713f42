#include "core/input.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace ortholab {

std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw InputError(path, "",
                     std::string("cannot open: ") + std::strerror(errno));
  }
  std::ostringstream buf;
  buf << in.rdbuf();
  return buf.str();
}

nlohmann::json ReadJsonFile(const std::string& path) {
  std::string text = ReadTextFile(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // Turn the byte offset into line:column for the user.
    size_t line = 1, col = 1;
    for (size_t i = 0; i < e.byte - 1 && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string what = e.what();
    // nlohmann: "[json.exception.parse_error.101] parse error at line 1,
    // column 10: syntax error ... - invalid literal; last read: 'tru}'":
    // keep what follows the position, which holds the explanation.
    size_t colon = what.find(": ", what.find("column "));
    throw InputError(
        path, "",
        "invalid JSON at line " + std::to_string(line) + ", column " +
            std::to_string(col) + ": " +
            (colon == std::string::npos ? what : what.substr(colon + 2)));
  }
}

}  // namespace ortholab
