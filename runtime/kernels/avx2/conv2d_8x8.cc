// AVX2 conv2d 8x8: per output position the patch is gathered once, then every output channel is
// a dot product of its weight row with the patch (dot_rows_8x8). Bytes equal the reference.
#include <cstring>

#include "kernels/avx2/dot.h"
#include "kernels/avx2/patch.h"

namespace dodont::avx2 {
namespace {

constexpr uint32_t kRowBlock = 64;      // output channels per requantisation batch
constexpr uint64_t kPatchBytes = 8192;  // deeper patches are processed in segments

}  // namespace

void conv2d_8x8(const Conv2dParams& p, const int8_t* in, int8_t* out) {
  const uint64_t taps = uint64_t{p.kernel_h} * p.kernel_w * p.in_c;
  if (taps < 32) {  // shorter than one vector
    reference().conv2d_8x8(p, in, out);
    return;
  }
  // 32 readable bytes before the patch: the tail chunk of a short last segment looks back there
  alignas(32) int8_t buffer[32 + kPatchBytes];
  std::memset(buffer, 0, 32);
  int8_t* x = buffer + 32;
  const bool single = taps <= kPatchBytes;
  uint32_t sums[kRowBlock];
  uint32_t part[4];
  int64_t acc[kRowBlock];
  for (uint32_t oy = 0; oy < p.out_h; ++oy) {
    for (uint32_t ox = 0; ox < p.out_w; ++ox) {
      int8_t* o = out + (uint64_t{oy} * p.out_w + ox) * p.out_c;
      if (single) x86::gather_patch(p, in, oy, ox, 0, taps, x);
      for (uint32_t oc0 = 0; oc0 < p.out_c; oc0 += kRowBlock) {
        const uint32_t rows = p.out_c - oc0 < kRowBlock ? p.out_c - oc0 : kRowBlock;
        for (uint32_t r = 0; r < rows; ++r) sums[r] = 0;
        for (uint64_t t0 = 0; t0 < taps; t0 += kPatchBytes) {
          const uint32_t len =
              static_cast<uint32_t>(taps - t0 < kPatchBytes ? taps - t0 : kPatchBytes);
          if (!single) x86::gather_patch(p, in, oy, ox, t0, len, x);
          const __m256i xtail = tail_8(x, len);
          const int8_t* w = p.weights + uint64_t{oc0} * taps + t0;
          uint32_t r = 0;
          for (; r + 4 <= rows; r += 4) {
            dot_rows_8x8<4>(w + r * taps, taps, x, len, xtail, part);
            for (uint32_t j = 0; j < 4; ++j) sums[r + j] += part[j];
          }
          for (; r < rows; ++r) {
            dot_rows_8x8<1>(w + r * taps, taps, x, len, xtail, part);
            sums[r] += part[0];
          }
        }
        // exact modulo 2^32, and the accumulator fits int32 (loader bound)
        for (uint32_t r = 0; r < rows; ++r) {
          acc[r] = static_cast<int32_t>(static_cast<uint32_t>(p.bias[oc0 + r]) + sums[r]);
        }
        requantize_store(acc, rows, p.multiplier + oc0, p.shift + oc0, p.output_zero_point,
                         p.act_min, p.act_max, o + oc0);
      }
    }
  }
}

}  // namespace dodont::avx2
