#include "core/error.h"

#include "core/text.h"

namespace ortholab {
namespace {

// Bounds of each part of an InputError (docs/spec.md, "Input limits"): a
// message stays one line and readable whatever the input held.
constexpr size_t kMaxFileBytes = 1024;
constexpr size_t kMaxPathBytes = 512;
constexpr size_t kMaxMessageBytes = 2048;

std::string Bounded(const std::string& s, size_t max_bytes) {
  bool plain = s.size() <= max_bytes;
  for (size_t i = 0; plain && i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    plain = c >= 0x20 && c != 0x7f;
  }
  return plain ? s : ShortForMessage(s, max_bytes);
}

std::string Join(const std::string& file, const std::string& path,
                 const std::string& message) {
  std::string out;
  if (!file.empty()) out += file + ": ";
  if (!path.empty()) out += path + ": ";
  return out + message;
}

}  // namespace

InputError::InputError(const std::string& file, const std::string& path,
                       const std::string& message)
    : std::runtime_error(Join(Bounded(file, kMaxFileBytes),
                              Bounded(path, kMaxPathBytes),
                              Bounded(message, kMaxMessageBytes))),
      file_(Bounded(file, kMaxFileBytes)),
      path_(Bounded(path, kMaxPathBytes)),
      message_(Bounded(message, kMaxMessageBytes)) {}

void Fatal(const std::string& message) {
  throw InternalError("internal error: " + message);
}

}  // namespace ortholab
