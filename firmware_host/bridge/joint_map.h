// Joint space <-> motor space: joint = direction * motor + offset (velocity and torque scale by
// direction; gains are sign-free).
#pragma once

#include "bridge/safety/limiter.h"
#include "profile/profile.h"
#include "protocol/mit/codec.h"

namespace dodont::bridge {

inline mit::Command to_motor(const profile::MotorProfile& m, const JointCommand& c) {
  const float d = static_cast<float>(m.direction);
  return {d * (c.q - m.offset_rad), d * c.qd, c.kp, c.kd, d * c.tau};
}

struct JointState {
  float q = 0, qd = 0, tau = 0;  // rad, rad/s, Nm
};

inline JointState to_joint(const profile::MotorProfile& m, float p, float v, float t) {
  const float d = static_cast<float>(m.direction);
  return {d * p + m.offset_rad, d * v, d * t};
}

}  // namespace dodont::bridge
