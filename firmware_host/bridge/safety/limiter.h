// Joint command limiter: clamps a joint-space setpoint to the profile's limits and says what it
// changed. Kept apart from the transport so it can be tested and reused on its own.
#pragma once

#include <cmath>
#include <cstdint>

#include "profile/profile.h"

namespace dodont::bridge {

// Joint-space setpoint (rad, rad/s, Nm/rad, Nm*s/rad, Nm).
struct JointCommand {
  float q = 0, qd = 0, kp = 0, kd = 0, tau = 0;
};

struct JointLimits {
  float q_min = 0, q_max = 0;    // position_limits_rad
  float qd_max = 0;              // protocol v_max
  float kp_max = 0, kd_max = 0;  // protocol gain ranges
  float tau_max = 0;             // torque_limit_nm
};

// Bits of the fields enforce() changed.
enum LimitBit : uint32_t {
  kLimitQ = 1u << 0,
  kLimitQd = 1u << 1,
  kLimitKp = 1u << 2,
  kLimitKd = 1u << 3,
  kLimitTau = 1u << 4,
  kLimitNonFinite = 1u << 5,  // a NaN or infinity was replaced by a safe value
};

struct LimitResult {
  uint32_t bits = 0;
  bool clamped() const { return bits != 0; }
};

inline JointLimits joint_limits(const profile::MotorProfile& m) {
  return {m.position_min_rad, m.position_max_rad, m.ranges.v_max,
          m.ranges.kp_max,    m.ranges.kd_max,    m.torque_limit_nm};
}

namespace detail {
// Clamps v into [lo, hi]; a non-finite v becomes fallback (itself inside [lo, hi]).
inline void clamp_field(float& v, float lo, float hi, float fallback, uint32_t bit,
                        LimitResult* r) {
  if (!std::isfinite(v)) {
    v = fallback;
    r->bits |= bit | kLimitNonFinite;
  } else if (v < lo) {
    v = lo;
    r->bits |= bit;
  } else if (v > hi) {
    v = hi;
    r->bits |= bit;
  }
}
}  // namespace detail

// Clamps every field in place. A non-finite position also zeroes kp, so a garbage target cannot
// pull the joint anywhere; other non-finite fields become 0.
inline LimitResult enforce(const JointLimits& l, JointCommand* c) {
  LimitResult r;
  const float q_mid = 0.5f * (l.q_min + l.q_max);
  if (!std::isfinite(c->q)) c->kp = 0;
  detail::clamp_field(c->q, l.q_min, l.q_max, q_mid, kLimitQ, &r);
  detail::clamp_field(c->qd, -l.qd_max, l.qd_max, 0.0f, kLimitQd, &r);
  detail::clamp_field(c->kp, 0.0f, l.kp_max, 0.0f, kLimitKp, &r);
  detail::clamp_field(c->kd, 0.0f, l.kd_max, 0.0f, kLimitKd, &r);
  detail::clamp_field(c->tau, -l.tau_max, l.tau_max, 0.0f, kLimitTau, &r);
  return r;
}

}  // namespace dodont::bridge
