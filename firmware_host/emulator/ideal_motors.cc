// Ideal motors: the frame loop on one port, the servo, and a profile's motors.
#include "emulator/ideal_motors.h"

#include <algorithm>
#include <utility>

namespace dodont::emulator {
namespace {

// One command moves the shaft toward the stored target by at most servo_step_rad.
void servo(IdealMotor& m) {
  const float theta = m.p - m.firmware.zero_offset();
  const float step =
      std::clamp(m.firmware.command().p - theta, -m.servo_step_rad, m.servo_step_rad);
  m.p += step;
  m.v = step / m.servo_dt_s;
}

}  // namespace

void IdealMotors::service(int64_t now_ns) {
  can::CanFrame f;
  can::ErrorFrameInfo info;
  while (port_->receive(&f, &info, 0) == can::ReceiveResult::kFrame) {
    for (IdealMotor& m : motors_) {
      if (f.extended() || f.raw_id() != m.firmware.config().can_id) continue;
      const auto kind = m.firmware.handle(f.data, f.len, now_ns, m.p);
      if (!kind) continue;
      if (*kind == mit::FrameKind::kCommand && m.servo_step_rad > 0) {
        if (m.firmware.mode() == Mode::kMotor && m.firmware.command().kp != 0) {
          servo(m);
        } else {
          m.v = 0;  // damping or zero gain: the ideal joint stands still
        }
      }
      if (m.silent) continue;
      can::CanFrame reply;
      m.firmware.reply(m.p, m.v, &reply);  // after the servo's move
      port_->send(reply);
    }
  }
}

std::vector<IdealMotors> ideal_robot(const profile::RobotProfile& prof,
                                     std::span<can::CanTransport* const> ports,
                                     float servo_step_rad) {
  std::vector<IdealMotors> out;
  for (int b = 0; b < prof.bus_count; ++b) {
    std::vector<IdealMotor> ms;
    for (int i = 0; i < prof.motor_count; ++i) {
      const profile::MotorProfile& mp = prof.motors[static_cast<size_t>(i)];
      if (mp.bus != b) continue;
      FirmwareConfig c;
      c.can_id = mp.can_id;
      c.host_id = prof.host_id;
      c.ranges = mp.ranges;
      IdealMotor m;
      m.firmware = MotorFirmware(c);
      const float mid = 0.5f * (mp.position_min_rad + mp.position_max_rad);
      m.p = static_cast<float>(mp.direction) * (mid - mp.offset_rad);
      m.servo_step_rad = servo_step_rad;
      m.servo_dt_s = static_cast<float>(prof.timing.period_ns) * 1e-9f;
      ms.push_back(m);
    }
    out.emplace_back(ports[static_cast<size_t>(b)], std::move(ms));
  }
  return out;
}

}  // namespace dodont::emulator
