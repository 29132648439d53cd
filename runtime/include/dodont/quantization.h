// Host-side quantisation arithmetic (double precision): multipliers and activation tables.
// The exporter computes these once and stores them in the file; the runtime never sees a scale.
#pragma once

#include <cstdint>
#include <vector>

namespace dodont {

// Real multiplier M in [2^-32, 2) to (m, s) with m in [2^30, 2^31) and s in [30, 62] such that
// m / 2^s is the closest such value to M. Returns false when M is outside that range.
bool quantize_multiplier(double real_multiplier, int32_t* multiplier, int32_t* shift);

// Rounding used for every table and weight: half away from zero (FORMAT.md §7).
int64_t round_half_away(double x);

enum class Activation { kTanh, kSigmoid, kElu };
double activation_apply(Activation a, double x);

// 256-entry s8 table: entry i holds round(f((i - 128 - zp_in) * s_in) / s_out) + zp_out, clamped.
std::vector<int8_t> make_table_s8(Activation a, double in_scale, int32_t in_zero_point,
                                  double out_scale, int32_t out_zero_point);
// 513-entry s16 table (zero points 0): entry i holds f((i - 256) * 128 * s_in) / s_out,
// rounded and clamped; the runtime interpolates the low 7 bits.
std::vector<int16_t> make_table_s16(Activation a, double in_scale, double out_scale);

}  // namespace dodont
