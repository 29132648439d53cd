// Encoder plausibility of one motor from its replies (motor space), the rule bridge.h states:
//   stuck        the position code is identical in encoder.stuck_replies replies in a row while
//                the joint must be moving (the commanded target moved more than stuck_motion_rad
//                since the code froze, with kp > 0, or every frozen reply reported |v| >=
//                stuck_velocity_rad_s);
//   implausible  a jump between consecutive replies larger than v_max * dt + jump_margin_rad (at
//                once), or implausible_count of the last implausible_window replies with
//                |dp/dt - mean(v)| > velocity_error_rad_s (checked when period/2 <= dt <= 4
//                periods; dt from receive stamps).
// A pure function of the profile's checks, the motor's ranges, the last command sent and the
// reply: the bridge decides what a fault does (damping, then kFault).
#pragma once

#include <cstdint>

#include "profile/profile.h"
#include "protocol/mit/codec.h"

namespace dodont::bridge {

// What the check remembers of one motor's replies.
struct EncoderTrack {
  bool have = false;  // a previous valid reply exists
  uint16_t p = 0;     // its position code
  float p_rad = 0, v = 0;
  int64_t t_ns = 0;
  int unchanged = 0;    // replies in a row with the same code
  float cmd_ref = 0;    // commanded p (motor rad) when the code froze
  float min_abs_v = 0;  // smallest |v| since the code froze
  uint32_t bad = 0;     // last implausible_window replies, 1 = inconsistent
};

enum class EncoderFault : uint8_t { kNone, kImplausible, kStuck };

struct EncoderVerdict {
  EncoderFault fault = EncoderFault::kNone;  // only while active
  // kImplausible: the jump in mrad (one impossible jump) or the inconsistent replies in the
  // window; kStuck: the replies with the same code.
  int32_t detail = 0;
  bool inconsistent = false;  // this reply disagreed with the last one (counted by the caller)
};

// Updates *track with reply raw (received at t_ns) and says, when active, whether the motor's
// encoder must be treated as faulty. sent: the last command sent to the motor.
EncoderVerdict check_encoder_reply(const profile::EncoderChecks& ec, const mit::Ranges& r,
                                   int64_t period_ns, const mit::CommandRaw& sent,
                                   const mit::ReplyRaw& raw, int64_t t_ns, bool active,
                                   EncoderTrack* track);

}  // namespace dodont::bridge
