// NEON fully connected kernels (16x8, 16x16 and 8x8), bit-exact to
// kernels/reference/fully_connected.h. Four output rows share each input load; the per-channel
// requantisation is the scalar reference.
#include <arm_neon.h>

#include <cstdint>

#include "kernels/kernel_params.h"
#include "kernels/kernel_set.h"
#include "kernels/neon/neon_dot.h"
#include "kernels/reference/elementwise.h"
#include "kernels/reference/requantize.h"

namespace dodont {
namespace {

// Output rows n0 .. n0 + R - 1 of the 16x8 layer: s16 x s8 products into int32 lanes, folded into
// int64 every kBlock16x8 inputs (at most 512 products per lane), the K % 8 tail in scalar int64.
template <int R>
void fc16x8_rows(const FullyConnectedParams& p, const int16_t* x, uint32_t n0, int16_t* out) {
  const uint32_t k_total = p.input_elements;
  const int8_t* w = p.weights + uint64_t{n0} * k_total;
  int64x2_t wide[R];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) wide[r] = vdupq_n_s64(0);
  uint32_t k = 0;
  while (k_total - k >= 8) {
    const uint32_t end = k_total - k > neon::kBlock16x8 ? k + neon::kBlock16x8 : k_total;
    int32x4_t acc[R];
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) acc[r] = vdupq_n_s32(0);
    for (; end - k >= 8; k += 8) {
      const int16x8_t xv = vld1q_s16(x + k);
#pragma GCC unroll 4
      for (int r = 0; r < R; ++r) {
        const int16x8_t wv = vmovl_s8(vld1_s8(w + uint64_t(r) * k_total + k));
        acc[r] = vmlal_s16(acc[r], vget_low_s16(wv), vget_low_s16(xv));
        acc[r] = vmlal_s16(acc[r], vget_high_s16(wv), vget_high_s16(xv));
      }
    }
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) wide[r] = vpadalq_s32(wide[r], acc[r]);
  }
  const int64_t* bias = static_cast<const int64_t*>(p.bias);
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) {
    const uint32_t n = n0 + static_cast<uint32_t>(r);
    const int8_t* row = w + uint64_t(r) * k_total;
    int64_t a = bias[n] + neon::sum_lanes(wide[r]);
    for (uint32_t j = k; j < k_total; ++j) a += int64_t{row[j]} * x[j];
    out[n] = static_cast<int16_t>(ref::requantize_clamp(a, p.multiplier[n], p.shift[n],
                                                        p.output_zero_point, p.act_min, p.act_max));
  }
}

void fully_connected_16x8(const FullyConnectedParams& p, const int16_t* input, int16_t* output) {
  uint32_t n = 0;
  for (; p.output_elements - n >= 4; n += 4) fc16x8_rows<4>(p, input, n, output);
  for (; n < p.output_elements; ++n) fc16x8_rows<1>(p, input, n, output);
}

// Output rows n0 .. n0 + R - 1 of the 16x16 layer: per 8 inputs, vmull_s16 + vmlal_s16 put two
// products into each int32 lane, |pair| <= 2 * 32767 * 32768 = 2^31 - 2^16 (weights stop at 32767),
// and vpadalq_s32 widens the pairs to int64 at once; the K % 8 tail in scalar int64.
template <int R>
void fc16x16_rows(const FullyConnectedParams& p, const int16_t* x, uint32_t n0, int16_t* out) {
  const uint32_t k_total = p.input_elements;
  const int16_t* w = p.weights16 + uint64_t{n0} * k_total;
  int64x2_t wide[R];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) wide[r] = vdupq_n_s64(0);
  uint32_t k = 0;
  for (; k_total - k >= 8; k += 8) {
    const int16x8_t xv = vld1q_s16(x + k);
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) {
      const int16x8_t wv = vld1q_s16(w + uint64_t(r) * k_total + k);
      int32x4_t pair = vmull_s16(vget_low_s16(wv), vget_low_s16(xv));
      pair = vmlal_s16(pair, vget_high_s16(wv), vget_high_s16(xv));
      wide[r] = vpadalq_s32(wide[r], pair);
    }
  }
  const int64_t* bias = static_cast<const int64_t*>(p.bias);
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) {
    const uint32_t n = n0 + static_cast<uint32_t>(r);
    const int16_t* row = w + uint64_t(r) * k_total;
    int64_t a = bias[n] + neon::sum_lanes(wide[r]);
    for (uint32_t j = k; j < k_total; ++j) a += int64_t{row[j]} * x[j];
    out[n] = static_cast<int16_t>(ref::requantize_clamp(a, p.multiplier[n], p.shift[n],
                                                        p.output_zero_point, p.act_min, p.act_max));
  }
}

void fully_connected_16x16(const FullyConnectedParams& p, const int16_t* input, int16_t* output) {
  uint32_t n = 0;
  for (; p.output_elements - n >= 4; n += 4) fc16x16_rows<4>(p, input, n, output);
  for (; n < p.output_elements; ++n) fc16x16_rows<1>(p, input, n, output);
}

// Output rows n0 .. n0 + R - 1 of the 8x8 layer: the whole row in int32 (the loader's bound).
template <int R>
void fc8x8_rows(const FullyConnectedParams& p, const int8_t* x, uint32_t n0, int8_t* out) {
  const uint32_t k_total = p.input_elements;
  const int32_t* bias = static_cast<const int32_t*>(p.bias);
  int32_t sums[R];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) sums[r] = bias[n0 + static_cast<uint32_t>(r)];
  neon::dot_s8<R>(x, p.weights + uint64_t{n0} * k_total, k_total, k_total, sums);
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) {
    const uint32_t n = n0 + static_cast<uint32_t>(r);
    out[n] = static_cast<int8_t>(ref::requantize_clamp(sums[r], p.multiplier[n], p.shift[n],
                                                       p.output_zero_point, p.act_min, p.act_max));
  }
}

void fully_connected_8x8(const FullyConnectedParams& p, const int8_t* input, int8_t* output) {
  uint32_t n = 0;
  for (; p.output_elements - n >= 4; n += 4) fc8x8_rows<4>(p, input, n, output);
  for (; n < p.output_elements; ++n) fc8x8_rows<1>(p, input, n, output);
}

}  // namespace

extern const KernelSet kKernelsNeon = {
    "neon",
    fully_connected_16x8,
    fully_connected_16x16,
    fully_connected_8x8,
    neon::conv2d_8x8,
    // NEON has no gather instruction: the tables use the scalar reference loops
    ref::lookup_s8,
    ref::lookup_s16,
};

}  // namespace dodont
