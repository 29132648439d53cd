// The dodont-bridge input line grammar: joint setpoints and operator commands, one per line.
//
//   # comment                     ignored, as are blank lines
//   JOINT=q[,qd[,kp[,kd[,tau]]]]  setpoint for one joint (rad, rad/s, Nm/rad, Nm*s/rad, Nm); any
//                                 number of these on one line, separated by spaces. Omitted
//                                 fields: qd = 0, kp = default_kp, kd = default_kd, tau = 0.
//                                 Joints not named keep their previous setpoint.
//   *=q[,...]                     the same setpoint for every joint
//   enable | disable | estop | rearm | status
//   zero JOINT|all                set-zero (only while inactive)
//   wait MS                       keep the current setpoints fresh for MS milliseconds
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "bridge/safety/limiter.h"
#include "profile/profile.h"

namespace dodont::bridge {

enum class LineKind {
  kEmpty,
  kSetpoints,
  kEnable,
  kDisable,
  kEstop,
  kRearm,
  kStatus,
  kZero,
  kWait
};

struct ParsedLine {
  LineKind kind = LineKind::kEmpty;
  std::array<JointCommand, profile::kMaxMotors> command{};  // valid where set[i]
  std::array<bool, profile::kMaxMotors> set{};
  int zero_motor = -1;  // kZero: profile index, -1 = all
  int64_t wait_ns = 0;  // kWait
};

// Parses one line against the profile's joint names. On failure returns false and *error names
// the token and what was expected. Non-finite numbers are rejected here.
bool parse_setpoint_line(std::string_view line, const profile::RobotProfile& p, ParsedLine* out,
                         std::string* error);

}  // namespace dodont::bridge
