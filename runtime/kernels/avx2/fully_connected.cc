// AVX2 fully connected kernels (16x8, 16x16 and 8x8) and the avx2 kernel set; bytes equal the
// reference.
#include <cstring>

#include "dodont/model_file.h"
#include "kernels/avx2/dot.h"
#include "kernels/avx2/lookup.h"
#include "kernels/kernel_set.h"

namespace dodont {
namespace avx2 {
namespace {

// Rows per requantisation batch: the accumulators wait on the stack.
constexpr uint32_t kRowBlock = 64;

void fully_connected_16x8(const FullyConnectedParams& p, const int16_t* in, int16_t* out) {
  const uint32_t k = p.input_elements;
  if (k < 16) {  // shorter than one vector: the scalar loop is as fast
    reference().fully_connected_16x8(p, in, out);
    return;
  }
  const int64_t* bias = static_cast<const int64_t*>(p.bias);
  const __m256i xtail = tail_16(in, k);
  int64_t acc[kRowBlock];
  for (uint32_t n0 = 0; n0 < p.output_elements; n0 += kRowBlock) {
    const uint32_t rows = p.output_elements - n0 < kRowBlock ? p.output_elements - n0 : kRowBlock;
    const int8_t* w = p.weights + uint64_t{n0} * k;
    uint32_t r = 0;
    for (; r + 4 <= rows; r += 4) dot_rows_16x8<4>(w + uint64_t{r} * k, k, in, k, xtail, acc + r);
    for (; r < rows; ++r) dot_rows_16x8<1>(w + uint64_t{r} * k, k, in, k, xtail, acc + r);
    for (r = 0; r < rows; ++r) acc[r] += bias[n0 + r];
    requantize_store(acc, rows, p.multiplier + n0, p.shift + n0, p.output_zero_point, p.act_min,
                     p.act_max, out + n0);
  }
}

// The 16x8 layer on s8_blocked weights (format 1.2), one 16-channel block a pass. Each 16-byte
// quartet of a group (4 channels x 4 inputs) widens to int16 and meets (x0, x1, x2, x3) repeated,
// so a vpmaddwd lane holds one channel's pair of products, |pair| <= 2 * 32768 * 127; the lanes
// fold into int64 every kBlockedGroups groups. The last group, when K % 4 != 0, reads a
// zero-padded copy of x.
constexpr uint64_t kBlockedGroups = 256;
static_assert(kBlockedGroups * 2 * 32768 * 127 <= INT32_MAX, "int32 lane overflow");

void fully_connected_16x8_blocked(const FullyConnectedParams& p, const int16_t* in, int16_t* out) {
  const uint32_t k = p.input_elements;
  const uint64_t groups = format::round_up(k, 4) / 4, full = k / 4;
  alignas(8) int16_t last[4] = {0, 0, 0, 0};
  for (uint32_t j = static_cast<uint32_t>(full) * 4; j < k; ++j) last[j % 4] = in[j];
  const int64_t* bias = static_cast<const int64_t*>(p.bias);
  for (uint32_t c0 = 0; c0 < p.output_elements; c0 += 16) {
    const int8_t* w = p.weights_blocked + uint64_t{c0} * groups * 4;
    int64_t acc[16];
    for (uint32_t c = 0; c < 16; ++c) acc[c] = 0;
    for (uint64_t g0 = 0; g0 < groups; g0 += kBlockedGroups) {
      const uint64_t g1 = groups - g0 > kBlockedGroups ? g0 + kBlockedGroups : groups;
      __m256i lanes[4];
      for (int q = 0; q < 4; ++q) lanes[q] = _mm256_setzero_si256();
      for (uint64_t g = g0; g < g1; ++g) {
        int64_t x4;
        std::memcpy(&x4, g < full ? in + 4 * g : last, 8);
        const __m256i xv = _mm256_set1_epi64x(x4);
        for (int q = 0; q < 4; ++q) {
          const __m128i wq = _mm_loadu_si128(reinterpret_cast<const __m128i*>(w + g * 64 + 16 * q));
          lanes[q] = _mm256_add_epi32(lanes[q], _mm256_madd_epi16(_mm256_cvtepi8_epi16(wq), xv));
        }
      }
      for (int q = 0; q < 4; ++q) {  // lanes 2j and 2j + 1 are channel 4q + j
        alignas(32) int32_t t[8];
        _mm256_store_si256(reinterpret_cast<__m256i*>(t), lanes[q]);
        for (int j = 0; j < 4; ++j) acc[4 * q + j] += int64_t{t[2 * j]} + t[2 * j + 1];
      }
    }
    const uint32_t rows = p.output_elements - c0 < 16 ? p.output_elements - c0 : 16;
    for (uint32_t r = 0; r < rows; ++r) acc[r] += bias[c0 + r];
    requantize_store(acc, rows, p.multiplier + c0, p.shift + c0, p.output_zero_point, p.act_min,
                     p.act_max, out + c0);
  }
}

void fully_connected_16x16(const FullyConnectedParams& p, const int16_t* in, int16_t* out) {
  const uint32_t k = p.input_elements;
  if (k < 16) {
    reference().fully_connected_16x16(p, in, out);
    return;
  }
  const int64_t* bias = static_cast<const int64_t*>(p.bias);
  const __m256i xtail = tail_16(in, k);
  int64_t acc[kRowBlock];
  for (uint32_t n0 = 0; n0 < p.output_elements; n0 += kRowBlock) {
    const uint32_t rows = p.output_elements - n0 < kRowBlock ? p.output_elements - n0 : kRowBlock;
    const int16_t* w = p.weights16 + uint64_t{n0} * k;
    uint32_t r = 0;
    for (; r + 4 <= rows; r += 4) dot_rows_16x16<4>(w + uint64_t{r} * k, k, in, k, xtail, acc + r);
    for (; r < rows; ++r) dot_rows_16x16<1>(w + uint64_t{r} * k, k, in, k, xtail, acc + r);
    for (r = 0; r < rows; ++r) acc[r] += bias[n0 + r];
    requantize_store(acc, rows, p.multiplier + n0, p.shift + n0, p.output_zero_point, p.act_min,
                     p.act_max, out + n0);
  }
}

void fully_connected_8x8(const FullyConnectedParams& p, const int8_t* in, int8_t* out) {
  const uint32_t k = p.input_elements;
  if (k < 32) {
    reference().fully_connected_8x8(p, in, out);
    return;
  }
  const int32_t* bias = static_cast<const int32_t*>(p.bias);
  const __m256i xtail = tail_8(in, k);
  uint32_t sums[kRowBlock];
  int64_t acc[kRowBlock];
  for (uint32_t n0 = 0; n0 < p.output_elements; n0 += kRowBlock) {
    const uint32_t rows = p.output_elements - n0 < kRowBlock ? p.output_elements - n0 : kRowBlock;
    const int8_t* w = p.weights + uint64_t{n0} * k;
    uint32_t r = 0;
    for (; r + 4 <= rows; r += 4) dot_rows_8x8<4>(w + uint64_t{r} * k, k, in, k, xtail, sums + r);
    for (; r < rows; ++r) dot_rows_8x8<1>(w + uint64_t{r} * k, k, in, k, xtail, sums + r);
    // modulo 2^32 the sum is exact, and the true accumulator fits int32 (loader bound)
    for (r = 0; r < rows; ++r) {
      acc[r] = static_cast<int32_t>(static_cast<uint32_t>(bias[n0 + r]) + sums[r]);
    }
    requantize_store(acc, rows, p.multiplier + n0, p.shift + n0, p.output_zero_point, p.act_min,
                     p.act_max, out + n0);
  }
}

}  // namespace
}  // namespace avx2

const KernelSet kKernelsAvx2 = {
    "avx2",
    avx2::fully_connected_16x8,
    avx2::fully_connected_16x8_blocked,
    avx2::fully_connected_16x16,
    avx2::fully_connected_8x8,
    avx2::conv2d_8x8,
    avx2::lookup_s8,
    avx2::lookup_s16,
};

}  // namespace dodont
