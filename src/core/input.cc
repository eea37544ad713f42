#include "core/input.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iterator>
#include <vector>

#include "core/error.h"
#include "core/text.h"

namespace ortholab {
namespace {

using Json = nlohmann::json;

// A char iterator that records how far the parser has read, so the SAX
// handler below can say where in the text an event happened.
class TrackingIterator {
 public:
  using iterator_category = std::input_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;

  TrackingIterator(const char* p, const char** read_up_to)
      : p_(p), read_up_to_(read_up_to) {}
  reference operator*() const { return *p_; }
  TrackingIterator& operator++() {
    *read_up_to_ = ++p_;
    return *this;
  }
  TrackingIterator operator++(int) {
    TrackingIterator before = *this;
    ++*this;
    return before;
  }
  bool operator==(const TrackingIterator& o) const { return p_ == o.p_; }
  bool operator!=(const TrackingIterator& o) const { return p_ != o.p_; }

 private:
  const char* p_;
  const char** read_up_to_;
};

std::string Where(const std::string& text, size_t offset) {
  size_t line = 0, column = 0;
  LineColumn(text, offset, &line, &column);
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

// Builds the document like nlohmann's own DOM parser, iteratively (the
// parser keeps its own stack), and refuses what the limits refuse. A syntax
// error is recorded, not thrown, so a command-line value can fall back to a
// string.
class DomBuilder {
 public:
  DomBuilder(const std::string& text, const std::string& name)
      : text_(text), name_(name), read_up_to_(text.data()) {}

  const char** read_up_to() { return &read_up_to_; }
  Json& root() { return root_; }
  bool syntax_error() const { return syntax_error_; }
  const std::string& syntax_message() const { return syntax_message_; }

  bool null() { return Insert(Json(nullptr)); }
  bool boolean(bool v) { return Insert(Json(v)); }
  bool number_integer(Json::number_integer_t v) { return Insert(Json(v)); }
  bool number_unsigned(Json::number_unsigned_t v) { return Insert(Json(v)); }
  bool number_float(Json::number_float_t v, const std::string&) {
    return Insert(Json(v));
  }
  bool string(std::string& v) { return Insert(Json(std::move(v))); }
  bool binary(Json::binary_t& v) { return Insert(Json(std::move(v))); }

  bool start_object(std::size_t) {
    Open(Json::object());
    return true;
  }
  bool key(std::string& k) {
    Json& object = *stack_.back();
    if (object.contains(k)) {
      // Point at the key's opening quote: the parser has read its closing one.
      size_t close = Offset() - 1, open = close;
      while (open > 0) {
        --open;
        if (text_[open] != '"') continue;
        size_t backslashes = 0;
        while (backslashes < open && text_[open - 1 - backslashes] == '\\')
          ++backslashes;
        if (backslashes % 2 == 0) break;
      }
      throw InputError(name_, PathOfOpen(stack_.size(), k),
                       "duplicate key at " + Where(text_, open) +
                           " (a key may appear once in an object)");
    }
    keys_.back() = k;
    member_ = &object[k];
    return true;
  }
  bool end_object() { return Close(); }
  bool start_array(std::size_t) {
    Open(Json::array());
    return true;
  }
  bool end_array() { return Close(); }

  bool parse_error(std::size_t position, const std::string& last_token,
                   const nlohmann::detail::exception& ex) {
    if (ex.id == 406) {  // out_of_range.406: the number overflows a double
      size_t start =
          position >= last_token.size() ? position - last_token.size() : 0;
      throw InputError(name_, PathOfNew(),
                       "number out of range at " + Where(text_, start) + ": " +
                           QuoteForMessage(last_token) +
                           " is beyond the largest double (about 1.8e308)");
    }
    // nlohmann: "[json.exception.parse_error.101] parse error at line 1,
    // column 10: syntax error ... - invalid literal; last read: 'tru}'":
    // keep what follows the position, which holds the explanation.
    std::string what = ex.what();
    size_t colon = what.find(": ", what.find("column "));
    syntax_error_ = true;
    syntax_message_ =
        "invalid JSON at " + Where(text_, position > 0 ? position - 1 : 0) +
        ": " + (colon == std::string::npos ? what : what.substr(colon + 2));
    return false;
  }

 private:
  size_t Offset() const {
    return static_cast<size_t>(read_up_to_ - text_.data());
  }

  bool Insert(Json&& v) {
    Place(std::move(v));
    return true;
  }
  Json* Place(Json&& v) {
    if (stack_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    Json& parent = *stack_.back();
    if (parent.is_array()) {
      parent.get_ref<Json::array_t&>().push_back(std::move(v));
      return &parent.get_ref<Json::array_t&>().back();
    }
    *member_ = std::move(v);
    return member_;
  }
  void Open(Json&& container) {
    if (stack_.size() >= static_cast<size_t>(kMaxJsonDepth)) {
      throw InputError(name_, PathOfNew(),
                       "nested deeper than " + std::to_string(kMaxJsonDepth) +
                           " levels of arrays and objects at " +
                           Where(text_, Offset() - 1));
    }
    stack_.push_back(Place(std::move(container)));
    keys_.emplace_back();
  }
  bool Close() {
    stack_.pop_back();
    keys_.pop_back();
    return true;
  }

  // The dotted path of the value about to be placed (under the innermost
  // open container).
  std::string PathOfNew() const {
    std::string path;
    for (size_t i = 0; i < stack_.size(); ++i) {
      const Json& c = *stack_[i];
      std::string part;
      if (c.is_array()) {
        const size_t n = c.size();
        const bool last = i + 1 == stack_.size();
        part = std::to_string(last ? n : n - 1);
      } else {
        part = keys_[i];
      }
      path += (path.empty() ? "" : ".") + part;
    }
    return path;
  }
  // The path of key `k` in the container at depth `depth` (1-based).
  std::string PathOfOpen(size_t depth, const std::string& k) const {
    std::string path;
    for (size_t i = 0; i + 1 < depth; ++i) {
      const Json& c = *stack_[i];
      path += (path.empty() ? "" : ".") +
              (c.is_array() ? std::to_string(c.size() - 1) : keys_[i]);
    }
    return path + (path.empty() ? "" : ".") + k;
  }

  const std::string& text_;
  const std::string& name_;
  const char* read_up_to_;
  Json root_;
  std::vector<Json*> stack_;       // the open containers, outermost first
  std::vector<std::string> keys_;  // the last key read at each level
  Json* member_ = nullptr;         // where an object's next value goes
  bool syntax_error_ = false;
  std::string syntax_message_;
};

// Parses `text`; false (with `builder` holding the message) on a syntax
// error; throws InputError for a limit.
bool Parse(const std::string& text, DomBuilder* builder) {
  const char* begin = text.data();
  const char* end = begin + text.size();
  return Json::sax_parse(TrackingIterator(begin, builder->read_up_to()),
                         TrackingIterator(end, builder->read_up_to()),
                         builder) &&
         !builder->syntax_error();
}

const char* FileKind(mode_t mode) {
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "a special file";
}

std::string SizeText(size_t bytes) {
  if (bytes % (size_t{1} << 20) == 0)
    return std::to_string(bytes >> 20) + " MiB";
  return std::to_string(bytes) + " bytes";
}

// Throws unless `st` is a regular file of at most `max_bytes`.
void CheckRegular(const std::string& path, const struct stat& st,
                  size_t max_bytes) {
  if (S_ISDIR(st.st_mode)) {
    throw InputError(path, "", "is a directory, expected a file");
  }
  if (!S_ISREG(st.st_mode)) {
    throw InputError(path, "",
                     std::string("is not a regular file (it is ") +
                         FileKind(st.st_mode) + "), expected a file");
  }
  if (static_cast<unsigned long long>(st.st_size) > max_bytes) {
    throw InputError(path, "",
                     "is " + std::to_string(st.st_size) +
                         " bytes, more than the input limit of " +
                         SizeText(max_bytes));
  }
}

}  // namespace

Json ParseJsonText(const std::string& text, const std::string& name) {
  DomBuilder builder(text, name);
  if (!Parse(text, &builder)) {
    throw InputError(name, "", builder.syntax_message());
  }
  return std::move(builder.root());
}

std::optional<Json> ParseJsonValue(const std::string& text,
                                   const std::string& name,
                                   const std::string& path) {
  DomBuilder builder(text, name);
  try {
    if (!Parse(text, &builder)) return std::nullopt;
  } catch (const InputError& e) {
    // The value's own path is relative to it: prefix where it goes.
    std::string inner = e.path();
    throw InputError(name, inner.empty() ? path : path + "." + inner,
                     e.message());
  }
  return std::move(builder.root());
}

std::string ReadTextFile(const std::string& path, size_t max_bytes) {
  // Stat first: opening a FIFO would block, reading a device never ends.
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) {
    throw InputError(path, "",
                     std::string("cannot open: ") + std::strerror(errno));
  }
  CheckRegular(path, st, max_bytes);
  // O_NONBLOCK: if the file was swapped for a FIFO since, do not wait.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    throw InputError(path, "",
                     std::string("cannot open: ") + std::strerror(errno));
  }
  std::string out;
  try {
    if (::fstat(fd, &st) != 0) {
      throw InputError(path, "",
                       std::string("cannot read: ") + std::strerror(errno));
    }
    CheckRegular(path, st, max_bytes);
    out.reserve(static_cast<size_t>(st.st_size));
    char buf[1 << 16];
    while (true) {
      const ssize_t n = ::read(fd, buf, sizeof(buf));
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        throw InputError(path, "",
                         std::string("cannot read: ") + std::strerror(errno));
      }
      if (n == 0) break;
      // A file that grew while being read is held to the same limit.
      if (static_cast<size_t>(n) > max_bytes - out.size()) {
        throw InputError(
            path, "",
            "holds more than the input limit of " + SizeText(max_bytes));
      }
      out.append(buf, static_cast<size_t>(n));
    }
  } catch (...) {
    ::close(fd);
    throw;
  }
  ::close(fd);
  return out;
}

Json ReadJsonFile(const std::string& path) {
  return ParseJsonText(ReadTextFile(path, kMaxJsonBytes), path);
}

}  // namespace ortholab
