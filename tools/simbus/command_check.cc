// Joint-space limit check of received MIT command frames.
#include "command_check.h"

#include <cmath>
#include <cstdio>

#include "protocol/mit/codec.h"

namespace dodont::simbus {

bool command_within_limits(const profile::MotorProfile& m, const uint8_t data[8], char* why,
                           size_t why_size) {
  const mit::Ranges& r = m.ranges;
  const mit::Command c = mit::dequantize(r, mit::unpack_command(data));
  const float d = static_cast<float>(m.direction);
  const float q = d * c.p + m.offset_rad;
  const float tau = d * c.t;
  const float q_tol = 1.5f * 2.0f * r.p_max / 65535.0f;
  const float t_tol = 1.5f * 2.0f * r.t_max / 4095.0f;
  // With kp = 0 the target exerts nothing (zero-gain polls, damping): only a pulling target counts.
  if (c.kp > 0 && (q < m.position_min_rad - q_tol || q > m.position_max_rad + q_tol)) {
    std::snprintf(why, why_size, "q_des %.4f rad outside [%.4f, %.4f] (kp %.2f)",
                  static_cast<double>(q), static_cast<double>(m.position_min_rad),
                  static_cast<double>(m.position_max_rad), static_cast<double>(c.kp));
    return false;
  }
  if (std::fabs(tau) > m.torque_limit_nm + t_tol) {
    std::snprintf(why, why_size, "tau_ff %.3f Nm beyond +-%.3f", static_cast<double>(tau),
                  static_cast<double>(m.torque_limit_nm));
    return false;
  }
  return true;
}

}  // namespace dodont::simbus
