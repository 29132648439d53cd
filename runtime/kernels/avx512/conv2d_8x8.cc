// AVX-512 VNNI conv2d 8x8, two ways; bytes equal the reference either way.
// Lanes (many output positions): a block of 16-64 output channels is packed once per call so one
// vector holds 4 taps of 16 channels; 4 input bytes of a position are broadcast and vpdpbusd adds
// them into that position's channel lanes, so a tile of 6-12 positions x 16-64 channels stays in
// registers with no horizontal sums and the per-channel requantisation runs on whole vectors.
// Rows (few positions, odd kernel rows): weight rows dotted with gathered patches, two positions
// per pass over the weights.
#include <cstring>

#include "kernels/avx2/patch.h"
#include "kernels/avx512/dot.h"

namespace dodont::avx512 {
namespace {

constexpr uint32_t kRowBlock = 64;      // output channels per block
constexpr uint64_t kPatchBytes = 8192;  // deeper patches are processed in segments
constexpr int kPositions = 2;           // output positions per pass over the weights

// ---- output channels in lanes ----

constexpr uint64_t kPackBytes = 32768;       // packed weights of one block of output channels
constexpr uint64_t kPatchCopyBytes = 16384;  // copies of the windows that touch the padding
constexpr uint64_t kLaneMinPositions = 8;    // fewer positions do not repay the packing

// Per block of 16 * V output channels, the constants of the epilogue, 64-bit lanes split into the
// even and odd channels of each vector.
template <int V>
struct LaneBlock {
  __m512i init[V];              // bias - 128 * sum(w), int32 lanes (the x ^ 0x80 correction)
  __m512i m_even[V], m_odd[V];  // multiplier in the low dword of each qword
  __m512i s_even[V], s_odd[V];  // shift
  __m512i round_even[V], round_odd[V];  // 2^(s-1)
  __mmask16 store[V];                   // channels that exist
};

// Packs weights of channels [oc0, oc0 + 16V) as [tap group of 4][V][16 channels][4 taps] (missing
// channels zero) and fills the block constants. Needs (kernel_w * in_c) % 4 == 0, so a tap group
// never spans two kernel rows, and 16 V taps <= kPackBytes.
// Transposes 16 rows of 16 dwords: out[c] holds dword c of rows 0..15 (unpack 32, unpack 64,
// then a 4 x 4 transpose of 128-bit lanes).
inline void transpose16x16_epi32(const __m512i* r, __m512i* out) {
  __m512i t[16], u[16];
  for (int i = 0; i < 8; ++i) {
    t[2 * i] = _mm512_unpacklo_epi32(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_epi32(r[2 * i], r[2 * i + 1]);
  }
  // u[4i + k], 128-bit lane L: rows 4i .. 4i+3 of column 4L + k
  for (int i = 0; i < 4; ++i) {
    u[4 * i + 0] = _mm512_unpacklo_epi64(t[4 * i], t[4 * i + 2]);
    u[4 * i + 1] = _mm512_unpackhi_epi64(t[4 * i], t[4 * i + 2]);
    u[4 * i + 2] = _mm512_unpacklo_epi64(t[4 * i + 1], t[4 * i + 3]);
    u[4 * i + 3] = _mm512_unpackhi_epi64(t[4 * i + 1], t[4 * i + 3]);
  }
  for (int k = 0; k < 4; ++k) {
    const __m512i a0 = _mm512_shuffle_i32x4(u[k], u[4 + k], 0x44);
    const __m512i a1 = _mm512_shuffle_i32x4(u[k], u[4 + k], 0xEE);
    const __m512i b0 = _mm512_shuffle_i32x4(u[8 + k], u[12 + k], 0x44);
    const __m512i b1 = _mm512_shuffle_i32x4(u[8 + k], u[12 + k], 0xEE);
    out[0 + k] = _mm512_shuffle_i32x4(a0, b0, 0x88);
    out[4 + k] = _mm512_shuffle_i32x4(a0, b0, 0xDD);
    out[8 + k] = _mm512_shuffle_i32x4(a1, b1, 0x88);
    out[12 + k] = _mm512_shuffle_i32x4(a1, b1, 0xDD);
  }
}

// Packs weights of channels [oc0, oc0 + 16V) as [tap group of 4][V][16 channels][4 taps] (missing
// channels zero) and fills the block constants. Needs (kernel_w * in_c) % 4 == 0, so a tap group
// never spans two kernel rows, and 16 V taps <= kPackBytes. 64 taps of 16 rows at a time are
// loaded and transposed as dwords.
template <int V>
void pack_lane_block(const Conv2dParams& p, uint32_t oc0, uint32_t taps, int8_t* packed,
                     LaneBlock<V>& b) {
  const __m512i ones = _mm512_set1_epi8(1);
  const uint32_t groups = taps / 4;
  for (int v = 0; v < V; ++v) {
    const uint32_t first = oc0 + 16u * static_cast<uint32_t>(v);
    const uint32_t have = first >= p.out_c ? 0 : (p.out_c - first < 16 ? p.out_c - first : 16);
    b.store[v] = static_cast<__mmask16>(have == 16 ? 0xFFFF : (1u << have) - 1);
    __m512i sum = _mm512_setzero_si512();
    for (uint32_t t0 = 0; t0 < taps; t0 += 64) {
      const __mmask64 m = mask64(taps - t0);
      __m512i rows[16], cols[16];
      for (uint32_t r = 0; r < 16; ++r) {
        rows[r] = r < have ? _mm512_maskz_loadu_epi8(m, p.weights + uint64_t{first + r} * taps + t0)
                           : _mm512_setzero_si512();
      }
      transpose16x16_epi32(rows, cols);
      const uint32_t g0 = t0 / 4;
      const uint32_t n = groups - g0 < 16 ? groups - g0 : 16;
      for (uint32_t g = 0; g < n; ++g) {
        _mm512_store_si512(packed + (uint64_t{g0 + g} * V + v) * 64, cols[g]);
        sum = _mm512_dpbusd_epi32(sum, ones, cols[g]);
      }
    }
    const __m512i bias = _mm512_maskz_loadu_epi32(b.store[v], p.bias + first);
    b.init[v] = _mm512_sub_epi32(bias, _mm512_slli_epi32(sum, 7));
    const __m512i mult = _mm512_maskz_loadu_epi32(b.store[v], p.multiplier + first);
    // absent channels get shift 30, any value works: they are never stored
    const __m512i s = _mm512_mask_loadu_epi32(_mm512_set1_epi32(30), b.store[v], p.shift + first);
    const __m512i low = _mm512_set1_epi64(0xFFFFFFFF);
    const __m512i one = _mm512_set1_epi64(1);
    b.m_even[v] = mult;
    b.m_odd[v] = _mm512_srli_epi64(mult, 32);
    b.s_even[v] = _mm512_and_si512(s, low);
    b.s_odd[v] = _mm512_srli_epi64(s, 32);
    b.round_even[v] = _mm512_sllv_epi64(one, _mm512_sub_epi64(b.s_even[v], one));
    b.round_odd[v] = _mm512_sllv_epi64(one, _mm512_sub_epi64(b.s_odd[v], one));
  }
}

// The reference's requantize_clamp on 16 int32 accumulators (one per channel lane). For an int32
// accumulator acc * m + 2^(s-1) < 2^62 + 2^61 fits int64, so the floor shift is direct.
template <int V>
inline void requantize_lanes(const LaneBlock<V>& b, int v, __m512i acc, __m512i zp, __m512i lo,
                             __m512i hi, int8_t* out) {
  const __m512i even = _mm512_srav_epi64(
      _mm512_add_epi64(_mm512_mul_epi32(acc, b.m_even[v]), b.round_even[v]), b.s_even[v]);
  const __m512i odd = _mm512_srav_epi64(
      _mm512_add_epi64(_mm512_mul_epi32(_mm512_srli_epi64(acc, 32), b.m_odd[v]), b.round_odd[v]),
      b.s_odd[v]);
  const __m512i ye = _mm512_min_epi64(_mm512_max_epi64(_mm512_add_epi64(even, zp), lo), hi);
  const __m512i yo = _mm512_min_epi64(_mm512_max_epi64(_mm512_add_epi64(odd, zp), lo), hi);
  const __m512i y = _mm512_mask_blend_epi32(0xAAAA, ye, _mm512_slli_epi64(yo, 32));
  _mm512_mask_cvtepi32_storeu_epi8(out, b.store[v], y);
}

// P output positions x 16V channels: row r of position q's patch starts at base[q] + r * step[q];
// the first `store` positions are requantised to out[q] (16V channels each).
template <int V, int P>
inline void lane_tile(const Conv2dParams& p, const LaneBlock<V>& b, const int8_t* packed,
                      const int8_t* const* base, const uint64_t* step, uint32_t row_groups,
                      int store, int8_t* const* out) {
  const __m512i flip = _mm512_set1_epi8(static_cast<char>(0x80));
  __m512i a[P][V];
  for (int q = 0; q < P; ++q) {
    for (int v = 0; v < V; ++v) a[q][v] = b.init[v];
  }
  const int8_t* wk = packed;
  for (uint32_t r = 0; r < p.kernel_h; ++r) {
    const int8_t* x[P];
    for (int q = 0; q < P; ++q) x[q] = base[q] + r * step[q];
    for (uint32_t g = 0; g < row_groups; ++g, wk += 64 * V) {
      __m512i wv[V];
      for (int v = 0; v < V; ++v) wv[v] = _mm512_load_si512(wk + 64 * v);
      for (int q = 0; q < P; ++q) {
        int32_t four;
        std::memcpy(&four, x[q] + 4 * g, 4);
        const __m512i xv = _mm512_xor_si512(_mm512_set1_epi32(four), flip);
        for (int v = 0; v < V; ++v) a[q][v] = _mm512_dpbusd_epi32(a[q][v], xv, wv[v]);
      }
    }
  }
  const __m512i zp = _mm512_set1_epi64(p.output_zero_point);
  const __m512i lo = _mm512_set1_epi64(p.act_min);
  const __m512i hi = _mm512_set1_epi64(p.act_max);
  for (int q = 0; q < store; ++q) {
    for (int v = 0; v < V; ++v) {
      if (b.store[v]) requantize_lanes<V>(b, v, a[q][v], zp, lo, hi, out[q] + 16 * v);
    }
  }
}

template <int V, int P>
void conv2d_lanes(const Conv2dParams& p, const int8_t* in, int8_t* out) {
  const uint32_t row_bytes = p.kernel_w * p.in_c;
  const uint32_t taps = p.kernel_h * row_bytes;
  const uint64_t positions = uint64_t{p.out_h} * p.out_w;
  // taps <= kPackBytes / (16 V) (the caller's choice of V), and each patch copy holds that many
  constexpr uint64_t kSlot = kPatchCopyBytes / P;
  static_assert(kSlot >= kPackBytes / (16 * V));
  alignas(64) int8_t packed[kPackBytes];
  alignas(64) int8_t patches[P][kSlot];
  LaneBlock<V> b;
  const uint64_t image_step = uint64_t{p.in_w} * p.in_c;
  for (uint32_t oc0 = 0; oc0 < p.out_c; oc0 += 16 * V) {
    pack_lane_block<V>(p, oc0, taps, packed, b);
    for (uint64_t pos0 = 0; pos0 < positions; pos0 += P) {
      const int8_t* base[P];
      uint64_t step[P];
      for (int q = 0; q < P; ++q) {
        // a short last tile repeats its last position; only real positions are stored
        const uint64_t pos = pos0 + q < positions ? pos0 + q : positions - 1;
        const uint32_t oy = static_cast<uint32_t>(pos / p.out_w);
        const uint32_t ox = static_cast<uint32_t>(pos % p.out_w);
        const int64_t iy = int64_t{oy} * p.stride_h - p.pad_h;
        const int64_t ix = int64_t{ox} * p.stride_w - p.pad_w;
        if (iy >= 0 && ix >= 0 && iy + p.kernel_h <= p.in_h && ix + p.kernel_w <= p.in_w) {
          base[q] = in + (static_cast<uint64_t>(iy) * p.in_w + static_cast<uint64_t>(ix)) * p.in_c;
          step[q] = image_step;
        } else {  // the window touches the padding: a gathered copy with the zero point there
          x86::gather_patch(p, in, oy, ox, 0, taps, patches[q]);
          base[q] = patches[q];
          step[q] = row_bytes;
        }
      }
      int8_t* o[P];
      const int store = positions - pos0 < P ? static_cast<int>(positions - pos0) : P;
      for (int q = 0; q < store; ++q) o[q] = out + (pos0 + q) * p.out_c + oc0;
      lane_tile<V, P>(p, b, packed, base, step, row_bytes / 4, store, o);
    }
  }
}

// ---- weight rows dotted with patches (few positions) ----

void conv2d_rows(const Conv2dParams& p, const int8_t* in, int8_t* out) {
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

}  // namespace

void conv2d_8x8(const Conv2dParams& p, const int8_t* in, int8_t* out) {
  const uint32_t row_bytes = p.kernel_w * p.in_c;
  const uint64_t taps = uint64_t{p.kernel_h} * row_bytes;
  const uint64_t positions = uint64_t{p.out_h} * p.out_w;
  if (row_bytes % 4 == 0 && positions >= kLaneMinPositions) {
    // as many channel vectors as the channels fill and the packed block holds
    const uint32_t vectors = (p.out_c + 15) / 16;
    if (vectors >= 4 && taps * 64 <= kPackBytes) return conv2d_lanes<4, 6>(p, in, out);
    if (vectors >= 2 && taps * 32 <= kPackBytes) return conv2d_lanes<2, 12>(p, in, out);
    if (taps * 16 <= kPackBytes) return conv2d_lanes<1, 8>(p, in, out);
  }
  conv2d_rows(p, in, out);
}

}  // namespace dodont::avx512
