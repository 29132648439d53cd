// Reference 2-D convolution, 8x8, HWC activations and OHWI weights: the specification.
// Taps outside the image read the input zero point, so the bias with the folded zero point
// (bias' = bias - zp * sum w) stays exact at the border.
#pragma once

#include <cstdint>

#include "kernels/kernel_params.h"
#include "kernels/reference/requantize.h"

namespace dodont::ref {

inline void conv2d_8x8(const Conv2dParams& p, const int8_t* input, int8_t* output) {
  const uint32_t taps = p.kernel_h * p.kernel_w * p.in_c;
  for (uint32_t oy = 0; oy < p.out_h; ++oy) {
    for (uint32_t ox = 0; ox < p.out_w; ++ox) {
      int8_t* out = output + (static_cast<uint64_t>(oy) * p.out_w + ox) * p.out_c;
      for (uint32_t oc = 0; oc < p.out_c; ++oc) {
        const int8_t* w = p.weights + static_cast<uint64_t>(oc) * taps;
        int32_t acc = p.bias[oc];
        for (uint32_t ky = 0; ky < p.kernel_h; ++ky) {
          // signed input row; may lie in the padding
          const int64_t iy = int64_t{oy} * p.stride_h + ky - p.pad_h;
          for (uint32_t kx = 0; kx < p.kernel_w; ++kx) {
            const int64_t ix = int64_t{ox} * p.stride_w + kx - p.pad_w;
            const int8_t* wk = w + (ky * p.kernel_w + kx) * p.in_c;
            if (iy < 0 || iy >= p.in_h || ix < 0 || ix >= p.in_w) {
              for (uint32_t ic = 0; ic < p.in_c; ++ic) acc += int32_t{wk[ic]} * p.input_zero_point;
              continue;
            }
            const int8_t* in = input + (iy * p.in_w + ix) * p.in_c;
            for (uint32_t ic = 0; ic < p.in_c; ++ic) acc += int32_t{wk[ic]} * in[ic];
          }
        }
        out[oc] = static_cast<int8_t>(requantize_clamp(acc, p.multiplier[oc], p.shift[oc],
                                                       p.output_zero_point, p.act_min, p.act_max));
      }
    }
  }
}

}  // namespace dodont::ref
