// NEON fully connected kernels (16x8, 16x16 and 8x8), bit-exact to
// kernels/reference/fully_connected.h. Four output rows share each input load; the per-channel
// requantisation is the scalar reference.
#include <arm_neon.h>

#include <cstdint>

#include "dodont/model_file.h"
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

// The 16x8 layer on s8_blocked weights (format 1.2): output channels c0 .. c0 + 7, half of a
// 16-channel block (two 16-byte quartets, 4 channels x 4 inputs, of every 64-byte group). The last
// group, when K % 4 != 0, reads a zero-padded copy of x, so nothing past x[K) is read.
// With the dot-product extension the lanes are channels: SDOT takes s8 x s8, so x is split into
// bytes, x = 256 xh + xl' + 128 with xh = x >> 8 and xl' = (x & 255) - 128, and
// sum w x = 256 sum w xh + sum w xl' + 128 sum w; each lane gains at most 4 * 128 * 127 a group.
// Without it the lanes are (channel, input) pairs, vmlal_s16, one product of at most 32768 * 127
// per lane and group. Either way the lanes fold into int64 every kBlockedGroups groups.
constexpr uint64_t kBlockedGroups = 256;
static_assert(kBlockedGroups * 32768 * 127 <= INT32_MAX, "int32 lane overflow");

void fc16x8_blocked_half(const FullyConnectedParams& p, const int16_t* x, uint32_t c0,
                         int16_t* out) {
  const uint32_t k_total = p.input_elements;
  const uint64_t groups = format::round_up(k_total, 4) / 4, full = k_total / 4;
  const int8_t* w = p.weights_blocked + (uint64_t{c0 / 16} * groups * 16 + c0 % 16) * 4;
  int16_t last[4] = {0, 0, 0, 0};
  for (uint32_t j = static_cast<uint32_t>(full) * 4; j < k_total; ++j) last[j % 4] = x[j];
  int64_t sums[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  for (uint64_t g0 = 0; g0 < groups; g0 += kBlockedGroups) {
    const uint64_t g1 = groups - g0 > kBlockedGroups ? g0 + kBlockedGroups : groups;
#if defined(__ARM_FEATURE_DOTPROD)
    int32x4_t hi[2], lo[2], ws[2];
    for (int q = 0; q < 2; ++q) hi[q] = lo[q] = ws[q] = vdupq_n_s32(0);
    const int8x16_t ones = vdupq_n_s8(1);
    for (uint64_t g = g0; g < g1; ++g) {
      const int16x4_t xv = vld1_s16(g < full ? x + 4 * g : last);
      // little-endian int16 lanes: bytes l0 h0 l1 h1 ..., unzipped into l0..l3 and h0..h3
      const int8x8x2_t lh = vuzp_s8(vreinterpret_s8_s16(xv), vreinterpret_s8_s16(xv));
      const int8x8_t l = veor_s8(lh.val[0], vdup_n_s8(static_cast<int8_t>(0x80)));
      const int8x16_t xl = vreinterpretq_s8_s32(vdupq_lane_s32(vreinterpret_s32_s8(l), 0));
      const int8x16_t xh = vreinterpretq_s8_s32(vdupq_lane_s32(vreinterpret_s32_s8(lh.val[1]), 0));
      for (int q = 0; q < 2; ++q) {
        const int8x16_t wq = vld1q_s8(w + g * 64 + 16 * q);
        hi[q] = vdotq_s32(hi[q], wq, xh);
        lo[q] = vdotq_s32(lo[q], wq, xl);
        ws[q] = vdotq_s32(ws[q], wq, ones);
      }
    }
    for (int q = 0; q < 2; ++q) {
      int32_t h[4], l[4], s[4];
      vst1q_s32(h, hi[q]);
      vst1q_s32(l, lo[q]);
      vst1q_s32(s, ws[q]);
      for (int j = 0; j < 4; ++j)
        sums[4 * q + j] += 256 * int64_t{h[j]} + l[j] + 128 * int64_t{s[j]};
    }
#else
    int32x4_t acc[8];
#pragma GCC unroll 8
    for (int c = 0; c < 8; ++c) acc[c] = vdupq_n_s32(0);
    for (uint64_t g = g0; g < g1; ++g) {
      const int16x4_t xv = vld1_s16(g < full ? x + 4 * g : last);
#pragma GCC unroll 2
      for (int q = 0; q < 2; ++q) {
        const int8x16_t wq = vld1q_s8(w + g * 64 + 16 * q);
        const int16x8_t a = vmovl_s8(vget_low_s8(wq)), b = vmovl_s8(vget_high_s8(wq));
        acc[4 * q + 0] = vmlal_s16(acc[4 * q + 0], vget_low_s16(a), xv);
        acc[4 * q + 1] = vmlal_s16(acc[4 * q + 1], vget_high_s16(a), xv);
        acc[4 * q + 2] = vmlal_s16(acc[4 * q + 2], vget_low_s16(b), xv);
        acc[4 * q + 3] = vmlal_s16(acc[4 * q + 3], vget_high_s16(b), xv);
      }
    }
#pragma GCC unroll 8
    for (int c = 0; c < 8; ++c)
      sums[c] += neon::sum_lanes(vpaddlq_s32(acc[c]));  // 4 lanes may pass 2^31
#endif
  }
  const int64_t* bias = static_cast<const int64_t*>(p.bias);
  for (uint32_t c = 0; c < 8 && c0 + c < p.output_elements; ++c) {
    const uint32_t n = c0 + c;
    out[n] = static_cast<int16_t>(ref::requantize_clamp(
        bias[n] + sums[c], p.multiplier[n], p.shift[n], p.output_zero_point, p.act_min, p.act_max));
  }
}

void fully_connected_16x8_blocked(const FullyConnectedParams& p, const int16_t* input,
                                  int16_t* output) {
  for (uint32_t c0 = 0; c0 < p.output_elements; c0 += 8) fc16x8_blocked_half(p, input, c0, output);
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
    fully_connected_16x8_blocked,
    fully_connected_16x16,
    fully_connected_8x8,
    neon::conv2d_8x8,
    // NEON has no gather instruction: the tables use the scalar reference loops
    ref::lookup_s8,
    ref::lookup_s16,
};

}  // namespace dodont
