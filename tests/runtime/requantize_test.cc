// The requantisation primitive against a 128-bit oracle, and the host-side multiplier and table
// helpers that feed it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "dodont/model_file.h"
#include "dodont/quantization.h"
#include "kernels/reference/requantize.h"
#include "support/model_builders.h"

namespace dodont {
namespace {

#if defined(__SIZEOF_INT128__)
int64_t oracle(int64_t acc, int32_t m, int32_t s) {
  const __int128 p = static_cast<__int128>(acc) * m + (static_cast<__int128>(1) << (s - 1));
  return static_cast<int64_t>(p >> s);  // arithmetic shift: floor
}

TEST(Requantize, MatchesOracleOnRandomDomain) {
  testing::Rng rng(7);
  for (int i = 0; i < 2000000; ++i) {
    const int64_t bound = (int64_t{1} << rng.uniform(1, 47)) - 1;
    const int64_t acc = rng.uniform(-bound, bound);
    const int32_t m =
        static_cast<int32_t>(rng.uniform(format::kMultiplierMin, format::kMultiplierMax));
    const int32_t s = static_cast<int32_t>(rng.uniform(format::kShiftMin, format::kShiftMax));
    ASSERT_EQ(ref::requantize(acc, m, s), oracle(acc, m, s)) << acc << " " << m << " " << s;
  }
}

TEST(Requantize, MatchesOracleAtTheDomainEdges) {
  const int64_t accs[] = {0,
                          1,
                          -1,
                          2,
                          -2,
                          (int64_t{1} << 47) - 1,
                          -((int64_t{1} << 47) - 1),
                          (int64_t{1} << 30),
                          -(int64_t{1} << 30),
                          (int64_t{1} << 30) - 1,
                          INT32_MAX,
                          INT32_MIN,
                          12345678901,
                          -12345678901};
  const int32_t ms[] = {1 << 30, (1 << 30) + 1, INT32_MAX, INT32_MAX - 1, 1518500250};
  for (int64_t acc : accs) {
    for (int32_t m : ms) {
      for (int32_t s = format::kShiftMin; s <= format::kShiftMax; ++s) {
        ASSERT_EQ(ref::requantize(acc, m, s), oracle(acc, m, s)) << acc << " " << m << " " << s;
      }
    }
  }
}
#endif

TEST(Requantize, TiesRoundUp) {
  // m / 2^s = 1/2 exactly: x/2 with ties toward +infinity
  const int32_t m = 1 << 30;
  EXPECT_EQ(ref::requantize(3, m, 31), 2);    // 1.5 -> 2
  EXPECT_EQ(ref::requantize(-3, m, 31), -1);  // -1.5 -> -1
  EXPECT_EQ(ref::requantize(-5, m, 31), -2);  // -2.5 -> -2
  EXPECT_EQ(ref::requantize(5, m, 31), 3);    // 2.5 -> 3
  EXPECT_EQ(ref::requantize(7, m, 30), 7);    // multiplier 1
}

TEST(Requantize, ClampAddsZeroPointThenClamps) {
  const int32_t m = 1 << 30;
  EXPECT_EQ(ref::requantize_clamp(1000, m, 31, 10, -128, 127), 127);
  EXPECT_EQ(ref::requantize_clamp(-1000, m, 31, 10, -128, 127), -128);
  EXPECT_EQ(ref::requantize_clamp(20, m, 31, 10, -128, 127), 20);
  EXPECT_EQ(ref::requantize_clamp(20, m, 31, 10, 25, 127), 25);
}

TEST(QuantizeMultiplier, RepresentsTheRealMultiplierClosely) {
  for (double real : {1e-9, 0.000123, 0.25, 0.5, 0.7071, 0.999999999, 1.0, 1.5, 1.9999}) {
    int32_t m = 0, s = 0;
    ASSERT_TRUE(quantize_multiplier(real, &m, &s)) << real;
    EXPECT_GE(m, format::kMultiplierMin);
    EXPECT_LE(m, format::kMultiplierMax);
    EXPECT_GE(s, format::kShiftMin);
    EXPECT_LE(s, format::kShiftMax);
    EXPECT_NEAR(std::ldexp(static_cast<double>(m), -s) / real, 1.0, 1e-9);
  }
}

TEST(QuantizeMultiplier, RejectsOutOfRange) {
  int32_t m, s;
  EXPECT_FALSE(quantize_multiplier(2.0, &m, &s));
  EXPECT_FALSE(quantize_multiplier(1e-12, &m, &s));
  EXPECT_FALSE(quantize_multiplier(-0.5, &m, &s));
  EXPECT_FALSE(quantize_multiplier(std::nan(""), &m, &s));
}

TEST(Tables, TanhS16IsOddAndSaturates) {
  const std::vector<int16_t> t = make_table_s16(Activation::kTanh, 1.0 / 4096, 1.0 / 32768);
  ASSERT_EQ(t.size(), 513u);
  EXPECT_EQ(t[256], 0);
  EXPECT_EQ(t[0], -32768);   // tanh(-8) * 32768 rounds to -32768
  EXPECT_EQ(t[512], 32767);  // clamped
  // odd where the clamp to 32767 does not cut the positive side
  for (int i = 1; i < 256; ++i) EXPECT_EQ(t[256 + i], std::min(32767, -t[256 - i])) << i;
  for (int i = 1; i < 513; ++i) EXPECT_GE(t[i], t[i - 1]) << i;  // monotonic
}

TEST(Tables, SigmoidS8MapsZeroToTheMiddle) {
  const std::vector<int8_t> t = make_table_s8(Activation::kSigmoid, 1.0 / 16, 0, 1.0 / 256, -128);
  ASSERT_EQ(t.size(), 256u);
  EXPECT_EQ(t[128], 0);  // sigmoid(0) = 0.5 -> 128 - 128
  EXPECT_EQ(t[0], -128 + static_cast<int>(std::round(256.0 / (1.0 + std::exp(8.0)))));
  EXPECT_EQ(t[255], 127);
}

}  // namespace
}  // namespace dodont
