// Every optimised kernel set against the scalar reference, byte for byte: random shapes, ragged
// tails, extreme values and the worst-case accumulation depth.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "dodont/quantization.h"
#include "dodont/runtime.h"
#include "kernels/kernel_set.h"
#include "kernels/reference/conv2d_8x8.h"
#include "kernels/reference/elementwise.h"
#include "kernels/reference/fully_connected.h"
#include "support/model_builders.h"

namespace dodont {
namespace {

using testing::Rng;

struct FcCase {
  std::vector<int8_t> weights;
  std::vector<int16_t> weights16;
  std::vector<int64_t> bias64;
  std::vector<int32_t> bias32, mult, shift;
  FullyConnectedParams p{};
};

// extreme = 0: random; 1: all weights and inputs at the positive extreme; 2: alternating signs.
FcCase make_fc(Rng& rng, uint32_t k, uint32_t n, bool is16, int extreme) {
  FcCase c;
  c.weights.resize(uint64_t{n} * k);
  for (size_t i = 0; i < c.weights.size(); ++i) {
    c.weights[i] = extreme == 1   ? int8_t{-127}
                   : extreme == 2 ? int8_t(i % 2 ? 127 : -127)
                                  : int8_t(rng.uniform(-127, 127));
  }
  c.bias64.resize(n);
  c.bias32.resize(n);
  c.mult.resize(n);
  c.shift.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    c.bias64[i] = rng.uniform(-(int64_t{1} << 40), int64_t{1} << 40) / (extreme ? 1024 : 1);
    c.bias32[i] = static_cast<int32_t>(rng.uniform(-100000, 100000));
    c.mult[i] = static_cast<int32_t>(rng.uniform(int64_t{1} << 30, (int64_t{1} << 31) - 1));
    c.shift[i] = static_cast<int32_t>(rng.uniform(is16 ? 36 : 34, is16 ? 50 : 44));
  }
  c.p.input_elements = k;
  c.p.output_elements = n;
  c.p.weights = c.weights.data();
  c.p.bias = is16 ? static_cast<const void*>(c.bias64.data()) : c.bias32.data();
  c.p.multiplier = c.mult.data();
  c.p.shift = c.shift.data();
  c.p.output_zero_point = is16 ? 0 : static_cast<int32_t>(rng.uniform(-128, 127));
  c.p.act_min = is16 ? -32768 : -128;
  c.p.act_max = is16 ? 32767 : 127;
  return c;
}

// A 16x16 case: the 16x8 case's bias and requantisation with int16 weights in [-32767, 32767]
// (extreme 1: all at -32767, so every vpmaddwd pair meets -32767 * -32768 twice: 2^31 - 2^16).
// Biases are scaled down so that deep rows stay inside the loader's 2^47 accumulator bound.
FcCase make_fc16x16(Rng& rng, uint32_t k, uint32_t n, int extreme) {
  FcCase c = make_fc(rng, k, n, true, extreme);
  c.weights16.resize(uint64_t{n} * k);
  for (size_t i = 0; i < c.weights16.size(); ++i) {
    c.weights16[i] = extreme == 1   ? int16_t{-32767}
                     : extreme == 2 ? int16_t(i % 2 ? 32767 : -32767)
                                    : int16_t(rng.uniform(-32767, 32767));
  }
  for (uint32_t i = 0; i < n; ++i) c.shift[i] = static_cast<int32_t>(rng.uniform(44, 58));
  c.p.weights = nullptr;
  c.p.weights16 = c.weights16.data();
  return c;
}

template <typename T>
std::vector<T> random_input(Rng& rng, uint32_t k, int extreme) {
  std::vector<T> x(k);
  const int64_t lo = sizeof(T) == 2 ? -32768 : -128, hi = sizeof(T) == 2 ? 32767 : 127;
  for (uint32_t i = 0; i < k; ++i)
    x[i] = static_cast<T>(extreme == 1   ? lo
                          : extreme == 2 ? (i % 2 ? lo : hi)
                                         : rng.uniform(lo, hi));
  return x;
}

class KernelEquivalence : public ::testing::TestWithParam<int> {
 protected:
  const KernelSet& set() const { return *kernel_set(GetParam()); }
};

TEST_P(KernelEquivalence, FullyConnected16x8) {
  Rng rng(100 + GetParam());
  // shapes: tiny, ragged, the policy's, and deep enough to cross every int32 widening boundary
  const uint32_t ks[] = {1,  3,  7,   15,  16,  17,  31,  33,   63,   64,
                         65, 85, 127, 255, 256, 257, 513, 1024, 1031, 4099};
  const uint32_t ns[] = {1, 2, 3, 5, 12, 17, 64};
  for (uint32_t k : ks) {
    for (uint32_t n : ns) {
      for (int extreme = 0; extreme < 3; ++extreme) {
        FcCase c = make_fc(rng, k, n, true, extreme);
        const std::vector<int16_t> x = random_input<int16_t>(rng, k, extreme);
        std::vector<int16_t> want(n + 8, 0x5A5A), got(n + 8, 0x5A5A);
        ref::fully_connected_16x8(c.p, x.data(), want.data());
        set().fully_connected_16x8(c.p, x.data(), got.data());
        ASSERT_EQ(std::memcmp(want.data(), got.data(), got.size() * 2), 0)
            << set().name << " k=" << k << " n=" << n << " extreme=" << extreme;
      }
    }
  }
}

TEST_P(KernelEquivalence, FullyConnected16x16) {
  Rng rng(600 + GetParam());
  // odd K, K around and between the vector widths (8 NEON, 16 AVX2, 32 AVX-512), deep rows
  const uint32_t ks[] = {1,  2,  3,  7,  8,  9,   15,  16,  17,  23,   31,   32,   33,
                         47, 63, 64, 65, 85, 127, 255, 256, 257, 1031, 4099, 8192, 8193};
  const uint32_t ns[] = {1, 2, 3, 4, 5, 12, 17, 64, 65};
  for (uint32_t k : ks) {
    for (uint32_t n : ns) {
      for (int extreme = 0; extreme < 3; ++extreme) {
        FcCase c = make_fc16x16(rng, k, n, extreme);
        const std::vector<int16_t> x = random_input<int16_t>(rng, k, extreme);
        std::vector<int16_t> want(n + 8, 0x5A5A), got(n + 8, 0x5A5A);
        ref::fully_connected_16x16(c.p, x.data(), want.data());
        set().fully_connected_16x16(c.p, x.data(), got.data());
        ASSERT_EQ(std::memcmp(want.data(), got.data(), got.size() * 2), 0)
            << set().name << " k=" << k << " n=" << n << " extreme=" << extreme;
      }
    }
  }
  // random shapes
  for (int trial = 0; trial < 200; ++trial) {
    const uint32_t k = static_cast<uint32_t>(rng.uniform(1, 700));
    const uint32_t n = static_cast<uint32_t>(rng.uniform(1, 140));
    FcCase c = make_fc16x16(rng, k, n, trial % 3);
    const std::vector<int16_t> x = random_input<int16_t>(rng, k, trial % 3);
    std::vector<int16_t> want(n, 0), got(n, 1);
    ref::fully_connected_16x16(c.p, x.data(), want.data());
    set().fully_connected_16x16(c.p, x.data(), got.data());
    ASSERT_EQ(want, got) << set().name << " trial " << trial << " k=" << k << " n=" << n;
  }
}

TEST_P(KernelEquivalence, FullyConnected8x8) {
  Rng rng(200 + GetParam());
  const uint32_t ks[] = {1, 3, 15, 16, 17, 31, 32, 33, 63, 64, 65, 100, 256, 1024, 1031, 4099};
  const uint32_t ns[] = {1, 2, 3, 7, 16, 33};
  for (uint32_t k : ks) {
    for (uint32_t n : ns) {
      for (int extreme = 0; extreme < 3; ++extreme) {
        FcCase c = make_fc(rng, k, n, false, extreme);
        const std::vector<int8_t> x = random_input<int8_t>(rng, k, extreme);
        std::vector<int8_t> want(n + 8, 0x5A), got(n + 8, 0x5A);
        ref::fully_connected_8x8(c.p, x.data(), want.data());
        set().fully_connected_8x8(c.p, x.data(), got.data());
        ASSERT_EQ(std::memcmp(want.data(), got.data(), got.size()), 0)
            << set().name << " k=" << k << " n=" << n << " extreme=" << extreme;
      }
    }
  }
}

TEST_P(KernelEquivalence, Conv2d8x8) {
  Rng rng(300 + GetParam());
  for (int trial = 0; trial < 120; ++trial) {
    Conv2dParams p{};
    p.in_h = static_cast<uint32_t>(rng.uniform(1, 20));
    p.in_w = static_cast<uint32_t>(rng.uniform(1, 20));
    p.in_c = static_cast<uint32_t>(rng.uniform(1, 40));
    p.kernel_h = static_cast<uint32_t>(rng.uniform(1, 5));
    p.kernel_w = static_cast<uint32_t>(rng.uniform(1, 5));
    p.stride_h = static_cast<uint32_t>(rng.uniform(1, 3));
    p.stride_w = static_cast<uint32_t>(rng.uniform(1, 3));
    p.pad_h = static_cast<uint32_t>(rng.uniform(0, 2));
    p.pad_w = static_cast<uint32_t>(rng.uniform(0, 2));
    if (p.in_h + 2 * p.pad_h < p.kernel_h || p.in_w + 2 * p.pad_w < p.kernel_w) continue;
    p.out_h = (p.in_h + 2 * p.pad_h - p.kernel_h) / p.stride_h + 1;
    p.out_w = (p.in_w + 2 * p.pad_w - p.kernel_w) / p.stride_w + 1;
    p.out_c = static_cast<uint32_t>(rng.uniform(1, 40));
    p.input_zero_point = static_cast<int32_t>(rng.uniform(-128, 127));
    const int extreme = trial % 3;
    const uint64_t taps = uint64_t{p.kernel_h} * p.kernel_w * p.in_c;
    FcCase c = make_fc(rng, static_cast<uint32_t>(taps), p.out_c, false, extreme);
    p.weights = c.weights.data();
    p.bias = c.bias32.data();
    p.multiplier = c.mult.data();
    p.shift = c.shift.data();
    p.output_zero_point = c.p.output_zero_point;
    p.act_min = static_cast<int32_t>(rng.uniform(-128, 0));
    p.act_max = 127;
    const std::vector<int8_t> x = random_input<int8_t>(rng, p.in_h * p.in_w * p.in_c, extreme);
    const size_t out = uint64_t{p.out_h} * p.out_w * p.out_c;
    std::vector<int8_t> want(out + 8, 0x5A), got(out + 8, 0x5A);
    ref::conv2d_8x8(p, x.data(), want.data());
    set().conv2d_8x8(p, x.data(), got.data());
    ASSERT_EQ(std::memcmp(want.data(), got.data(), got.size()), 0)
        << set().name << " trial " << trial << ": " << p.in_h << "x" << p.in_w << "x" << p.in_c
        << " k" << p.kernel_h << "x" << p.kernel_w << " s" << p.stride_h << "," << p.stride_w
        << " p" << p.pad_h << "," << p.pad_w << " -> " << p.out_c;
  }
}

// Right at and past the int32 widening boundaries of the 16x8 kernels (AVX2: 256 x 16 terms per
// block, AVX-512: 256 x 32) with every term at its extreme, and many rows (several row blocks).
TEST_P(KernelEquivalence, FullyConnected16x8DeepExtremes) {
  Rng rng(400 + GetParam());
  const uint32_t ks[] = {4095, 4096, 4097, 4111, 8191, 8192, 8193, 8223, 16385, 20000};
  for (uint32_t k : ks) {
    for (int extreme = 1; extreme < 3; ++extreme) {
      const uint32_t n = k % 2 ? 5 : 3;
      FcCase c = make_fc(rng, k, n, true, extreme);
      const std::vector<int16_t> x = random_input<int16_t>(rng, k, extreme);
      std::vector<int16_t> want(n, 0), got(n, 1);
      ref::fully_connected_16x8(c.p, x.data(), want.data());
      set().fully_connected_16x8(c.p, x.data(), got.data());
      ASSERT_EQ(want, got) << set().name << " k=" << k << " extreme=" << extreme;
    }
  }
  for (uint32_t n : {65u, 130u, 257u}) {
    FcCase c = make_fc(rng, 85, n, true, 0);
    const std::vector<int16_t> x = random_input<int16_t>(rng, 85, 0);
    std::vector<int16_t> want(n, 0), got(n, 1);
    ref::fully_connected_16x8(c.p, x.data(), want.data());
    set().fully_connected_16x8(c.p, x.data(), got.data());
    ASSERT_EQ(want, got) << set().name << " n=" << n;
  }
}

// 8x8 rows so deep that the VNNI kernels' unsigned-activation sums (x + 128) wrap int32 although
// the true accumulator stays inside the loader's bound |bias| + 128 * sum|w| < 2^31.
TEST_P(KernelEquivalence, FullyConnected8x8DeepWrapping) {
  Rng rng(500 + GetParam());
  for (uint32_t k : {66000u, 100001u}) {
    for (int pattern = 0; pattern < 3; ++pattern) {
      const uint32_t n = 5;
      FcCase c = make_fc(rng, k, n, false, 0);
      std::vector<int8_t> x(k);
      for (uint32_t i = 0; i < k; ++i) {
        // 0: w = -127, x = 127 (flipped sum -> -2^31 - ...); 1: w = 127, x = 127; 2: x = -128
        c.weights[i] = static_cast<int8_t>(pattern == 0 ? -127 : 127);
        x[i] = static_cast<int8_t>(pattern == 2 ? -128 : 127);
      }
      for (uint64_t i = k; i < c.weights.size(); ++i) c.weights[i] = c.weights[i % k];
      ASSERT_LT(int64_t{128} * 127 * k + 100000, int64_t{1} << 31);
      std::vector<int8_t> want(n, 0), got(n, 1);
      ref::fully_connected_8x8(c.p, x.data(), want.data());
      set().fully_connected_8x8(c.p, x.data(), got.data());
      ASSERT_EQ(want, got) << set().name << " k=" << k << " pattern=" << pattern;
    }
  }
  for (uint32_t n : {65u, 130u, 257u}) {
    FcCase c = make_fc(rng, 1024, n, false, 0);
    const std::vector<int8_t> x = random_input<int8_t>(rng, 1024, 0);
    std::vector<int8_t> want(n, 0), got(n, 1);
    ref::fully_connected_8x8(c.p, x.data(), want.data());
    set().fully_connected_8x8(c.p, x.data(), got.data());
    ASSERT_EQ(want, got) << set().name << " n=" << n;
  }
}

// The CNN scorer's layer shapes (valid, k4 s2), more output channels than one block, and patches
// deeper than the kernels' patch buffer (8192 taps), with and without padding; for the AVX-512
// channel-lane path: 1, 2 and 4 channel vectors, partly empty blocks, padded windows.
TEST_P(KernelEquivalence, Conv2d8x8ScorerShapesAndDeepPatches) {
  Rng rng(600 + GetParam());
  struct Shape {
    uint32_t h, w, c, k, stride, pad, out_c;
  };
  const Shape shapes[] = {
      {20, 20, 6, 4, 2, 0, 32},  {14, 14, 32, 4, 2, 0, 64}, {6, 6, 128, 4, 2, 0, 256},
      {7, 5, 33, 3, 1, 1, 70},   {5, 6, 530, 4, 2, 1, 6},   {4, 4, 1100, 4, 1, 0, 3},
      {3, 3, 7, 3, 1, 1, 131},   {9, 9, 8, 3, 1, 1, 40},    {10, 10, 4, 4, 2, 2, 17},
      {12, 12, 16, 3, 1, 1, 64}, {6, 6, 128, 4, 1, 0, 20},  {8, 8, 36, 3, 1, 1, 200}};
  for (const Shape& sh : shapes) {
    for (int extreme = 0; extreme < 3; ++extreme) {
      Conv2dParams p{};
      p.in_h = sh.h;
      p.in_w = sh.w;
      p.in_c = sh.c;
      p.kernel_h = p.kernel_w = sh.k;
      p.stride_h = p.stride_w = sh.stride;
      p.pad_h = p.pad_w = sh.pad;
      p.out_h = (p.in_h + 2 * p.pad_h - p.kernel_h) / p.stride_h + 1;
      p.out_w = (p.in_w + 2 * p.pad_w - p.kernel_w) / p.stride_w + 1;
      p.out_c = sh.out_c;
      p.input_zero_point = extreme == 1 ? -128 : static_cast<int32_t>(rng.uniform(-128, 127));
      FcCase c = make_fc(rng, sh.k * sh.k * sh.c, p.out_c, false, extreme);
      p.weights = c.weights.data();
      p.bias = c.bias32.data();
      p.multiplier = c.mult.data();
      p.shift = c.shift.data();
      p.output_zero_point = c.p.output_zero_point;
      p.act_min = -128;
      p.act_max = 127;
      const std::vector<int8_t> x = random_input<int8_t>(rng, p.in_h * p.in_w * p.in_c, extreme);
      const size_t out = uint64_t{p.out_h} * p.out_w * p.out_c;
      std::vector<int8_t> want(out, 0), got(out, 1);
      ref::conv2d_8x8(p, x.data(), want.data());
      set().conv2d_8x8(p, x.data(), got.data());
      ASSERT_EQ(want, got) << set().name << " " << sh.h << "x" << sh.w << "x" << sh.c << " k"
                           << sh.k << " s" << sh.stride << " p" << sh.pad << " -> " << sh.out_c
                           << " extreme=" << extreme;
    }
  }
}

// Every int16 input through random and extreme 513-entry tables (steepest slopes both ways,
// +-32768 deltas), at every start offset and length up to 40 (ragged tails of every width).
TEST_P(KernelEquivalence, LookupS16AllInputs) {
  Rng rng(700 + GetParam());
  std::vector<int16_t> x(65536);
  for (size_t i = 0; i < x.size(); ++i) x[i] = static_cast<int16_t>(int64_t(i) - 32768);
  for (int pattern = 0; pattern < 3; ++pattern) {
    std::vector<int16_t> table(513);
    for (size_t i = 0; i < table.size(); ++i) {
      table[i] = static_cast<int16_t>(pattern == 0   ? rng.uniform(-32768, 32767)
                                      : pattern == 1 ? (i % 2 ? 32767 : -32768)
                                                     : (i < 256 ? -32768 : 32767));
    }
    std::vector<int16_t> want(x.size()), got(x.size() + 16, 0x5A5A);
    ref::lookup_s16(table.data(), x.data(), want.data(), x.size());
    set().lookup_s16(table.data(), x.data(), got.data(), x.size());
    ASSERT_EQ(std::memcmp(want.data(), got.data(), want.size() * 2), 0) << set().name;
    ASSERT_EQ(got[x.size()], 0x5A5A) << set().name << " wrote past the end";
    for (uint64_t start = 0; start < 17; ++start) {
      for (uint64_t n = 0; n <= 40; ++n) {
        std::vector<int16_t> out(n + 16, 0x5A5A), expect(n + 16, 0x5A5A);
        ref::lookup_s16(table.data(), x.data() + 1000 + start, expect.data(), n);
        set().lookup_s16(table.data(), x.data() + 1000 + start, out.data(), n);
        ASSERT_EQ(out, expect) << set().name << " start=" << start << " n=" << n;
      }
    }
  }
}

TEST_P(KernelEquivalence, LookupS8AllInputs) {
  Rng rng(800 + GetParam());
  std::vector<int8_t> table(256);
  for (int8_t& t : table) t = static_cast<int8_t>(rng.uniform(-128, 127));
  std::vector<int8_t> x(256 * 3 + 5);
  for (size_t i = 0; i < x.size(); ++i) x[i] = static_cast<int8_t>(int64_t(i * 7 % 256) - 128);
  for (uint64_t n = 0; n <= x.size(); n += n < 70 ? 1 : 37) {
    std::vector<int8_t> want(n + 64, 0x5A), got(n + 64, 0x5A);
    ref::lookup_s8(table.data(), x.data(), want.data(), n);
    set().lookup_s8(table.data(), x.data(), got.data(), n);
    ASSERT_EQ(want, got) << set().name << " n=" << n;
  }
}

std::string set_name(const ::testing::TestParamInfo<int>& info) {
  return kernel_set(info.param)->name;
}

INSTANTIATE_TEST_SUITE_P(AllSets, KernelEquivalence, ::testing::Range(0, kernel_set_count()),
                         set_name);

TEST(KernelSets, ReferenceIsAlwaysFirstAndAutoIsTheLast) {
  ASSERT_GE(kernel_set_count(), 1);
  EXPECT_STREQ(kernel_set(kKernelSetReference)->name, "reference");
  EXPECT_EQ(kernel_set_auto(), kernel_set_count() - 1);
  EXPECT_EQ(kernel_set(kernel_set_count()), nullptr);
  EXPECT_EQ(kernel_set(-1), nullptr);
  // listed once: the same pointers on every call, and every set found by its name
  for (int i = 0; i < kernel_set_count(); ++i) {
    EXPECT_EQ(kernel_set(i), kernel_set(i));
    EXPECT_EQ(kernel_set_find(kernel_set(i)->name), i);
  }
  EXPECT_EQ(kernel_set_find("avx9000"), -1);
  EXPECT_EQ(kernel_set_find(nullptr), -1);
  // the public listing and selection by name
  ASSERT_EQ(kernels_count(), kernel_set_count());
  EXPECT_STREQ(kernels_name(kernels_count() - 1), kernels_auto_name());
  EXPECT_EQ(kernels_name(kernels_count()), nullptr);
  State s{};
  Error err;
  for (int i = kernels_count() - 1; i >= 0; --i) {
    ASSERT_EQ(state_use_kernels(s, kernels_name(i), &err), Status::kOk) << err.message;
    EXPECT_EQ(s.kernels, i);
  }
  EXPECT_EQ(state_use_kernels(s, "avx9000", &err), Status::kNotFound);
  EXPECT_NE(std::strstr(err.message, "avx9000"), nullptr) << err.message;
  EXPECT_EQ(s.kernels, 0) << "a failed selection must leave the state as it was";
#if defined(__x86_64__)
  if (__builtin_cpu_supports("avx2")) {
    EXPECT_GE(kernel_set_count(), 2) << "this CPU has AVX2 but no AVX2 kernel set was built";
  }
#endif
}

}  // namespace
}  // namespace dodont
