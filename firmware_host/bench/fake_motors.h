// MIT motors for tests and the loop benchmark, on any CanTransport (the in-process bus, or a
// SocketCAN peer socket on vcan): one reply per received frame in any mode, menu and motor mode,
// stored commands (the firmware semantics the bridge relies on). Optionally an ideal, rate-limited
// position servo, so a live loop's encoder checks see a joint that follows its target.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <span>
#include <vector>

#include "can/transport.h"
#include "profile/profile.h"
#include "protocol/mit/codec.h"

namespace dodont::testing {

struct FakeMotor {
  uint8_t id = 1;
  mit::Ranges ranges;
  float p = 0.0f;  // position the motor reports (motor space, rad)
  bool motor_mode = false;
  bool silent = false;  // drop every reply
  uint8_t reply_len = 8;
  uint8_t error_code = 0;
  mit::CommandRaw last;  // last command stored (as the firmware keeps it)
  int commands = 0, enters = 0, exits = 0, zeros = 0;
  int commands_with_gain_in_menu = 0;  // nonzero kp/kd/t stored while not in motor mode
  // > 0: in motor mode with kp > 0, each command moves p toward its target by at most this
  // (motor rad) and the reply's v is that move over servo_dt_s.
  float servo_step_rad = 0;
  float servo_dt_s = 0.002f;
  float v = 0;  // velocity the motor reports (motor space, rad/s)
};

class FakeMotors {
 public:
  FakeMotors(can::CanTransport* port, std::vector<FakeMotor> motors)
      : port_(port), motors_(std::move(motors)) {}

  FakeMotor& motor(size_t i) { return motors_[i]; }

  // Handles every frame waiting on the port, replying on host id 0.
  void service() {
    can::CanFrame f;
    can::ErrorFrameInfo info;
    while (port_->receive(&f, &info, 0) == can::ReceiveResult::kFrame) {
      for (FakeMotor& m : motors_) {
        if (f.extended() || f.raw_id() != m.id) continue;
        switch (mit::classify_frame(f.data, f.len)) {
          case mit::FrameKind::kEnterMotorMode:
            m.motor_mode = true;
            ++m.enters;
            break;
          case mit::FrameKind::kExitMotorMode:
            m.motor_mode = false;
            m.last = {};
            ++m.exits;
            break;
          case mit::FrameKind::kSetZero:
            ++m.zeros;
            break;
          case mit::FrameKind::kCommand:
            m.last = mit::unpack_command(f.data);
            ++m.commands;
            if (m.servo_step_rad > 0) {
              if (m.motor_mode && m.last.kp != 0) {
                servo(m);
              } else {
                m.v = 0;  // damping or zero gain: the ideal joint stands still
              }
            }
            if (!m.motor_mode && (m.last.kp != 0 || m.last.kd != 0 || m.last.t != 2047)) {
              ++m.commands_with_gain_in_menu;
            }
            break;
          case mit::FrameKind::kMalformed:
            continue;
        }
        if (m.silent) continue;
        mit::ReplyRaw r;
        r.motor_id = m.id;
        r.p = static_cast<uint16_t>(mit::float_to_uint(m.p, -m.ranges.p_max, m.ranges.p_max, 16));
        r.v = static_cast<uint16_t>(
            mit::float_to_uint(m.v, -m.ranges.v_max, m.ranges.v_max, mit::kVelocityBits));
        r.t = 2047;
        r.error_code = m.error_code;
        can::CanFrame reply;
        reply.id = mit::kHostId;
        reply.len = static_cast<uint8_t>(mit::pack_reply(r, m.reply_len, reply.data));
        port_->send(reply);
      }
    }
  }

 private:
  static void servo(FakeMotor& m) {
    const float target = mit::uint_to_float(m.last.p, -m.ranges.p_max, m.ranges.p_max, 16);
    const float step = std::clamp(target - m.p, -m.servo_step_rad, m.servo_step_rad);
    m.p += step;
    m.v = step / m.servo_dt_s;
  }

  can::CanTransport* port_;
  std::vector<FakeMotor> motors_;
};

// The motors of a profile, one FakeMotors per bus on ports[bus], each at its joint-limit centre
// with the servo on (servo_step_rad per command, servo_dt_s = the profile period).
inline std::vector<std::unique_ptr<FakeMotors>> fake_robot(
    const profile::RobotProfile& prof, std::span<can::CanTransport* const> ports,
    float servo_step_rad) {
  std::vector<std::unique_ptr<FakeMotors>> out;
  for (int b = 0; b < prof.bus_count; ++b) {
    std::vector<FakeMotor> ms;
    for (int i = 0; i < prof.motor_count; ++i) {
      const profile::MotorProfile& mp = prof.motors[static_cast<size_t>(i)];
      if (mp.bus != b) continue;
      FakeMotor m;
      m.id = mp.can_id;
      m.ranges = mp.ranges;
      const float mid = 0.5f * (mp.position_min_rad + mp.position_max_rad);
      m.p = static_cast<float>(mp.direction) * (mid - mp.offset_rad);
      m.servo_step_rad = servo_step_rad;
      m.servo_dt_s = static_cast<float>(prof.timing.period_ns) * 1e-9f;
      ms.push_back(m);
    }
    out.push_back(std::make_unique<FakeMotors>(ports[static_cast<size_t>(b)], std::move(ms)));
  }
  return out;
}

}  // namespace dodont::testing
