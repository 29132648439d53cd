// Integer affine maps y = clamp(round(a * x + b)) evaluated as (x * mul + add) >> shift in int64:
// the coefficients are computed once in double at configure time, the loop sees only integers.
#pragma once

#include <cmath>
#include <cstdint>

namespace dodont::runner {

struct AffineMap {
  int64_t mul = 0;
  int64_t add = 0;  // includes the rounding half: y = floor(a * x + b + 1/2)
  int shift = 0;
  int32_t lo = 0, hi = 0;  // output clamp

  int32_t apply(int64_t x) const {
    // C++20: >> of a negative value is an arithmetic shift (floor), the same on every platform.
    const int64_t y = (x * mul + add) >> shift;
    return static_cast<int32_t>(y < lo ? lo : (y > hi ? hi : y));
  }
};

// Builds the map for inputs |x| <= 2^17 (MIT fields and int16 activations). The shift is the
// largest <= 32 that keeps |x * mul| below 2^62 and |add| below 2^61, so the sum cannot overflow.
// Returns false when a or b is not finite or too large to represent.
inline bool make_affine(double a, double b, int32_t lo, int32_t hi, AffineMap* out) {
  if (!std::isfinite(a) || !std::isfinite(b) || lo > hi) return false;
  int shift = 32;
  while (shift > 0 && (std::fabs(a) * std::ldexp(1.0, shift) > std::ldexp(1.0, 44) ||
                       std::fabs(b) * std::ldexp(1.0, shift) > std::ldexp(1.0, 60))) {
    --shift;
  }
  if (std::fabs(a) * std::ldexp(1.0, shift) > std::ldexp(1.0, 44) ||
      std::fabs(b) * std::ldexp(1.0, shift) > std::ldexp(1.0, 60)) {
    return false;
  }
  out->shift = shift;
  out->mul = std::llround(a * std::ldexp(1.0, shift));
  out->add =
      std::llround(b * std::ldexp(1.0, shift)) + (shift > 0 ? (int64_t{1} << (shift - 1)) : 0);
  out->lo = lo;
  out->hi = hi;
  return true;
}

}  // namespace dodont::runner
