// Reference element-wise ops: relu, table lookups (tanh, sigmoid, elu), requantize.
#pragma once

#include <cstdint>

#include "kernels/reference/requantize.h"

namespace dodont::ref {

// relu in the integer domain: max(x, zero point); input and output share scale and zero point.
template <typename T>
inline void relu(const T* input, T* output, uint64_t n, int32_t zero_point) {
  for (uint64_t i = 0; i < n; ++i)
    output[i] = input[i] < zero_point ? static_cast<T>(zero_point) : input[i];
}

// int8 activation through a 256-entry table indexed by x + 128.
inline void lookup_s8(const int8_t* table, const int8_t* input, int8_t* output, uint64_t n) {
  for (uint64_t i = 0; i < n; ++i) output[i] = table[input[i] + 128];
}

// int16 activation through a 513-entry table with linear interpolation on the low 7 bits:
// i = 256 + (x >> 7), f = x & 127, y = t[i] + ((t[i+1] - t[i]) * f + 64) >> 7.
inline void lookup_s16(const int16_t* table, const int16_t* input, int16_t* output, uint64_t n) {
  for (uint64_t i = 0; i < n; ++i) {
    const int32_t x = input[i];
    const int32_t index = 256 + (x >> 7);
    const int32_t frac = x & 127;
    const int32_t base = table[index];
    const int32_t delta = table[index + 1] - base;
    output[i] = static_cast<int16_t>(base + ((delta * frac + 64) >> 7));
  }
}

// Integer affine map: y[i] = clamp(requantize(x[i] - offset[i], m[i], s[i]) + zp, lo, hi).
// offset may be null (zero).
template <typename In, typename Out>
inline void requantize_elements(const In* input, Out* output, uint64_t n, const int32_t* offset,
                                const int32_t* multiplier, const int32_t* shift, int32_t zero_point,
                                int32_t act_min, int32_t act_max) {
  for (uint64_t i = 0; i < n; ++i) {
    const int64_t x = int64_t{input[i]} - (offset ? offset[i] : 0);
    output[i] = static_cast<Out>(
        requantize_clamp(x, multiplier[i], shift[i], zero_point, act_min, act_max));
  }
}

}  // namespace dodont::ref
