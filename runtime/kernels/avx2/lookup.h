// AVX2 table lookups of the avx2 set, equal to kernels/reference/elementwise.h: s16 with one
// 32-bit gather per 8 inputs (t[i] and t[i+1] arrive together), s8 with sixteen in-lane byte
// shuffles over the table's 16-byte slices; ragged tails go through a stack copy. Included only
// by avx2/fully_connected.cc.
#pragma once

#include <immintrin.h>

#include <cstdint>
#include <cstring>

namespace dodont::avx2 {
namespace {  // NOLINT: internal to the avx2 objects (see patch.h)

// Eight lookups; i = 256 + (x >> 7) is at most 511, so the 4-byte gather at t + 2i stays inside
// the 513 entries.
inline __m128i lookup8_s16(const int16_t* table, __m128i x16) {
  const __m256i x = _mm256_cvtepi16_epi32(x16);
  const __m256i index = _mm256_add_epi32(_mm256_srai_epi32(x, 7), _mm256_set1_epi32(256));
  const __m256i pair = _mm256_i32gather_epi32(reinterpret_cast<const int*>(table), index, 2);
  const __m256i base = _mm256_srai_epi32(_mm256_slli_epi32(pair, 16), 16);
  const __m256i delta = _mm256_sub_epi32(_mm256_srai_epi32(pair, 16), base);
  const __m256i step = _mm256_mullo_epi32(delta, _mm256_and_si256(x, _mm256_set1_epi32(127)));
  const __m256i y =
      _mm256_add_epi32(base, _mm256_srai_epi32(_mm256_add_epi32(step, _mm256_set1_epi32(64)), 7));
  // values are int16 already: the saturating pack is exact
  return _mm_packs_epi32(_mm256_castsi256_si128(y), _mm256_extracti128_si256(y, 1));
}

void lookup_s16(const int16_t* table, const int16_t* in, int16_t* out, uint64_t n) {
  uint64_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + i));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), lookup8_s16(table, x));
  }
  if (i < n) {  // zero-padded copy: x = 0 looks up t[256], t[257], both inside the table
    alignas(16) int16_t x[8] = {}, y[8];
    std::memcpy(x, in + i, (n - i) * 2);
    _mm_store_si128(reinterpret_cast<__m128i*>(y),
                    lookup8_s16(table, _mm_load_si128(reinterpret_cast<const __m128i*>(x))));
    std::memcpy(out + i, y, (n - i) * 2);
  }
}

// 32 lookups y = t[x + 128]: the index's high nibble picks one of 16 slices, the low nibble a byte.
inline __m256i lookup32_s8(const __m256i* slice, __m256i x) {
  const __m256i nibble = _mm256_set1_epi8(0x0F);
  const __m256i u = _mm256_xor_si256(x, _mm256_set1_epi8(static_cast<char>(0x80)));
  const __m256i lo = _mm256_and_si256(u, nibble);
  const __m256i hi = _mm256_and_si256(_mm256_srli_epi16(u, 4), nibble);
  __m256i y = _mm256_setzero_si256();
  for (int h = 0; h < 16; ++h) {
    const __m256i in_slice = _mm256_cmpeq_epi8(hi, _mm256_set1_epi8(static_cast<char>(h)));
    y = _mm256_blendv_epi8(y, _mm256_shuffle_epi8(slice[h], lo), in_slice);
  }
  return y;
}

void lookup_s8(const int8_t* table, const int8_t* in, int8_t* out, uint64_t n) {
  __m256i slice[16];
  for (int h = 0; h < 16; ++h) {
    slice[h] = _mm256_broadcastsi128_si256(
        _mm_loadu_si128(reinterpret_cast<const __m128i*>(table + 16 * h)));
  }
  uint64_t i = 0;
  for (; i + 32 <= n; i += 32) {
    const __m256i x = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(in + i));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + i), lookup32_s8(slice, x));
  }
  if (i < n) {
    alignas(32) int8_t x[32] = {}, y[32];
    std::memcpy(x, in + i, n - i);
    _mm256_store_si256(reinterpret_cast<__m256i*>(y),
                       lookup32_s8(slice, _mm256_load_si256(reinterpret_cast<const __m256i*>(x))));
    std::memcpy(out + i, y, n - i);
  }
}

}  // namespace
}  // namespace dodont::avx2
