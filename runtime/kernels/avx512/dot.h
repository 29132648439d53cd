// AVX-512 VNNI building blocks of the avx512vnni kernel set: exact dot products of a few weight
// rows with one or more activation vectors (vpdpwssd for 16x8, vpdpbusd for 8x8), and
// requantisation of eight accumulators at a time. Masked loads cover every ragged tail.
// Included only by the avx512 sources (compiled with -mavx512f/bw/vl/vnni). Nothing here uses the
// reference's inline functions: a copy compiled with these flags could be the one the linker keeps
// for the reference set too.
#pragma once

// gcc 12 warns about its own _mm512_undefined_* (self-initialised) inside masked intrinsics once
// they are inlined (GCC PR 105593); the warning is a false positive, so it is off for these files.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
// the same false positive, reported as definite once more of these intrinsics inline together
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#include <immintrin.h>

#include <cstdint>

#include "kernels/kernel_params.h"

namespace dodont::avx512 {

void conv2d_8x8(const Conv2dParams& p, const int8_t* in, int8_t* out);

// A vpdpwssd lane adds two int16 x int16 products per chunk, |pair| <= 2 * 32768 * 127 =
// 8323072. After 16 chunks all 16 lanes together stay below 2^31 (16 * 16 * 8323072 =
// 2130706432), so a block of 16 chunks is summed horizontally in int32 and only then widened.
inline constexpr uint32_t kChunksPerBlock16 = 16;

inline __mmask32 mask32(uint32_t n) {
  return n >= 32 ? ~__mmask32{0} : (__mmask32{1} << n) - 1;
}
inline __mmask64 mask64(uint32_t n) {
  return n >= 64 ? ~__mmask64{0} : (__mmask64{1} << n) - 1;
}

// Wrapping lane sums of four vectors: lane i of the result is the sum of vector i.
inline __m128i sum4_epi32(__m512i a, __m512i b, __m512i c, __m512i d) {
  const auto half = [](__m512i v) {
    return _mm256_add_epi32(_mm512_castsi512_si256(v), _mm512_extracti64x4_epi64(v, 1));
  };
  const __m256i abcd =
      _mm256_hadd_epi32(_mm256_hadd_epi32(half(a), half(b)), _mm256_hadd_epi32(half(c), half(d)));
  return _mm_add_epi32(_mm256_castsi256_si128(abcd), _mm256_extracti128_si256(abcd, 1));
}
inline uint32_t sum_epi32(__m512i v) {
  const __m512i z = _mm512_setzero_si512();
  return static_cast<uint32_t>(_mm_cvtsi128_si32(sum4_epi32(v, z, z, z)));
}

// Sums of R rows (row r at w + r * stride) with int16 x[0, k), exact in int64.
template <int R>
inline void dot_rows_16x8(const int8_t* w, uint64_t stride, const int16_t* x, uint32_t k,
                          int64_t* sums) {
  const uint32_t full = k / 32;
  const uint32_t chunks = full + (k % 32 != 0);
  const __mmask32 tail = mask32(k % 32);
  for (int r = 0; r < R; ++r) sums[r] = 0;
  for (uint32_t c0 = 0; c0 < chunks; c0 += kChunksPerBlock16) {
    const uint32_t c1 = chunks - c0 < kChunksPerBlock16 ? chunks : c0 + kChunksPerBlock16;
    const uint32_t main_end = c1 < full ? c1 : full;
    __m512i acc[R];
    for (int r = 0; r < R; ++r) acc[r] = _mm512_setzero_si512();
    for (uint32_t c = c0; c < main_end; ++c) {
      const __m512i xv = _mm512_loadu_si512(x + 32 * c);
      for (int r = 0; r < R; ++r) {
        const __m256i wb =
            _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w + r * stride + 32 * c));
        acc[r] = _mm512_dpwssd_epi32(acc[r], _mm512_cvtepi8_epi16(wb), xv);
      }
    }
    if (c1 > full) {  // the masked tail chunk is the last chunk of the last block
      const __m512i xv = _mm512_maskz_loadu_epi16(tail, x + 32 * full);
      for (int r = 0; r < R; ++r) {
        const __m256i wb = _mm256_maskz_loadu_epi8(tail, w + r * stride + 32 * full);
        acc[r] = _mm512_dpwssd_epi32(acc[r], _mm512_cvtepi8_epi16(wb), xv);
      }
    }
    if constexpr (R == 4) {
      alignas(16) int32_t t[4];
      _mm_store_si128(reinterpret_cast<__m128i*>(t), sum4_epi32(acc[0], acc[1], acc[2], acc[3]));
      for (int r = 0; r < 4; ++r) sums[r] += t[r];
    } else {
      for (int r = 0; r < R; ++r) sums[r] += static_cast<int32_t>(sum_epi32(acc[r]));
    }
  }
}

// Sums of R rows of int16 weights with int16 x[0, k), exact in int64. A vpmaddwd lane holds one
// pair of products, |pair| <= 2 * 32767 * 32768 = 2^31 - 2^16 (weights stop at 32767), so each pair
// is widened to int64 before any further sum (vpdpwssd would add it to an int32 lane first).
template <int R>
inline void dot_rows_16x16(const int16_t* w, uint64_t stride, const int16_t* x, uint32_t k,
                           int64_t* sums) {
  const uint32_t full = k / 32;
  __m512i acc[R];  // int64 lanes
  for (int r = 0; r < R; ++r) acc[r] = _mm512_setzero_si512();
  const auto add_pairs = [](__m512i a, __m512i pairs) {
    const __m512i lo = _mm512_cvtepi32_epi64(_mm512_castsi512_si256(pairs));
    const __m512i hi = _mm512_cvtepi32_epi64(_mm512_extracti64x4_epi64(pairs, 1));
    return _mm512_add_epi64(a, _mm512_add_epi64(lo, hi));
  };
  for (uint32_t c = 0; c < full; ++c) {
    const __m512i xv = _mm512_loadu_si512(x + 32 * c);
    for (int r = 0; r < R; ++r) {
      acc[r] =
          add_pairs(acc[r], _mm512_madd_epi16(_mm512_loadu_si512(w + r * stride + 32 * c), xv));
    }
  }
  if (k % 32 != 0) {  // masked-off lanes load as zero in both operands
    const __mmask32 tail = mask32(k % 32);
    const __m512i xv = _mm512_maskz_loadu_epi16(tail, x + 32 * full);
    for (int r = 0; r < R; ++r) {
      const __m512i wv = _mm512_maskz_loadu_epi16(tail, w + r * stride + 32 * full);
      acc[r] = add_pairs(acc[r], _mm512_madd_epi16(wv, xv));
    }
  }
  for (int r = 0; r < R; ++r) sums[r] = _mm512_reduce_add_epi64(acc[r]);
}

// Sums of R rows with P int8 vectors x[p][0, k), modulo 2^32 (exact once the bias is added: the
// loader bounds the accumulator to int32). vpdpbusd multiplies u8 by s8, so x is made unsigned,
// x ^ 0x80 = x + 128, which adds 128 * sum(w) to every sum. With kCorrect that term is taken off
// here (one more vpdpbusd per weight vector); otherwise the caller subtracts a precomputed one.
// Masked-off weight lanes load as zero, so the flipped padding of x adds nothing.
template <int R, int P, bool kCorrect>
inline void dot_rows_8x8(const int8_t* w, uint64_t stride, const int8_t* const* x, uint32_t k,
                         uint32_t* sums /* [P][R] */) {
  const __m512i flip = _mm512_set1_epi8(static_cast<char>(0x80));
  const uint32_t full = k / 64;
  __m512i acc[P][R];
  __m512i cor[R];
  for (int r = 0; r < R; ++r) {
    cor[r] = _mm512_setzero_si512();
    for (int q = 0; q < P; ++q) acc[q][r] = _mm512_setzero_si512();
  }
  const auto step = [&](__m512i const* xv, const int8_t* wr, __mmask64 m, bool masked) {
    for (int r = 0; r < R; ++r) {
      const __m512i wv = masked ? _mm512_maskz_loadu_epi8(m, wr + r * stride)
                                : _mm512_loadu_si512(wr + r * stride);
      for (int q = 0; q < P; ++q) acc[q][r] = _mm512_dpbusd_epi32(acc[q][r], xv[q], wv);
      if constexpr (kCorrect) cor[r] = _mm512_dpbusd_epi32(cor[r], flip, wv);
    }
  };
  for (uint32_t c = 0; c < full; ++c) {
    __m512i xv[P];
    for (int q = 0; q < P; ++q) xv[q] = _mm512_xor_si512(_mm512_loadu_si512(x[q] + 64 * c), flip);
    step(xv, w + 64 * c, 0, false);
  }
  if (k % 64 != 0) {
    const __mmask64 m = mask64(k % 64);
    __m512i xv[P];
    for (int q = 0; q < P; ++q) {
      xv[q] = _mm512_xor_si512(_mm512_maskz_loadu_epi8(m, x[q] + 64 * full), flip);
    }
    step(xv, w + 64 * full, m, true);
  }
  for (int q = 0; q < P; ++q) {
    for (int r = 0; r < R; ++r) acc[q][r] = _mm512_sub_epi32(acc[q][r], cor[r]);
    if constexpr (R == 4) {
      _mm_storeu_si128(reinterpret_cast<__m128i*>(sums + q * R),
                       sum4_epi32(acc[q][0], acc[q][1], acc[q][2], acc[q][3]));
    } else {
      for (int r = 0; r < R; ++r) sums[q * R + r] = sum_epi32(acc[q][r]);
    }
  }
}

// 128 * sum(w) of one row of k int8 weights, modulo 2^32.
inline uint32_t flip_correction(const int8_t* w, uint32_t k) {
  const __m512i flip = _mm512_set1_epi8(static_cast<char>(0x80));
  __m512i acc = _mm512_setzero_si512();
  for (uint32_t c = 0; c < k; c += 64) {
    acc = _mm512_dpbusd_epi32(acc, flip, _mm512_maskz_loadu_epi8(mask64(k - c), w + c));
  }
  return sum_epi32(acc);
}

// The reference's requantize_clamp on eight int64 accumulators, lane for lane the same
// arithmetic: acc = ah * 2^30 + al, q = ah * m + ((al * m + 2^(s-1)) >> 30), y = q >> (s - 30).
// Lanes outside the mask compute garbage that is never stored.
template <typename T>
inline void requantize_store(const int64_t* acc, uint32_t n, const int32_t* m, const int32_t* s,
                             int32_t zero_point, int32_t act_min, int32_t act_max, T* out) {
  const __m512i zp = _mm512_set1_epi64(zero_point);
  const __m512i lo = _mm512_set1_epi64(act_min);
  const __m512i hi = _mm512_set1_epi64(act_max);
  const __m512i one = _mm512_set1_epi64(1);
  const __m512i low30 = _mm512_set1_epi64((int64_t{1} << 30) - 1);
  for (uint32_t i = 0; i < n; i += 8) {
    const __mmask8 k = static_cast<__mmask8>(n - i >= 8 ? 0xFF : (1u << (n - i)) - 1);
    const __m512i a = _mm512_maskz_loadu_epi64(k, acc + i);
    const __m512i mv = _mm512_cvtepi32_epi64(_mm256_maskz_loadu_epi32(k, m + i));
    const __m512i sv = _mm512_cvtepi32_epi64(_mm256_maskz_loadu_epi32(k, s + i));
    const __m512i ah = _mm512_srai_epi64(a, 30);  // |ah| < 2^17: fits vpmuldq
    const __m512i al = _mm512_and_si512(a, low30);
    const __m512i low = _mm512_add_epi64(_mm512_mul_epu32(al, mv),
                                         _mm512_sllv_epi64(one, _mm512_sub_epi64(sv, one)));
    const __m512i q = _mm512_add_epi64(_mm512_mul_epi32(ah, mv), _mm512_srli_epi64(low, 30));
    __m512i y = _mm512_srav_epi64(q, _mm512_sub_epi64(sv, _mm512_set1_epi64(30)));
    y = _mm512_min_epi64(_mm512_max_epi64(_mm512_add_epi64(y, zp), lo), hi);
    if constexpr (sizeof(T) == 2) {
      _mm512_mask_cvtepi64_storeu_epi16(out + i, k, y);
    } else {
      _mm512_mask_cvtepi64_storeu_epi8(out + i, k, y);
    }
  }
}

}  // namespace dodont::avx512
