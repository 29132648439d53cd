// Host-side quantisation arithmetic: multipliers and activation tables, in double.
#include "dodont/quantization.h"

#include <cmath>

#include "dodont/model_file.h"

namespace dodont {

bool quantize_multiplier(double real_multiplier, int32_t* multiplier, int32_t* shift) {
  if (!(real_multiplier >= std::ldexp(1.0, -32)) || !(real_multiplier < 2.0)) return false;
  int exponent = 0;
  const double q = std::frexp(real_multiplier, &exponent);  // q in [0.5, 1)
  int64_t m = std::llround(q * 2147483648.0);               // q * 2^31, in [2^30, 2^31]
  int s = 31 - exponent;
  if (m == (int64_t{1} << 31)) {  // rounding reached 2^31: halve it
    m >>= 1;
    --s;
  }
  if (s < format::kShiftMin || s > format::kShiftMax) return false;
  *multiplier = static_cast<int32_t>(m);
  *shift = s;
  return true;
}

int64_t round_half_away(double x) {
  return static_cast<int64_t>(std::round(x));
}

double activation_apply(Activation a, double x) {
  switch (a) {
    case Activation::kTanh:
      return std::tanh(x);
    case Activation::kSigmoid:
      return 1.0 / (1.0 + std::exp(-x));
    case Activation::kElu:
      return x > 0 ? x : std::expm1(x);
  }
  return 0;
}

namespace {
int64_t clamp64(int64_t v, int64_t lo, int64_t hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}
}  // namespace

std::vector<int8_t> make_table_s8(Activation a, double in_scale, int32_t in_zero_point,
                                  double out_scale, int32_t out_zero_point) {
  std::vector<int8_t> table(format::kTableEntriesS8);
  for (int i = 0; i < 256; ++i) {
    const double x = (i - 128 - in_zero_point) * in_scale;
    const int64_t y = round_half_away(activation_apply(a, x) / out_scale) + out_zero_point;
    table[i] = static_cast<int8_t>(clamp64(y, -128, 127));
  }
  return table;
}

std::vector<int16_t> make_table_s16(Activation a, double in_scale, double out_scale) {
  std::vector<int16_t> table(format::kTableEntriesS16);
  for (int i = 0; i < 513; ++i) {
    const double x = (i - 256) * 128.0 * in_scale;
    const int64_t y = round_half_away(activation_apply(a, x) / out_scale);
    table[i] = static_cast<int16_t>(clamp64(y, -32768, 32767));
  }
  return table;
}

}  // namespace dodont
