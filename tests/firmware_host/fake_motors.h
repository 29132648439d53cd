// Test-only MIT motors on an in-process bus: one reply per received frame in any mode, menu and
// motor mode, stored commands (the firmware semantics the bridge relies on).
#pragma once

#include <cstring>
#include <vector>

#include "can/inproc_bus.h"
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
};

class FakeMotors {
 public:
  FakeMotors(can::InprocPort* port, std::vector<FakeMotor> motors)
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
        r.v = 2047;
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
  can::InprocPort* port_;
  std::vector<FakeMotor> motors_;
};

}  // namespace dodont::testing
