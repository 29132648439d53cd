// One emulated MIT-protocol motor controller, behaving like the common open firmware
// (bgkatz/motorcontrol HEAD): menu / motor mode, one reply per received frame, the CAN command
// watchdog, set-zero, the command kept from before enable, and the CubeMars error code. No
// physics: the caller supplies the shaft angle and velocity and applies the torque. The one
// emulator behind the simbus (MuJoCo shafts), the unit tests and dodont-bench-loop (ideal
// shafts, ideal_motors.h); frames go through the codec of protocol/mit.
#pragma once

#include <cstdint>
#include <optional>

#include "can/can_frame.h"
#include "protocol/mit/codec.h"

namespace dodont::emulator {

struct FirmwareConfig {
  uint8_t can_id = 1;                    // 1..127; replies carry it in byte 0
  uint32_t host_id = mit::kHostId;       // "CAN_MASTER": the id replies are sent on
  mit::Ranges ranges;                    // flash parameters P/V/KP/KD/T_MAX
  uint8_t reply_len = 8;                 // 6 (mbed, old bgkatz), 7 (bgkatz HEAD), 8 (CubeMars)
  int64_t watchdog_ns = 25000000;        // CAN_TIMEOUT default 1000 cycles x 25 us
  int64_t zero_silence_ns = 1000000000;  // set-zero writes flash: ~1 s without replies
  uint8_t temperature = 25;              // reply byte 6 (CubeMars temperature, raw)
};

// The firmware's states (fsm.c MENU_MODE, MOTOR_MODE).
enum class Mode { kMenu, kMotor };

struct FirmwareCounters {
  uint64_t frames = 0;    // frames that passed the id filter
  uint64_t replies = 0;   // replies built
  uint64_t commands = 0;  // valid 8-byte setpoints
  uint64_t enters = 0, exits = 0, zeros = 0;
  uint64_t zeros_ignored = 0;   // set-zero in motor mode (acted on only in menu mode)
  uint64_t malformed = 0;       // not 8 bytes: replied to, content ignored
  uint64_t silenced = 0;        // frames lost while the flash write after set-zero ran
  uint64_t watchdog_trips = 0;  // commands zeroed after watchdog_ns without a setpoint
  // Setpoints stored in menu mode with kp, kd or t not at zero: enter would apply them at once
  // (the "kick"), so a host must never leave one behind.
  uint64_t menu_commands_with_gain = 0;
};

class MotorFirmware {
 public:
  MotorFirmware() = default;
  explicit MotorFirmware(const FirmwareConfig& config) : config_(config) {}

  // One frame addressed to this motor (id filter already passed), received at now_ns, acted on.
  // shaft_rad: the encoder's raw multi-turn shaft angle (motor side, after any encoder fault),
  // which set-zero takes as the new zero. Returns the frame's kind, or nothing when the frame
  // was lost (during the set-zero flash write): then nothing answers it.
  std::optional<mit::FrameKind> handle(const uint8_t* data, uint8_t len, int64_t now_ns,
                                       float shaft_rad);
  // The reply to the frame just handled, on the encoder's shaft angle and velocity at that time
  // (a shaft that moved in between reports where it is now).
  void reply(float shaft_rad, float shaft_rad_s, can::CanFrame* out);
  // handle() then reply() on the same shaft state. Returns true and fills *out when the
  // firmware answers (always, except during the set-zero flash write).
  bool receive(const uint8_t* data, uint8_t len, int64_t now_ns, float shaft_rad, float shaft_rad_s,
               can::CanFrame* out);

  // Runs the control law for dt_s seconds ending at now_ns: watchdog, then
  // tau = kp (p_des - theta) + kd (v_des - omega) + t_ff_filtered, clamped to +-t_max. 0 in
  // menu mode (gate driver off). theta = shaft - zero offset.
  float torque(float shaft_rad, float shaft_rad_s, int64_t now_ns, double dt_s);

  // The CubeMars error code the motor reports (0: none), a fault the caller injects
  // (1 over-temperature, ...). Only the 8-byte reply has the byte, so a motor reporting one
  // replies with 8 bytes whatever its reply_len.
  void set_error_code(uint8_t code) { error_code_ = code; }
  uint8_t error_code() const { return error_code_; }

  Mode mode() const { return mode_; }
  const mit::Command& command() const { return command_; }  // as stored (decoded, motor units)
  float zero_offset() const { return zero_offset_; }        // shaft angle that reads 0
  float last_torque() const { return torque_; }
  const FirmwareCounters& counters() const { return counters_; }
  const FirmwareConfig& config() const { return config_; }
  // Flash parameters; changing them between frames is what the firmware's setup menu does.
  FirmwareConfig& config() { return config_; }

 private:
  void check_watchdog(int64_t now_ns);

  FirmwareConfig config_;
  Mode mode_ = Mode::kMenu;
  mit::Command command_;     // commands[] union: kept across enter, zeroed on exit / timeout
  float t_ff_filtered_ = 0;  // 0.9 old + 0.1 new per 25 us cycle
  float zero_offset_ = 0;
  float torque_ = 0;             // last output, reported in replies
  int64_t last_command_ns_ = 0;  // watchdog reference: later of last setpoint and enter
  int64_t silent_until_ns_ = 0;
  bool zeroed_by_watchdog_ = false;
  uint8_t error_code_ = 0;
  FirmwareCounters counters_;
};

}  // namespace dodont::emulator
