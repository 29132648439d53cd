// The requantisation primitive (models/FORMAT.md §7): the one rounding every integer op shares.
#pragma once

#include <cstdint>

namespace dodont::ref {

// floor((acc * m + 2^(s-1)) / 2^s), exact, ties up.
// Domain (checked by the loader): |acc| < 2^47, m in [2^30, 2^31), s in [30, 62].
// acc * m can need 79 bits, so acc is split as ah * 2^30 + al (0 <= al < 2^30) and
// floor((ah*m*2^30 + al*m + 2^(s-1)) / 2^s) = floor((ah*m + floor((al*m + 2^(s-1)) / 2^30)) /
// 2^(s-30)), where every intermediate fits in int64: |ah*m| < 2^48 and al*m + 2^(s-1) < 2^62.
// `>>` on negative values is the arithmetic shift (floor), guaranteed since C++20.
inline int64_t requantize(int64_t acc, int32_t m, int32_t s) {
  const int64_t ah = acc >> 30;
  const int64_t al = acc & ((int64_t{1} << 30) - 1);
  const int64_t low = al * m + (int64_t{1} << (s - 1));
  const int64_t q = ah * m + (low >> 30);
  return q >> (s - 30);
}

// Adds the output zero point and clamps to [act_min, act_max].
inline int32_t requantize_clamp(int64_t acc, int32_t m, int32_t s, int32_t zero_point,
                                int32_t act_min, int32_t act_max) {
  int64_t y = requantize(acc, m, s) + zero_point;
  if (y < act_min) y = act_min;
  if (y > act_max) y = act_max;
  return static_cast<int32_t>(y);
}

}  // namespace dodont::ref
