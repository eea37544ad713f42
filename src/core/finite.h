// Finiteness of a run of doubles, tested on the bits: no branch per number,
// so the loop vectorises (std::isfinite per entry does not).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace ortholab {

// Whether x[0..n) are all finite: an exponent of all ones is an infinity or
// a NaN.
inline bool AllFinite(const double* x, size_t n) {
  constexpr uint64_t kExponent = 0x7ff0000000000000ull;
  uint64_t bad = 0;
  for (size_t i = 0; i < n; ++i) {
    uint64_t bits;
    std::memcpy(&bits, x + i, sizeof(bits));
    bad |= static_cast<uint64_t>((bits & kExponent) == kExponent);
  }
  return bad == 0;
}

}  // namespace ortholab
