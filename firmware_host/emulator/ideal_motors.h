// MIT motors without physics on any CanTransport (the in-process bus, or a SocketCAN peer
// socket on vcan), for the unit tests and dodont-bench-loop: each motor is the emulated firmware
// (motor_firmware.h) in front of an ideal shaft that holds its angle or, optionally, is an
// ideal rate-limited position servo, so a live loop's encoder checks see a joint that follows
// its target. No torque is computed: replies read 0 N m.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "can/transport.h"
#include "emulator/motor_firmware.h"
#include "profile/profile.h"

namespace dodont::emulator {

struct IdealMotor {
  MotorFirmware firmware;
  float p = 0;  // shaft angle the encoder reads (motor space, rad)
  float v = 0;  // shaft velocity the encoder reads (motor space, rad/s)
  // > 0: in motor mode with kp > 0, each command moves the shaft toward its target by at most
  // this (motor rad) and v is that move over servo_dt_s; any other command leaves it at rest.
  float servo_step_rad = 0;
  float servo_dt_s = 0.002f;
  bool silent = false;  // drop every reply (the firmware still acts on every frame)
};

// The motors on one bus.
class IdealMotors {
 public:
  IdealMotors(can::CanTransport* port, std::vector<IdealMotor> motors)
      : port_(port), motors_(std::move(motors)) {}

  IdealMotor& motor(size_t i) { return motors_[i]; }
  size_t size() const { return motors_.size(); }

  // Handles every frame waiting on the port, received at now_ns (the firmware's clock: watchdog
  // and set-zero silence), replying on each motor's host id. No allocation.
  void service(int64_t now_ns);

 private:
  can::CanTransport* port_;
  std::vector<IdealMotor> motors_;
};

// The motors of a profile, one IdealMotors per bus on ports[bus], each with the profile's id,
// host id and ranges, at its joint-limit centre, with the servo on (servo_step_rad per command,
// servo_dt_s = the profile period).
std::vector<IdealMotors> ideal_robot(const profile::RobotProfile& prof,
                                     std::span<can::CanTransport* const> ports,
                                     float servo_step_rad);

}  // namespace dodont::emulator
