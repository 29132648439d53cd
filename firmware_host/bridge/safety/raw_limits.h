// The integer side of the command limits: for each MIT command field, the codes whose values lie
// inside the profile's limits, and a clamp into them. dodont-run's integer commands go through
// this on their way to the wire (Bridge::set_setpoint_raw); the runner builds its own bounds from
// the same function, so an in-range command is never changed.
#pragma once

#include <cstdint>

#include "bridge/safety/limiter.h"
#include "profile/profile.h"
#include "protocol/mit/codec.h"

namespace dodont::bridge {

// Integer bounds of each MIT command field (inclusive codes, motor space): the codes whose values
// lie inside the profile's joint limits, |v| <= v_max, gains in range, |t| <= torque_limit_nm.
struct RawLimits {
  uint16_t p_lo = 0, p_hi = 0xFFFF, v_lo = 0, v_hi = 0xFFF, kp_hi = 0xFFF, kd_hi = 0xFFF;
  uint16_t t_lo = 0, t_hi = 0xFFF;
};
RawLimits raw_limits(const profile::MotorProfile& m);
// Clamps every field into l; returns the LimitBit mask of the fields it changed.
uint32_t enforce_raw(const RawLimits& l, mit::CommandRaw* c);

}  // namespace dodont::bridge
