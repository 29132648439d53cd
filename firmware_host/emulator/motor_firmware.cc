// MIT motor firmware emulation: the frame handler, state machine, watchdog and control law.
#include "emulator/motor_firmware.h"

#include <algorithm>
#include <cmath>

namespace dodont::emulator {
namespace {

constexpr double kCycleS = 25e-6;  // bgkatz FSM / current loop period (40 kHz)
constexpr double kTffDecay = 0.9;  // t_ff_filt = 0.9 old + 0.1 new per cycle (foc.c)

}  // namespace

void MotorFirmware::check_watchdog(int64_t now_ns) {
  // Motor mode only: after watchdog_ns without a setpoint every command field is zeroed, the
  // joint goes limp and commutation continues (fsm.c, "fixed dumb CAN watchdog bug").
  if (mode_ != Mode::kMotor || config_.watchdog_ns <= 0 || zeroed_by_watchdog_) return;
  if (now_ns - last_command_ns_ > config_.watchdog_ns) {
    command_ = {};
    zeroed_by_watchdog_ = true;
    ++counters_.watchdog_trips;
  }
}

void MotorFirmware::reply(float shaft_rad, float shaft_rad_s, can::CanFrame* out) {
  const mit::Ranges& r = config_.ranges;
  mit::ReplyRaw raw;
  raw.motor_id = config_.can_id;
  raw.p = static_cast<uint16_t>(
      mit::float_to_uint(shaft_rad - zero_offset_, -r.p_max, r.p_max, mit::kPositionBits));
  raw.v =
      static_cast<uint16_t>(mit::float_to_uint(shaft_rad_s, -r.v_max, r.v_max, mit::kVelocityBits));
  raw.t = static_cast<uint16_t>(mit::float_to_uint(torque_, -r.t_max, r.t_max, mit::kTorqueBits));
  raw.byte6 = config_.temperature;
  raw.error_code = error_code_;
  *out = {};
  out->id = config_.host_id;
  out->len = static_cast<uint8_t>(mit::pack_reply(raw, config_.reply_len, out->data));
  if (error_code_ != 0 && out->len < 8) {
    // The error byte exists only in the 8-byte (CubeMars) reply; bytes the shorter layout does
    // not write stay 0.
    out->len = 8;
    out->data[7] = error_code_;
  }
  ++counters_.replies;
}

std::optional<mit::FrameKind> MotorFirmware::handle(const uint8_t* data, uint8_t len,
                                                    int64_t now_ns, float shaft_rad) {
  if (now_ns < silent_until_ns_) {
    // The flash write after set-zero blocks the main loop: frames are lost, nothing answers.
    ++counters_.silenced;
    return std::nullopt;
  }
  ++counters_.frames;
  check_watchdog(now_ns);
  const mit::FrameKind kind = mit::classify_frame(data, len);
  switch (kind) {
    case mit::FrameKind::kEnterMotorMode:
      ++counters_.enters;
      if (mode_ != Mode::kMotor) {
        // Gate driver on, FOC reset; the stored command is NOT cleared (the "kick").
        mode_ = Mode::kMotor;
        t_ff_filtered_ = 0;
        last_command_ns_ = now_ns;
        zeroed_by_watchdog_ = false;
      }
      break;
    case mit::FrameKind::kExitMotorMode:
      // Accepted from any state: gate driver off, commands zeroed.
      ++counters_.exits;
      mode_ = Mode::kMenu;
      command_ = {};
      t_ff_filtered_ = 0;
      torque_ = 0;
      break;
    case mit::FrameKind::kSetZero:
      if (mode_ == Mode::kMenu) {
        ++counters_.zeros;
        zero_offset_ = shaft_rad;
        silent_until_ns_ = now_ns + config_.zero_silence_ns;
      } else {
        ++counters_.zeros_ignored;  // update_fsm() handles ZERO_CMD only under MENU_MODE
      }
      break;
    case mit::FrameKind::kCommand: {
      // Stored in any mode; only motor mode turns it into torque.
      ++counters_.commands;
      const mit::CommandRaw raw = mit::unpack_command(data);
      const mit::Ranges& r = config_.ranges;
      if (mode_ == Mode::kMenu &&
          (raw.kp != 0 || raw.kd != 0 ||
           raw.t != mit::float_to_uint(0.0f, -r.t_max, r.t_max, mit::kTorqueBits))) {
        ++counters_.menu_commands_with_gain;
      }
      command_ = mit::dequantize(r, raw);
      last_command_ns_ = now_ns;
      zeroed_by_watchdog_ = false;
      break;
    }
    case mit::FrameKind::kMalformed:
      ++counters_.malformed;
      break;
  }
  return kind;
}

bool MotorFirmware::receive(const uint8_t* data, uint8_t len, int64_t now_ns, float shaft_rad,
                            float shaft_rad_s, can::CanFrame* out) {
  if (!handle(data, len, now_ns, shaft_rad)) return false;
  // One reply per received frame, whatever the state, built after the frame was handled (the
  // reply to set-zero already reads the new zero).
  reply(shaft_rad, shaft_rad_s, out);
  return true;
}

float MotorFirmware::torque(float shaft_rad, float shaft_rad_s, int64_t now_ns, double dt_s) {
  check_watchdog(now_ns);
  if (mode_ != Mode::kMotor) {
    torque_ = 0;
    return 0;
  }
  // The 40 kHz t_ff filter integrated over dt_s: the residual decays by 0.9 per cycle.
  const double keep = std::pow(kTffDecay, dt_s / kCycleS);
  t_ff_filtered_ = static_cast<float>(command_.t + (t_ff_filtered_ - command_.t) * keep);
  const float theta = shaft_rad - zero_offset_;
  const float tau = command_.kp * (command_.p - theta) + command_.kd * (command_.v - shaft_rad_s) +
                    t_ff_filtered_;
  const float t_max = config_.ranges.t_max;
  torque_ = std::isfinite(tau) ? std::clamp(tau, -t_max, t_max) : 0.0f;
  return torque_;
}

}  // namespace dodont::emulator
