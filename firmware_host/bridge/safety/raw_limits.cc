// Integer command bounds from the profile, through the codec's own quantiser (raw_limits.h).
#include "bridge/safety/raw_limits.h"

#include <algorithm>

namespace dodont::bridge {
namespace {

// Inclusive codes of [lo, hi] (lo <= hi inside [-range_lo.. range_hi]): the smallest code whose
// value is >= lo and the largest whose value is <= hi (never outside the interval).
void code_bounds(float lo, float hi, float r_lo, float r_hi, int bits, uint16_t* c_lo,
                 uint16_t* c_hi) {
  uint32_t a = mit::float_to_uint(lo, r_lo, r_hi, bits);
  if (mit::uint_to_float(a, r_lo, r_hi, bits) < lo) ++a;
  uint32_t b = mit::float_to_uint(hi, r_lo, r_hi, bits);
  while (b > a && mit::uint_to_float(b, r_lo, r_hi, bits) > hi) --b;
  *c_lo = static_cast<uint16_t>(a);
  *c_hi = static_cast<uint16_t>(b < a ? a : b);
}

uint16_t clamp_code(uint16_t v, uint16_t lo, uint16_t hi, uint32_t bit, uint32_t* bits) {
  if (v < lo) {
    *bits |= bit;
    return lo;
  }
  if (v > hi) {
    *bits |= bit;
    return hi;
  }
  return v;
}

}  // namespace

RawLimits raw_limits(const profile::MotorProfile& m) {
  const mit::Ranges& r = m.ranges;
  const float d = static_cast<float>(m.direction);
  const float pa = d * (m.position_min_rad - m.offset_rad);
  const float pb = d * (m.position_max_rad - m.offset_rad);
  RawLimits l;
  code_bounds(std::min(pa, pb), std::max(pa, pb), -r.p_max, r.p_max, mit::kPositionBits, &l.p_lo,
              &l.p_hi);
  code_bounds(-r.v_max, r.v_max, -r.v_max, r.v_max, mit::kVelocityBits, &l.v_lo, &l.v_hi);
  uint16_t zero = 0;
  code_bounds(0, r.kp_max, 0, r.kp_max, mit::kGainBits, &zero, &l.kp_hi);
  code_bounds(0, r.kd_max, 0, r.kd_max, mit::kGainBits, &zero, &l.kd_hi);
  code_bounds(-m.torque_limit_nm, m.torque_limit_nm, -r.t_max, r.t_max, mit::kTorqueBits, &l.t_lo,
              &l.t_hi);
  return l;
}

uint32_t enforce_raw(const RawLimits& l, mit::CommandRaw* c) {
  uint32_t bits = 0;
  c->p = clamp_code(c->p, l.p_lo, l.p_hi, kLimitQ, &bits);
  c->v = clamp_code(c->v, l.v_lo, l.v_hi, kLimitQd, &bits);
  c->kp = clamp_code(c->kp, 0, l.kp_hi, kLimitKp, &bits);
  c->kd = clamp_code(c->kd, 0, l.kd_hi, kLimitKd, &bits);
  c->t = clamp_code(c->t, l.t_lo, l.t_hi, kLimitTau, &bits);
  return bits;
}

}  // namespace dodont::bridge
