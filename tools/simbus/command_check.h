// Checks every command frame the simbus receives against the robot profile's joint-space limits:
// how tests prove a host (bridge, runner) never puts an out-of-limit command on the wire.
#pragma once

#include <cstddef>
#include <cstdint>

#include "profile/profile.h"

namespace dodont::simbus {

// Decodes an 8-byte MIT command for motor m and checks it in joint space:
//   position target inside position_limits_rad when kp > 0, |feed-forward torque| <=
//   torque_limit_nm.
// (kp, kd and velocity cannot leave their protocol ranges: the 12-bit fields map onto them.)
// Quantisation truncates, so a host that clamps exactly to a limit decodes up to one LSB
// outside it: the check allows 1.5 LSB of each field. Returns true when the command is inside;
// otherwise writes one line to why.
bool command_within_limits(const profile::MotorProfile& m, const uint8_t data[8], char* why,
                           size_t why_size);

}  // namespace dodont::simbus
