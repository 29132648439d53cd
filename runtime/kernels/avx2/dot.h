// AVX2 building blocks of the avx2 kernel set: exact dot products of a few weight rows with one
// activation vector, and requantisation of four accumulators at a time.
// Included only by the avx2 sources, which CMake compiles with -mavx2. Nothing here or there uses
// the reference's inline functions: a copy compiled with -mavx2 could be the one the linker keeps
// for the reference set too. The scalar fallbacks go through the reference set's pointers.
#pragma once

#include <immintrin.h>

#include <cstdint>

#include "kernels/kernel_params.h"
#include "kernels/kernel_set.h"

namespace dodont::avx2 {

void conv2d_8x8(const Conv2dParams& p, const int8_t* in, int8_t* out);

inline const KernelSet& reference() {
  return *kernel_set(kKernelSetReference);
}

// A vpmaddwd lane adds two int16 x int16 products per chunk, |pair| <= 2 * 32768 * 127 =
// 8323072. After 32 chunks all 8 lanes together stay below 2^31 (8 * 32 * 8323072 =
// 2130706432), so a block of 32 chunks is summed horizontally in int32 and only then widened.
inline constexpr uint32_t kChunksPerBlock16 = 32;

// Lanes below `zeros` cleared, the others all ones; for the overlapping last chunk of a row, whose
// leading lanes the full chunks already covered.
inline __m256i keep_from_epi8(uint32_t zeros) {
  const __m256i index =
      _mm256_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21,
                       22, 23, 24, 25, 26, 27, 28, 29, 30, 31);
  return _mm256_cmpgt_epi8(index, _mm256_set1_epi8(static_cast<char>(zeros - 1)));
}
inline __m256i keep_from_epi16(uint32_t zeros) {
  const __m256i index = _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  return _mm256_cmpgt_epi16(index, _mm256_set1_epi16(static_cast<short>(zeros - 1)));
}

// The last 16 inputs x[k-16, k) with the lanes the full chunks cover set to zero (k >= 16).
inline __m256i tail_16(const int16_t* x, uint32_t k) {
  if (k % 16 == 0) return _mm256_setzero_si256();
  const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + k - 16));
  return _mm256_and_si256(v, keep_from_epi16(16 - k % 16));
}
// The same for 8-bit inputs, 32 lanes (x[k-32, k) must be readable; lanes before x[0] are zeroed).
inline __m256i tail_8(const int8_t* x, uint32_t k) {
  if (k % 32 == 0) return _mm256_setzero_si256();
  const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + int64_t{k} - 32));
  return _mm256_and_si256(v, keep_from_epi8(32 - k % 32));
}

// Wrapping sums of the lanes of four vectors: lane i of the result is the sum of vector i.
inline __m128i sum4_epi32(__m256i a, __m256i b, __m256i c, __m256i d) {
  const __m256i abcd = _mm256_hadd_epi32(_mm256_hadd_epi32(a, b), _mm256_hadd_epi32(c, d));
  return _mm_add_epi32(_mm256_castsi256_si128(abcd), _mm256_extracti128_si256(abcd, 1));
}

// Sums of R rows (row r at w + r * stride) with x[0, k), exact in int64; k >= 16.
template <int R>
inline void dot_rows_16x8(const int8_t* w, uint64_t stride, const int16_t* x, uint32_t k,
                          __m256i xtail, int64_t* sums) {
  const uint32_t full = k / 16;
  const uint32_t chunks = full + (k % 16 != 0);
  for (int r = 0; r < R; ++r) sums[r] = 0;
  for (uint32_t c0 = 0; c0 < chunks; c0 += kChunksPerBlock16) {
    const uint32_t c1 = chunks - c0 < kChunksPerBlock16 ? chunks : c0 + kChunksPerBlock16;
    const uint32_t main_end = c1 < full ? c1 : full;
    __m256i acc[R];
    for (int r = 0; r < R; ++r) acc[r] = _mm256_setzero_si256();
    for (uint32_t c = c0; c < main_end; ++c) {
      const __m256i xv = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + 16 * c));
      for (int r = 0; r < R; ++r) {
        const __m128i wb =
            _mm_loadu_si128(reinterpret_cast<const __m128i*>(w + r * stride + 16 * c));
        acc[r] = _mm256_add_epi32(acc[r], _mm256_madd_epi16(_mm256_cvtepi8_epi16(wb), xv));
      }
    }
    if (c1 > full) {  // the overlapping tail chunk is the last chunk of the last block
      for (int r = 0; r < R; ++r) {
        const __m128i wb =
            _mm_loadu_si128(reinterpret_cast<const __m128i*>(w + r * stride + k - 16));
        acc[r] = _mm256_add_epi32(acc[r], _mm256_madd_epi16(_mm256_cvtepi8_epi16(wb), xtail));
      }
    }
    if constexpr (R == 4) {
      alignas(16) int32_t t[4];
      _mm_store_si128(reinterpret_cast<__m128i*>(t), sum4_epi32(acc[0], acc[1], acc[2], acc[3]));
      for (int r = 0; r < 4; ++r) sums[r] += t[r];
    } else {
      for (int r = 0; r < R; ++r)
        sums[r] += _mm_cvtsi128_si32(sum4_epi32(acc[r], acc[r], acc[r], acc[r]));
    }
  }
}

// Sums of R rows of int16 weights (row r at w + r * stride) with x[0, k), exact in int64; k >= 16.
// A vpmaddwd lane holds one pair of products, |pair| <= 2 * 32767 * 32768 = 2^31 - 2^16 (the
// loader keeps the weights off -32768), so each pair is widened to int64 before any further sum.
template <int R>
inline void dot_rows_16x16(const int16_t* w, uint64_t stride, const int16_t* x, uint32_t k,
                           __m256i xtail, int64_t* sums) {
  const uint32_t full = k / 16;
  __m256i acc[R];  // int64 lanes
  for (int r = 0; r < R; ++r) acc[r] = _mm256_setzero_si256();
  const auto add_pairs = [](__m256i a, __m256i pairs) {
    const __m256i lo = _mm256_cvtepi32_epi64(_mm256_castsi256_si128(pairs));
    const __m256i hi = _mm256_cvtepi32_epi64(_mm256_extracti128_si256(pairs, 1));
    return _mm256_add_epi64(a, _mm256_add_epi64(lo, hi));
  };
  for (uint32_t c = 0; c < full; ++c) {
    const __m256i xv = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + 16 * c));
    for (int r = 0; r < R; ++r) {
      const __m256i wv =
          _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w + r * stride + 16 * c));
      acc[r] = add_pairs(acc[r], _mm256_madd_epi16(wv, xv));
    }
  }
  if (k % 16 != 0) {  // the overlapping tail chunk; xtail is zero where the full chunks were
    for (int r = 0; r < R; ++r) {
      const __m256i wv =
          _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w + r * stride + k - 16));
      acc[r] = add_pairs(acc[r], _mm256_madd_epi16(wv, xtail));
    }
  }
  for (int r = 0; r < R; ++r) {
    const __m128i h =
        _mm_add_epi64(_mm256_castsi256_si128(acc[r]), _mm256_extracti128_si256(acc[r], 1));
    sums[r] = _mm_cvtsi128_si64(h) + _mm_extract_epi64(h, 1);
  }
}

// Sums of R rows with int8 x[0, k), modulo 2^32 (the exact int32 accumulator once the bias is
// added, since the loader bounds it); k >= 32 or the 32 bytes before x readable. Products use
// |x| (u8, <= 128) times w * sign(x) (s8, |w| <= 127 never wraps), so a vpmaddubsw pair is at most
// 2 * 128 * 127 = 32512 and never saturates.
template <int R>
inline void dot_rows_8x8(const int8_t* w, uint64_t stride, const int8_t* x, uint32_t k,
                         __m256i xtail, uint32_t* sums) {
  const __m256i ones = _mm256_set1_epi16(1);
  const uint32_t full = k / 32;
  __m256i acc[R];
  for (int r = 0; r < R; ++r) acc[r] = _mm256_setzero_si256();
  for (uint32_t c = 0; c < full; ++c) {
    const __m256i xv = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + 32 * c));
    const __m256i ax = _mm256_abs_epi8(xv);
    for (int r = 0; r < R; ++r) {
      const __m256i wv =
          _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w + r * stride + 32 * c));
      const __m256i pairs = _mm256_maddubs_epi16(ax, _mm256_sign_epi8(wv, xv));
      acc[r] = _mm256_add_epi32(acc[r], _mm256_madd_epi16(pairs, ones));
    }
  }
  if (k % 32 != 0) {
    const __m256i ax = _mm256_abs_epi8(xtail);
    for (int r = 0; r < R; ++r) {
      const __m256i wv =
          _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w + r * stride + int64_t{k} - 32));
      const __m256i pairs = _mm256_maddubs_epi16(ax, _mm256_sign_epi8(wv, xtail));
      acc[r] = _mm256_add_epi32(acc[r], _mm256_madd_epi16(pairs, ones));
    }
  }
  if constexpr (R == 4) {
    _mm_storeu_si128(reinterpret_cast<__m128i*>(sums), sum4_epi32(acc[0], acc[1], acc[2], acc[3]));
  } else {
    for (int r = 0; r < R; ++r) {
      const __m256i z = _mm256_setzero_si256();
      sums[r] = static_cast<uint32_t>(_mm_cvtsi128_si32(sum4_epi32(acc[r], z, z, z)));
    }
  }
}

// Arithmetic right shift of int64 lanes by per-lane counts (AVX2 has only the logical one):
// floor(v / 2^n) = ~(~v >> n) for negative v.
inline __m256i srav_epi64(__m256i v, __m256i n) {
  const __m256i sign = _mm256_cmpgt_epi64(_mm256_setzero_si256(), v);
  return _mm256_xor_si256(_mm256_srlv_epi64(_mm256_xor_si256(v, sign), n), sign);
}

// The reference's requantize_clamp on four int64 accumulators, lane for lane the same arithmetic:
// acc = ah * 2^30 + al, q = ah * m + ((al * m + 2^(s-1)) >> 30), y = q >> (s - 30).
inline __m256i requantize4(__m256i acc, __m128i m32, __m128i s32, __m256i zp, __m256i lo,
                           __m256i hi) {
  const __m256i m = _mm256_cvtepi32_epi64(m32);
  const __m256i s = _mm256_cvtepi32_epi64(s32);
  const __m256i one = _mm256_set1_epi64x(1);
  const __m256i ah = srav_epi64(acc, _mm256_set1_epi64x(30));  // |ah| < 2^17: fits vpmuldq
  const __m256i al = _mm256_and_si256(acc, _mm256_set1_epi64x((int64_t{1} << 30) - 1));
  const __m256i low =
      _mm256_add_epi64(_mm256_mul_epu32(al, m), _mm256_sllv_epi64(one, _mm256_sub_epi64(s, one)));
  const __m256i q = _mm256_add_epi64(_mm256_mul_epi32(ah, m), _mm256_srli_epi64(low, 30));
  __m256i y = _mm256_add_epi64(srav_epi64(q, _mm256_sub_epi64(s, _mm256_set1_epi64x(30))), zp);
  y = _mm256_blendv_epi8(y, lo, _mm256_cmpgt_epi64(lo, y));
  return _mm256_blendv_epi8(y, hi, _mm256_cmpgt_epi64(y, hi));
}

// Requantises n accumulators into out (int8 or int16).
template <typename T>
inline void requantize_store(const int64_t* acc, uint32_t n, const int32_t* m, const int32_t* s,
                             int32_t zero_point, int32_t act_min, int32_t act_max, T* out) {
  const __m256i zp = _mm256_set1_epi64x(zero_point);
  const __m256i lo = _mm256_set1_epi64x(act_min);
  const __m256i hi = _mm256_set1_epi64x(act_max);
  uint32_t i = 0;
  for (; i + 4 <= n; i += 4) {
    alignas(32) int64_t y[4];
    _mm256_store_si256(
        reinterpret_cast<__m256i*>(y),
        requantize4(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(acc + i)),
                    _mm_loadu_si128(reinterpret_cast<const __m128i*>(m + i)),
                    _mm_loadu_si128(reinterpret_cast<const __m128i*>(s + i)), zp, lo, hi));
    for (int j = 0; j < 4; ++j) out[i + j] = static_cast<T>(y[j]);
  }
  if (i < n) {  // the last one to three, padded with harmless lanes
    alignas(32) int64_t a[4] = {0, 0, 0, 0}, y[4];
    alignas(16) int32_t mp[4] = {1 << 30, 1 << 30, 1 << 30, 1 << 30}, sp[4] = {30, 30, 30, 30};
    for (uint32_t j = 0; i + j < n; ++j) {
      a[j] = acc[i + j];
      mp[j] = m[i + j];
      sp[j] = s[i + j];
    }
    _mm256_store_si256(
        reinterpret_cast<__m256i*>(y),
        requantize4(_mm256_load_si256(reinterpret_cast<const __m256i*>(a)),
                    _mm_load_si128(reinterpret_cast<const __m128i*>(mp)),
                    _mm_load_si128(reinterpret_cast<const __m128i*>(sp)), zp, lo, hi));
    for (uint32_t j = 0; i + j < n; ++j) out[i + j] = static_cast<T>(y[j]);
  }
}

}  // namespace dodont::avx2
