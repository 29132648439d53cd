// NEON dot-product building blocks shared by the NEON kernels; A64 and AArch32 NEON alike.
//
// Exactness: integer sums do not depend on their order as long as nothing overflows, so the
// kernels may split and reorder freely; what they must respect are the lane limits:
//  - s8 x s8: weights are in [-127, 127] and inputs in [-128, 127], so one product is at most
//    127 * 128 = 16256 in magnitude and two of them (vmull_s8 + vmlal_s8) fit an int16 lane
//    (32512 <= 32767). The int32 lanes then hold partial sums of the accumulator, which the
//    loader bounds by |bias| + 128 * sum|w| < 2^31. With the dot-product extension (built with
//    e.g. -march=armv8.2-a+dotprod) SDOT adds four products straight into an int32 lane instead.
//  - s16 x s8: one product is at most 32768 * 127 < 2^22, so an int32 lane takes at most 512 of
//    them; the kernels fold the int32 lanes into int64 (vpadalq_s32) every kBlock16x8 inputs.
//
// The loops over the R rows carry `#pragma GCC unroll 4` (gcc and clang): without it gcc -O2 on
// AArch32 keeps them as loops and the accumulators live on the stack.
#pragma once

#include <arm_neon.h>

#include <cstdint>

#include "kernels/kernel_params.h"

namespace dodont::neon {

// Inputs per int32 block of the 16x8 kernel: each lane takes 2 products per 8 inputs.
inline constexpr uint32_t kBlock16x8 = 2048;
static_assert(int64_t{kBlock16x8 / 8 * 2} * 32768 * 127 <= INT32_MAX, "int32 lane overflow");

inline int32_t sum_lanes(int32x4_t v) {
#if defined(__aarch64__)
  return vaddvq_s32(v);
#else
  const int32x2_t pair = vpadd_s32(vget_low_s32(v), vget_high_s32(v));
  return vget_lane_s32(pair, 0) + vget_lane_s32(pair, 1);
#endif
}

inline int64_t sum_lanes(int64x2_t v) {
  return vgetq_lane_s64(v, 0) + vgetq_lane_s64(v, 1);
}

// acc[r] (int32 lanes) and tail[r] += sum_{i < len} w[r * w_stride + i] * x[i] for r < R (s8 x s8),
// so a caller can add several segments before reducing the lanes once.
// Reads exactly len bytes of x and of each weight row.
template <int R>
inline void dot_s8_lanes(const int8_t* x, const int8_t* w, uint64_t w_stride, uint32_t len,
                         int32x4_t* acc, int32_t* tail) {
  uint32_t i = 0;
  for (; len - i >= 16; i += 16) {
    const int8x16_t xv = vld1q_s8(x + i);
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) {
      const int8x16_t wv = vld1q_s8(w + uint64_t(r) * w_stride + i);
#if defined(__ARM_FEATURE_DOTPROD)
      acc[r] = vdotq_s32(acc[r], wv, xv);  // 4 products per lane, summed without saturation
#else
      int16x8_t pair = vmull_s8(vget_low_s8(wv), vget_low_s8(xv));
      pair = vmlal_s8(pair, vget_high_s8(wv), vget_high_s8(xv));
      acc[r] = vpadalq_s16(acc[r], pair);
#endif
    }
  }
  if (len - i >= 8) {
    const int8x8_t xv = vld1_s8(x + i);
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) {
      acc[r] = vpadalq_s16(acc[r], vmull_s8(vld1_s8(w + uint64_t(r) * w_stride + i), xv));
    }
    i += 8;
  }
  if (i == len) return;
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) {
    const int8_t* row = w + uint64_t(r) * w_stride;
    int32_t s = 0;
    for (uint32_t j = i; j < len; ++j) s += int32_t{row[j]} * x[j];
    tail[r] += s;
  }
}

// sums[r] += sum_{i < len} w[r * w_stride + i] * x[i] for r < R.
template <int R>
inline void dot_s8(const int8_t* x, const int8_t* w, uint64_t w_stride, uint32_t len,
                   int32_t* sums) {
  int32x4_t acc[R];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) acc[r] = vdupq_n_s32(0);
  dot_s8_lanes<R>(x, w, w_stride, len, acc, sums);
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) sums[r] += sum_lanes(acc[r]);
}

// sums[r] += sum_{i < len} w[r * w_stride + i] for r < R: the weights the padding taps meet.
template <int R>
inline void sum_s8(const int8_t* w, uint64_t w_stride, uint32_t len, int32_t* sums) {
  int32x4_t acc[R];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) acc[r] = vdupq_n_s32(0);
  uint32_t i = 0;
  for (; len - i >= 16; i += 16) {
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r)
      acc[r] = vpadalq_s16(acc[r], vpaddlq_s8(vld1q_s8(w + uint64_t(r) * w_stride + i)));
  }
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) {
    int32_t s = sum_lanes(acc[r]);
    const int8_t* row = w + uint64_t(r) * w_stride;
    for (uint32_t j = i; j < len; ++j) s += row[j];
    sums[r] += s;
  }
}

// The NEON conv2d (kernels/neon/conv2d_8x8.cc), listed in kKernelsNeon.
void conv2d_8x8(const Conv2dParams& p, const int8_t* input, int8_t* output);

}  // namespace dodont::neon
