// Encoder plausibility checks (encoder_check.h).
#include "bridge/safety/encoder_check.h"

#include <algorithm>
#include <bit>
#include <cmath>

namespace dodont::bridge {

EncoderVerdict check_encoder_reply(const profile::EncoderChecks& ec, const mit::Ranges& r,
                                   int64_t period_ns, const mit::CommandRaw& sent,
                                   const mit::ReplyRaw& raw, int64_t t_ns, bool active,
                                   EncoderTrack* track) {
  EncoderTrack& e = *track;
  EncoderVerdict out;
  const float p = mit::uint_to_float(raw.p, -r.p_max, r.p_max, mit::kPositionBits);
  const float v = mit::uint_to_float(raw.v, -r.v_max, r.v_max, mit::kVelocityBits);
  const float cmd_p = mit::uint_to_float(sent.p, -r.p_max, r.p_max, mit::kPositionBits);
  if (!e.have) {
    e = {true, raw.p, p, v, t_ns, 0, cmd_p, std::fabs(v), 0};
    return out;
  }
  const int64_t dt_ns = t_ns - e.t_ns;
  const double dt = static_cast<double>(dt_ns) * 1e-9;
  const float jump = p - e.p_rad;
  // Implausible: a jump no motor can make in dt, or dp/dt disagreeing with the reported velocity.
  bool bad = false;
  bool impossible = false;
  if (dt_ns > 0 && std::fabs(jump) > r.v_max * dt + ec.jump_margin_rad) impossible = bad = true;
  if (!bad && 2 * dt_ns >= period_ns && dt_ns <= 4 * period_ns) {
    const double mean_v = 0.5 * (double{v} + e.v);
    if (std::fabs(jump / dt - mean_v) > ec.velocity_error_rad_s) bad = true;
  }
  const uint32_t mask =
      ec.implausible_window >= 32 ? 0xFFFFFFFFu : (1u << ec.implausible_window) - 1u;
  e.bad = ((e.bad << 1) | (bad ? 1u : 0u)) & mask;
  out.inconsistent = bad;
  // Stuck: same code while the command or the reported velocity says the shaft is moving.
  if (raw.p != e.p) {
    e.unchanged = 0;
    e.cmd_ref = cmd_p;
    e.min_abs_v = std::fabs(v);
  } else {
    ++e.unchanged;
    e.min_abs_v = std::min(e.min_abs_v, std::fabs(v));
  }
  e.p = raw.p;
  e.p_rad = p;
  e.v = v;
  e.t_ns = t_ns;
  if (!active) return out;
  if (impossible) {
    out.fault = EncoderFault::kImplausible;
    out.detail = static_cast<int32_t>(jump * 1000.0f);
    return out;
  }
  if (ec.implausible_count > 0 && std::popcount(e.bad) >= ec.implausible_count) {
    out.fault = EncoderFault::kImplausible;
    out.detail = std::popcount(e.bad);
    return out;
  }
  if (ec.stuck_replies > 0 && e.unchanged >= ec.stuck_replies) {
    const bool commanded = sent.kp > 0 && std::fabs(cmd_p - e.cmd_ref) > ec.stuck_motion_rad;
    const bool reported = e.min_abs_v >= ec.stuck_velocity_rad_s;
    if (commanded || reported) {
      out.fault = EncoderFault::kStuck;
      out.detail = e.unchanged;
    }
  }
  return out;
}

}  // namespace dodont::bridge
