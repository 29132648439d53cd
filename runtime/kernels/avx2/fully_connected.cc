// AVX2 fully connected kernels (16x8, 16x16 and 8x8) and the avx2 kernel set; bytes equal the
// reference.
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
    avx2::fully_connected_16x16,
    avx2::fully_connected_8x8,
    avx2::conv2d_8x8,
    avx2::lookup_s8,
    avx2::lookup_s16,
};

}  // namespace dodont
