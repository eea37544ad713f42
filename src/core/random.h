// The one portable generator of the project: splitmix64 (Steele, Lea and
// Flood 2014). Integer arithmetic only, so its numbers are the same on every
// machine and standard library (std:: distributions are not). Used by the
// sensor noise (experiment/observation.h NormalRng), the sweep's `random`
// axis and the `uncertainty` block (experiment/uncertainty.h).
#pragma once

#include <cstdint>

namespace ortholab {

// Advances *state and returns the next 64 random bits.
inline uint64_t SplitMix64(uint64_t* state) {
  uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// The top 53 bits of `bits` as a double in [0, 1).
inline double UnitInterval(uint64_t bits) {
  return static_cast<double>(bits >> 11) * 0x1.0p-53;
}

// The top 53 bits of `bits` as a double in (0, 1): the midpoint of its
// 2^-53 cell, never 0 or 1, so inverse CDFs stay finite.
inline double OpenUnitInterval(uint64_t bits) {
  return (static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-53;
}

}  // namespace ortholab
