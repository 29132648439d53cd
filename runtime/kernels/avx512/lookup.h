// AVX-512 table lookups of the avx512vnni set, equal to kernels/reference/elementwise.h: s16 with
// one 32-bit gather per 16 inputs (t[i] and t[i+1] arrive together), s8 with sixteen in-lane byte
// shuffles over the table's 16-byte slices. Included only by avx512/fully_connected.cc.
#pragma once

#include <immintrin.h>

#include <cstdint>

namespace dodont::avx512 {
namespace {  // NOLINT: internal to the avx512 objects (see avx2/patch.h)

// y = t[i] + ((t[i+1] - t[i]) * f + 64) >> 7 with i = 256 + (x >> 7), f = x & 127. The highest
// i is 511, so the 4-byte gather at t + 2i reads t[511], t[512]: inside the 513 entries.
void lookup_s16(const int16_t* table, const int16_t* in, int16_t* out, uint64_t n) {
  const __m512i offset = _mm512_set1_epi32(256);
  const __m512i low7 = _mm512_set1_epi32(127);
  const __m512i half = _mm512_set1_epi32(64);
  for (uint64_t i = 0; i < n; i += 16) {
    const __mmask16 k =
        n - i >= 16 ? __mmask16{0xFFFF} : static_cast<__mmask16>((1u << (n - i)) - 1);
    const __m512i x = _mm512_cvtepi16_epi32(_mm256_maskz_loadu_epi16(k, in + i));
    const __m512i index = _mm512_add_epi32(_mm512_srai_epi32(x, 7), offset);
    const __m512i pair = _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), k, index, table, 2);
    const __m512i base = _mm512_srai_epi32(_mm512_slli_epi32(pair, 16), 16);
    const __m512i delta = _mm512_sub_epi32(_mm512_srai_epi32(pair, 16), base);
    const __m512i step = _mm512_mullo_epi32(delta, _mm512_and_si512(x, low7));
    const __m512i y = _mm512_add_epi32(base, _mm512_srai_epi32(_mm512_add_epi32(step, half), 7));
    _mm256_mask_storeu_epi16(out + i, k, _mm512_cvtepi32_epi16(y));
  }
}

// y = t[x + 128]: the index's high nibble picks one of 16 slices, the low nibble a byte in it.
void lookup_s8(const int8_t* table, const int8_t* in, int8_t* out, uint64_t n) {
  __m512i slice[16];
  for (int h = 0; h < 16; ++h) {
    // the zero-masked form: gcc 12's unmasked broadcast trips -Wuninitialized on its own
    // undefined source operand
    slice[h] = _mm512_maskz_broadcast_i32x4(
        0xFFFF, _mm_loadu_si128(reinterpret_cast<const __m128i*>(table + 16 * h)));
  }
  const __m512i flip = _mm512_set1_epi8(static_cast<char>(0x80));
  const __m512i nibble = _mm512_set1_epi8(0x0F);
  for (uint64_t i = 0; i < n; i += 64) {
    const __mmask64 k = n - i >= 64 ? ~__mmask64{0} : (__mmask64{1} << (n - i)) - 1;
    const __m512i u = _mm512_xor_si512(_mm512_maskz_loadu_epi8(k, in + i), flip);
    const __m512i lo = _mm512_and_si512(u, nibble);
    const __m512i hi = _mm512_and_si512(_mm512_srli_epi16(u, 4), nibble);
    __m512i y = _mm512_setzero_si512();
    for (int h = 0; h < 16; ++h) {
      const __mmask64 in_slice = _mm512_cmpeq_epi8_mask(hi, _mm512_set1_epi8(static_cast<char>(h)));
      y = _mm512_mask_shuffle_epi8(y, in_slice, slice[h], lo);
    }
    _mm512_mask_storeu_epi8(out + i, k, y);
  }
}

}  // namespace
}  // namespace dodont::avx512
