// AVX-512 VNNI fully connected kernels (16x8 with vpdpwssd, 16x16 with vpmaddwd widened to int64,
// 8x8 with vpdpbusd) and the
// avx512vnni kernel set; bytes equal the reference.
#include <cstring>

#include "dodont/model_file.h"
#include "kernels/avx512/dot.h"
#include "kernels/avx512/lookup.h"
#include "kernels/kernel_set.h"

namespace dodont {
namespace avx512 {
namespace {

// Rows per requantisation batch: the accumulators wait on the stack.
constexpr uint32_t kRowBlock = 64;

void fully_connected_16x8(const FullyConnectedParams& p, const int16_t* in, int16_t* out) {
  const uint32_t k = p.input_elements;
  const int64_t* bias = static_cast<const int64_t*>(p.bias);
  int64_t acc[kRowBlock];
  for (uint32_t n0 = 0; n0 < p.output_elements; n0 += kRowBlock) {
    const uint32_t rows = p.output_elements - n0 < kRowBlock ? p.output_elements - n0 : kRowBlock;
    const int8_t* w = p.weights + uint64_t{n0} * k;
    uint32_t r = 0;
    for (; r + 4 <= rows; r += 4) dot_rows_16x8<4>(w + uint64_t{r} * k, k, in, k, acc + r);
    for (; r < rows; ++r) dot_rows_16x8<1>(w + uint64_t{r} * k, k, in, k, acc + r);
    for (r = 0; r < rows; ++r) acc[r] += bias[n0 + r];
    requantize_store(acc, rows, p.multiplier + n0, p.shift + n0, p.output_zero_point, p.act_min,
                     p.act_max, out + n0);
  }
}

// The 16x8 layer on s8_blocked weights (format 1.2): a 64-byte group of a 16-channel block is one
// vector, 16 channels x 4 inputs, so output channels sit in the lanes and need no horizontal sum.
// vpdpbusd multiplies u8 by s8, so x = 256 xh + xl with xl = x & 255 (u8) and xh = x >> 8 (s8):
// the low half is xl x w, the high half (w ^ 0x80 = w + 128, u8) x xh, which adds 128 sum(xh) to
// every lane. A lane gains at most 4 * 255 * 128 a group, so the inputs go in blocks of
// kSplitGroups groups, split once into bytes, and the lanes fold into int64 after each block.
constexpr uint32_t kSplitGroups = 1024;
static_assert(int64_t{kSplitGroups} * 4 * 255 * 128 <= INT32_MAX, "int32 lane overflow");

struct SplitInput {
  alignas(64) uint8_t low[4 * kSplitGroups];
  alignas(64) int8_t high[4 * kSplitGroups];
  int64_t high_sum;
  uint32_t groups;
};

// x[0, len) (len <= 4 kSplitGroups) into bytes, zero padded to whole 32-input chunks.
void split_input(const int16_t* x, uint32_t len, SplitInput* s) {
  const __m512i ones = _mm512_set1_epi16(1);
  __m512i sum = _mm512_setzero_si512();
  for (uint32_t i = 0; i < len; i += 32) {
    const __m512i v = _mm512_maskz_loadu_epi16(mask32(len - i), x + i);
    const __m512i h = _mm512_srai_epi16(v, 8);
    _mm256_store_si256(reinterpret_cast<__m256i*>(s->low + i), _mm512_cvtepi16_epi8(v));
    _mm256_store_si256(reinterpret_cast<__m256i*>(s->high + i), _mm512_cvtepi16_epi8(h));
    sum = _mm512_add_epi32(sum, _mm512_madd_epi16(h, ones));
  }
  s->high_sum = _mm512_reduce_add_epi32(sum);
  s->groups = (len + 3) / 4;
}

// V blocks of 16 channels (block b at w + b * block_stride) over the split inputs: acc += the sums.
// U interleaved accumulator sets (group g feeds set g % U), so that a narrow layer is not bound by
// vpdpbusd's latency on one chain; the sets add up in int32, which the block's bound allows.
template <int V, int U>
void blocked_pass(const int8_t* w, uint64_t block_stride, const SplitInput& s, int64_t* acc) {
  const __m512i flip = _mm512_set1_epi8(static_cast<char>(0x80));
  __m512i lo[U][V], hi[U][V];
  for (int u = 0; u < U; ++u) {
    for (int v = 0; v < V; ++v) lo[u][v] = hi[u][v] = _mm512_setzero_si512();
  }
  const auto step = [&](int u, uint32_t g) {
    int32_t l4, h4;
    std::memcpy(&l4, s.low + 4 * g, 4);
    std::memcpy(&h4, s.high + 4 * g, 4);
    const __m512i lv = _mm512_set1_epi32(l4), hv = _mm512_set1_epi32(h4);
    for (int v = 0; v < V; ++v) {
      const __m512i wv = _mm512_loadu_si512(w + v * block_stride + 64 * uint64_t{g});
      lo[u][v] = _mm512_dpbusd_epi32(lo[u][v], lv, wv);
      hi[u][v] = _mm512_dpbusd_epi32(hi[u][v], _mm512_xor_si512(wv, flip), hv);
    }
  };
  uint32_t g = 0;
  for (; g + U <= s.groups; g += U) {
    for (int u = 0; u < U; ++u) step(u, g + static_cast<uint32_t>(u));
  }
  for (int u = 0; g < s.groups; ++g, ++u) step(u, g);
  for (int u = 1; u < U; ++u) {
    for (int v = 0; v < V; ++v) {
      lo[0][v] = _mm512_add_epi32(lo[0][v], lo[u][v]);
      hi[0][v] = _mm512_add_epi32(hi[0][v], hi[u][v]);
    }
  }
  const __m512i correction = _mm512_set1_epi64(128 * s.high_sum);
  for (int v = 0; v < V; ++v) {
    for (int half = 0; half < 2; ++half) {
      const auto wide = [&](__m512i a) {
        return _mm512_cvtepi32_epi64(half ? _mm512_extracti64x4_epi64(a, 1)
                                          : _mm512_castsi512_si256(a));
      };
      const __m512i h = _mm512_sub_epi64(wide(hi[0][v]), correction);
      const __m512i sum = _mm512_add_epi64(_mm512_slli_epi64(h, 8), wide(lo[0][v]));
      int64_t* a = acc + 16 * v + 8 * half;
      _mm512_storeu_si512(a, _mm512_add_epi64(_mm512_loadu_si512(a), sum));
    }
  }
}

void fully_connected_16x8_blocked(const FullyConnectedParams& p, const int16_t* in, int16_t* out) {
  const uint32_t k = p.input_elements;
  const uint64_t block_stride = format::round_up(k, 4) * 16;
  const uint32_t blocks = (p.output_elements + 15) / 16;
  const int64_t* bias = static_cast<const int64_t*>(p.bias);
  constexpr uint32_t kSplitInputs = 4 * kSplitGroups;
  SplitInput split;
  const bool split_once = k <= kSplitInputs;
  if (split_once) split_input(in, k, &split);
  alignas(64) int64_t acc[8 * 16];
  for (uint32_t b0 = 0; b0 < blocks;) {
    const uint32_t v = blocks - b0 >= 8 ? 8 : blocks - b0 >= 4 ? 4 : blocks - b0 >= 2 ? 2 : 1;
    for (uint32_t c = 0; c < 16 * v; ++c) acc[c] = 0;
    for (uint32_t k0 = 0; k0 < k; k0 += kSplitInputs) {
      if (!split_once) split_input(in + k0, k - k0 < kSplitInputs ? k - k0 : kSplitInputs, &split);
      const int8_t* w = p.weights_blocked + b0 * block_stride + uint64_t{k0} * 16;
      switch (v) {
        case 8:
          blocked_pass<8, 1>(w, block_stride, split, acc);
          break;
        case 4:
          blocked_pass<4, 2>(w, block_stride, split, acc);
          break;
        case 2:
          blocked_pass<2, 4>(w, block_stride, split, acc);
          break;
        default:
          blocked_pass<1, 4>(w, block_stride, split, acc);
          break;
      }
    }
    const uint32_t c0 = 16 * b0;
    const uint32_t rows = p.output_elements - c0 < 16 * v ? p.output_elements - c0 : 16 * v;
    for (uint32_t r = 0; r < rows; ++r) acc[r] += bias[c0 + r];
    requantize_store(acc, rows, p.multiplier + c0, p.shift + c0, p.output_zero_point, p.act_min,
                     p.act_max, out + c0);
    b0 += v;
  }
}

void fully_connected_16x16(const FullyConnectedParams& p, const int16_t* in, int16_t* out) {
  const uint32_t k = p.input_elements;
  const int64_t* bias = static_cast<const int64_t*>(p.bias);
  int64_t acc[kRowBlock];
  for (uint32_t n0 = 0; n0 < p.output_elements; n0 += kRowBlock) {
    const uint32_t rows = p.output_elements - n0 < kRowBlock ? p.output_elements - n0 : kRowBlock;
    const int16_t* w = p.weights16 + uint64_t{n0} * k;
    uint32_t r = 0;
    for (; r + 4 <= rows; r += 4) dot_rows_16x16<4>(w + uint64_t{r} * k, k, in, k, acc + r);
    for (; r < rows; ++r) dot_rows_16x16<1>(w + uint64_t{r} * k, k, in, k, acc + r);
    for (r = 0; r < rows; ++r) acc[r] += bias[n0 + r];
    requantize_store(acc, rows, p.multiplier + n0, p.shift + n0, p.output_zero_point, p.act_min,
                     p.act_max, out + n0);
  }
}

void fully_connected_8x8(const FullyConnectedParams& p, const int8_t* in, int8_t* out) {
  const uint32_t k = p.input_elements;
  const int32_t* bias = static_cast<const int32_t*>(p.bias);
  const int8_t* const x[1] = {in};
  uint32_t sums[kRowBlock];
  int64_t acc[kRowBlock];
  for (uint32_t n0 = 0; n0 < p.output_elements; n0 += kRowBlock) {
    const uint32_t rows = p.output_elements - n0 < kRowBlock ? p.output_elements - n0 : kRowBlock;
    const int8_t* w = p.weights + uint64_t{n0} * k;
    uint32_t r = 0;
    for (; r + 4 <= rows; r += 4) dot_rows_8x8<4, 1, true>(w + uint64_t{r} * k, k, x, k, sums + r);
    for (; r < rows; ++r) dot_rows_8x8<1, 1, true>(w + uint64_t{r} * k, k, x, k, sums + r);
    // modulo 2^32 the sum is exact, and the true accumulator fits int32 (loader bound)
    for (r = 0; r < rows; ++r) {
      acc[r] = static_cast<int32_t>(static_cast<uint32_t>(bias[n0 + r]) + sums[r]);
    }
    requantize_store(acc, rows, p.multiplier + n0, p.shift + n0, p.output_zero_point, p.act_min,
                     p.act_max, out + n0);
  }
}

}  // namespace
}  // namespace avx512

const KernelSet kKernelsAvx512Vnni = {
    "avx512vnni",
    avx512::fully_connected_16x8,
    avx512::fully_connected_16x8_blocked,
    avx512::fully_connected_16x16,
    avx512::fully_connected_8x8,
    avx512::conv2d_8x8,
    avx512::lookup_s8,
    avx512::lookup_s16,
};

}  // namespace dodont
