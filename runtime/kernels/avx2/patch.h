// The receptive field ("patch") of one conv2d output position as a contiguous byte run in the
// weights' (kh, kw, c) order, so the conv becomes dot products of weight rows with the patch.
// Plain C++, shared by the x86 kernel sets. Internal linkage on purpose: each ISA's sources are
// compiled with their own -m flags, and one merged inline copy could carry AVX-512 code into the
// AVX2 set.
#pragma once

#include <cstdint>
#include <cstring>

#include "kernels/kernel_params.h"

namespace dodont::x86 {
namespace {  // NOLINT: see above

// Writes patch elements [t0, t0 + len) of output (oy, ox) to dst. Taps outside the image read the
// input zero point, as in the reference.
inline void gather_patch(const Conv2dParams& p, const int8_t* in, uint32_t oy, uint32_t ox,
                         uint64_t t0, uint64_t len, int8_t* dst) {
  const uint64_t end = t0 + len;
  const uint64_t c = p.in_c;
  const uint64_t row = uint64_t{p.kernel_w} * c;
  const auto piece = [&](uint64_t start, uint64_t count, const int8_t* src) {
    const uint64_t a = start > t0 ? start : t0;
    const uint64_t b = start + count < end ? start + count : end;
    if (a >= b) return;
    if (src) {
      std::memcpy(dst + (a - t0), src + (a - start), b - a);
    } else {
      std::memset(dst + (a - t0), p.input_zero_point, b - a);
    }
  };
  // columns kx in [kx_lo, kx_hi) lie inside the image
  const int64_t ix0 = int64_t{ox} * p.stride_w - p.pad_w;
  const int64_t kw = p.kernel_w;
  int64_t kx_lo = ix0 < 0 ? -ix0 : 0;
  if (kx_lo > kw) kx_lo = kw;
  int64_t kx_hi = int64_t{p.in_w} - ix0;
  if (kx_hi > kw) kx_hi = kw;
  if (kx_hi < kx_lo) kx_hi = kx_lo;
  for (uint32_t ky = 0; ky < p.kernel_h; ++ky) {
    const uint64_t r0 = ky * row;
    if (r0 >= end) break;
    if (r0 + row <= t0) continue;
    const int64_t iy = int64_t{oy} * p.stride_h + ky - p.pad_h;
    if (iy < 0 || iy >= p.in_h) {
      piece(r0, row, nullptr);
      continue;
    }
    const uint64_t lo = static_cast<uint64_t>(kx_lo), hi = static_cast<uint64_t>(kx_hi);
    piece(r0, lo * c, nullptr);
    if (hi > lo) {
      piece(r0 + lo * c, (hi - lo) * c,
            in + (static_cast<uint64_t>(iy) * p.in_w + static_cast<uint64_t>(ix0 + kx_lo)) * c);
    }
    piece(r0 + hi * c, (static_cast<uint64_t>(kw) - hi) * c, nullptr);
  }
}

}  // namespace
}  // namespace dodont::x86
