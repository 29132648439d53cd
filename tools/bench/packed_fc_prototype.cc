// Prototype for a proposed format change (not used by the runtime): 16x8 fully connected weights
// stored pre-packed with output channels in vector lanes, [N/16][K/4][16][4], so one contiguous
// weight stream feeds vpdpbusd with no horizontal sums. Timed against the runtime's own kernels on
// the same layer and checked byte for byte against the reference.
#include "packed_fc_prototype.h"

#include <immintrin.h>

#include <cstring>
#include <vector>

#include "kernels/kernel_set.h"

namespace dodont::bench {
namespace {

// FORMAT.md's requantisation, written out here: this file is compiled with AVX-512 flags, and an
// inline reference copy from it could be the one the linker keeps for the whole program.
int16_t requantize_s16(int64_t acc, int32_t m, int32_t s) {
  const int64_t low = (acc & ((int64_t{1} << 30) - 1)) * m + (int64_t{1} << (s - 1));
  const int64_t y = ((acc >> 30) * m + (low >> 30)) >> (s - 30);
  return static_cast<int16_t>(y < -32768 ? -32768 : y > 32767 ? 32767 : y);
}

// x = 256 xh + xl; the low half is u8 (xl) x s8 (w), the high half u8 (w ^ 0x80 = w + 128) x s8
// (xh), which adds 128 sum(xh) to every channel. Eight vectors (128 channels) per pass over the
// inputs.
void packed_fc16x8(const int8_t* packed, uint32_t k, uint32_t n, const int64_t* bias,
                   const int32_t* mult, const int32_t* shift, const int16_t* x, int16_t* y) {
  constexpr int V = 8;
  alignas(64) uint8_t xl[8192];
  alignas(64) int8_t xh[8192];
  int64_t sum_h = 0;
  for (uint32_t i = 0; i < k; ++i) {
    xl[i] = static_cast<uint8_t>(x[i] & 0xFF);
    xh[i] = static_cast<int8_t>(x[i] >> 8);
    sum_h += xh[i];
  }
  const __m512i flip = _mm512_set1_epi8(static_cast<char>(0x80));
  alignas(64) int32_t lo_out[16 * V], hi_out[16 * V];
  for (uint32_t n0 = 0; n0 < n; n0 += 16 * V) {
    __m512i lo[V], hi[V];
    for (int v = 0; v < V; ++v) lo[v] = hi[v] = _mm512_setzero_si512();
    const int8_t* w = packed + uint64_t{n0} * k;
    for (uint32_t g = 0; g < k / 4; ++g) {
      int32_t l4, h4;
      std::memcpy(&l4, xl + 4 * g, 4);
      std::memcpy(&h4, xh + 4 * g, 4);
      const __m512i lv = _mm512_set1_epi32(l4), hv = _mm512_set1_epi32(h4);
      for (int v = 0; v < V; ++v) {
        // block layout: [V vectors of 16 channels][K/4][16][4]
        const __m512i wv = _mm512_load_si512(w + (static_cast<uint64_t>(v) * (k / 4) + g) * 64);
        lo[v] = _mm512_dpbusd_epi32(lo[v], lv, wv);
        hi[v] = _mm512_dpbusd_epi32(hi[v], _mm512_xor_si512(wv, flip), hv);
      }
    }
    for (int v = 0; v < V; ++v) {
      _mm512_store_si512(lo_out + 16 * v, lo[v]);
      _mm512_store_si512(hi_out + 16 * v, hi[v]);
    }
    for (uint32_t r = 0; r < 16 * V && n0 + r < n; ++r) {
      const int64_t acc = bias[n0 + r] + (int64_t{hi_out[r]} - 128 * sum_h) * 256 + lo_out[r];
      y[n0 + r] = requantize_s16(acc, mult[n0 + r], shift[n0 + r]);
    }
  }
}

}  // namespace

bool packed_fc_prototype(uint32_t k, uint32_t n, const TimeFn& time_us, PackedFcResult* out) {
  if (k % 4 != 0 || n % 128 != 0 || k > 8192 || !__builtin_cpu_supports("avx512vnni")) return false;
  std::vector<int8_t> w(uint64_t{n} * k);
  std::vector<int64_t> bias(n);
  std::vector<int32_t> mult(n, 1 << 30), shift(n, 40);
  std::vector<int16_t> x(k), want(n), got(n);
  uint64_t s = 12345;
  const auto next = [&] { return (s = s * 6364136223846793005ull + 1442695040888963407ull) >> 33; };
  for (int8_t& v : w) v = static_cast<int8_t>(static_cast<int64_t>(next() % 255) - 127);
  for (int16_t& v : x) v = static_cast<int16_t>(static_cast<int64_t>(next() % 65536) - 32768);
  for (int64_t& b : bias) b = static_cast<int64_t>(next() % 2000001) - 1000000;
  // [N/16][K/4][16][4]: channel block, tap group, channel, tap
  std::vector<int8_t> storage(w.size() + 64);
  int8_t* packed = storage.data() + (64 - reinterpret_cast<uintptr_t>(storage.data()) % 64) % 64;
  for (uint32_t c = 0; c < n; ++c) {
    for (uint32_t i = 0; i < k; ++i) {
      packed[((uint64_t{c / 16} * (k / 4) + i / 4) * 16 + c % 16) * 4 + i % 4] =
          w[uint64_t{c} * k + i];
    }
  }
  FullyConnectedParams p{};
  p.input_elements = k;
  p.output_elements = n;
  p.weights = w.data();
  p.bias = bias.data();
  p.multiplier = mult.data();
  p.shift = shift.data();
  p.act_min = -32768;
  p.act_max = 32767;
  kernel_set(kKernelSetReference)->fully_connected_16x8(p, x.data(), want.data());
  packed_fc16x8(packed, k, n, bias.data(), mult.data(), shift.data(), x.data(), got.data());
  out->equal = want == got;
  const KernelSet& fastest = *kernel_set(kernel_set_auto());
  out->row_major_us = time_us([&] { fastest.fully_connected_16x8(p, x.data(), got.data()); });
  out->packed_us = time_us([&] {
    packed_fc16x8(packed, k, n, bias.data(), mult.data(), shift.data(), x.data(), got.data());
  });
  return true;
}

}  // namespace dodont::bench
