// NEON 2-D convolution, 8x8, HWC / OHWI: bit-exact to kernels/reference/conv2d_8x8.h.
// For one output pixel the taps inside the image form, per kernel row, one contiguous run of
// input bytes (kx_lo .. kx_hi, all channels) and one contiguous run of weights, so each kernel row
// is a single dot product; four output channels share each input load. Taps in the padding read
// the input zero point: they add zp * (sum of their weights), exact in int32 by the loader's bound.
#include <arm_neon.h>

#include <cstdint>

#include "kernels/kernel_params.h"
#include "kernels/neon/neon_dot.h"
#include "kernels/reference/requantize.h"

namespace dodont::neon {
namespace {

// The taps of one output pixel that lie inside the image: rows ky_lo .. ky_hi - 1 and columns
// kx_lo .. kx_hi - 1 of the kernel (both ranges empty when the window misses the image).
struct Window {
  uint32_t ky_lo, ky_hi, kx_lo, kx_hi;
  int64_t iy0, ix0;  // input coordinates of kernel tap (0, 0)
};

void clip(int64_t origin, uint32_t kernel, uint32_t extent, uint32_t* lo, uint32_t* hi) {
  const int64_t first = origin < 0 ? -origin : 0;
  const int64_t last = int64_t{extent} - origin;  // one past the last tap inside the image
  *lo = static_cast<uint32_t>(first < kernel ? first : kernel);
  *hi = static_cast<uint32_t>(last < 0 ? 0 : last < kernel ? last : kernel);
  if (*hi < *lo) *hi = *lo;
}

Window window(const Conv2dParams& p, uint32_t oy, uint32_t ox) {
  Window win;
  win.iy0 = int64_t{oy} * p.stride_h - p.pad_h;
  win.ix0 = int64_t{ox} * p.stride_w - p.pad_w;
  clip(win.iy0, p.kernel_h, p.in_h, &win.ky_lo, &win.ky_hi);
  clip(win.ix0, p.kernel_w, p.in_w, &win.kx_lo, &win.kx_hi);
  if (win.ky_lo == win.ky_hi || win.kx_lo == win.kx_hi)
    win.ky_lo = win.ky_hi = win.kx_lo = win.kx_hi = 0;
  return win;
}

// Output channels oc0 .. oc0 + R - 1 of one pixel.
template <int R>
void pixel_channels(const Conv2dParams& p, const int8_t* input, const Window& win, uint32_t oc0,
                    int8_t* out) {
  const uint32_t row_len = p.kernel_w * p.in_c;
  const uint64_t taps = uint64_t{p.kernel_h} * row_len;
  const int8_t* w = p.weights + uint64_t{oc0} * taps;
  int32_t sums[R];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) sums[r] = p.bias[oc0 + static_cast<uint32_t>(r)];
  int32x4_t acc[R];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) acc[r] = vdupq_n_s32(0);
  const uint32_t run = (win.kx_hi - win.kx_lo) * p.in_c;
  for (uint32_t ky = win.ky_lo; ky < win.ky_hi; ++ky) {
    const int8_t* in = input + ((win.iy0 + ky) * p.in_w + win.ix0 + win.kx_lo) * p.in_c;
    dot_s8_lanes<R>(in, w + uint64_t{ky} * row_len + win.kx_lo * p.in_c, taps, run, acc, sums);
  }
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) sums[r] += sum_lanes(acc[r]);
  const bool all_inside =
      win.ky_lo == 0 && win.ky_hi == p.kernel_h && win.kx_lo == 0 && win.kx_hi == p.kernel_w;
  if (p.input_zero_point != 0 && !all_inside) {
    int32_t pad[R] = {};
    for (uint32_t ky = 0; ky < p.kernel_h; ++ky) {
      const int8_t* wrow = w + uint64_t{ky} * row_len;
      if (ky < win.ky_lo || ky >= win.ky_hi) {
        sum_s8<R>(wrow, taps, row_len, pad);
        continue;
      }
      sum_s8<R>(wrow, taps, win.kx_lo * p.in_c, pad);
      sum_s8<R>(wrow + win.kx_hi * p.in_c, taps, (p.kernel_w - win.kx_hi) * p.in_c, pad);
    }
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) sums[r] += p.input_zero_point * pad[r];
  }
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r) {
    const uint32_t oc = oc0 + static_cast<uint32_t>(r);
    out[oc] = static_cast<int8_t>(ref::requantize_clamp(sums[r], p.multiplier[oc], p.shift[oc],
                                                        p.output_zero_point, p.act_min, p.act_max));
  }
}

}  // namespace

void conv2d_8x8(const Conv2dParams& p, const int8_t* input, int8_t* output) {
  for (uint32_t oy = 0; oy < p.out_h; ++oy) {
    for (uint32_t ox = 0; ox < p.out_w; ++ox) {
      const Window win = window(p, oy, ox);
      int8_t* out = output + (uint64_t{oy} * p.out_w + ox) * p.out_c;
      uint32_t oc = 0;
      for (; p.out_c - oc >= 4; oc += 4) pixel_channels<4>(p, input, win, oc, out);
      for (; oc < p.out_c; ++oc) pixel_channels<1>(p, input, win, oc, out);
    }
  }
}

}  // namespace dodont::neon
