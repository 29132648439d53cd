// AVX-512 VNNI conv2d 8x8: for each block of output channels, 128 * sum(w) is computed once; then
// the patches of two output positions at a time are dotted with four weight rows at a time
// (vpdpbusd), so every weight vector loaded serves two positions. Bytes equal the reference.
#include <cstring>

#include "kernels/avx2/patch.h"
#include "kernels/avx512/dot.h"

namespace dodont::avx512 {
namespace {

constexpr uint32_t kRowBlock = 64;      // output channels per block
constexpr uint64_t kPatchBytes = 8192;  // deeper patches are processed in segments
constexpr int kPositions = 2;           // output positions per pass over the weights

}  // namespace

void conv2d_8x8(const Conv2dParams& p, const int8_t* in, int8_t* out) {
  const uint64_t taps = uint64_t{p.kernel_h} * p.kernel_w * p.in_c;
  const uint64_t positions = uint64_t{p.out_h} * p.out_w;
  alignas(64) int8_t patch[kPositions][kPatchBytes];
  const int8_t* const x[kPositions] = {patch[0], patch[1]};
  uint32_t correction[kRowBlock];
  uint32_t sums[kPositions][kRowBlock];
  uint32_t part[kPositions * 4];
  int64_t acc[kRowBlock];
  for (uint32_t oc0 = 0; oc0 < p.out_c; oc0 += kRowBlock) {
    const uint32_t rows = p.out_c - oc0 < kRowBlock ? p.out_c - oc0 : kRowBlock;
    const int8_t* w0 = p.weights + uint64_t{oc0} * taps;
    for (uint32_t r = 0; r < rows; ++r) {
      correction[r] = 0;
      for (uint64_t t0 = 0; t0 < taps; t0 += kPatchBytes) {
        const uint64_t len = taps - t0 < kPatchBytes ? taps - t0 : kPatchBytes;
        correction[r] += flip_correction(w0 + r * taps + t0, static_cast<uint32_t>(len));
      }
    }
    for (uint64_t pos = 0; pos < positions; pos += kPositions) {
      // a lone last position runs as a pair with itself; only its first copy is stored
      const uint64_t pos2 = pos + 1 < positions ? pos + 1 : pos;
      for (uint32_t r = 0; r < rows; ++r) sums[0][r] = sums[1][r] = 0;
      for (uint64_t t0 = 0; t0 < taps; t0 += kPatchBytes) {
        const uint64_t len = taps - t0 < kPatchBytes ? taps - t0 : kPatchBytes;
        const uint32_t ow = p.out_w;
        x86::gather_patch(p, in, static_cast<uint32_t>(pos / ow), static_cast<uint32_t>(pos % ow),
                          t0, len, patch[0]);
        x86::gather_patch(p, in, static_cast<uint32_t>(pos2 / ow), static_cast<uint32_t>(pos2 % ow),
                          t0, len, patch[1]);
        const uint32_t k = static_cast<uint32_t>(len);
        const int8_t* w = w0 + t0;
        uint32_t r = 0;
        for (; r + 4 <= rows; r += 4) {
          dot_rows_8x8<4, kPositions, false>(w + r * taps, taps, x, k, part);
          for (uint32_t j = 0; j < 4; ++j) {
            sums[0][r + j] += part[j];
            sums[1][r + j] += part[4 + j];
          }
        }
        for (; r < rows; ++r) {
          dot_rows_8x8<1, kPositions, false>(w + r * taps, taps, x, k, part);
          sums[0][r] += part[0];
          sums[1][r] += part[1];
        }
      }
      for (int q = 0; q < (pos2 != pos ? 2 : 1); ++q) {
        // exact modulo 2^32, and the accumulator fits int32 (loader bound)
        for (uint32_t r = 0; r < rows; ++r) {
          acc[r] = static_cast<int32_t>(static_cast<uint32_t>(p.bias[oc0 + r]) + sums[q][r] -
                                        correction[r]);
        }
        int8_t* o = out + (pos + static_cast<uint64_t>(q)) * p.out_c + oc0;
        requantize_store(acc, rows, p.multiplier + oc0, p.shift + oc0, p.output_zero_point,
                         p.act_min, p.act_max, o);
      }
    }
  }
}

}  // namespace dodont::avx512
