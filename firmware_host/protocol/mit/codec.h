// MIT mini-cheetah motor protocol codec: command, reply and special frames, bit-exact with the
// bgkatz/motorcontrol firmware (float32 truncating linear maps, big-endian bit packing).
//
// Ranges are configuration, not protocol: nothing in a frame says which ranges are in use, so both
// ends take them from the robot profile (models/profiles/). p, v and t map [-max, +max]; kp and
// kd map [0, max].
#pragma once

#include <cstdint>

namespace dodont::mit {

inline constexpr int kPositionBits = 16;
inline constexpr int kVelocityBits = 12;
inline constexpr int kGainBits = 12;  // kp and kd
inline constexpr int kTorqueBits = 12;
inline constexpr int kCommandLen = 8;
inline constexpr uint32_t kHostId = 0;  // default "CAN_MASTER" id the motors reply on

// Per-motor protocol ranges (units: rad, rad/s, Nm/rad, Nm*s/rad, Nm).
struct Ranges {
  float p_max = 12.5f;
  float v_max = 65.0f;
  float kp_max = 500.0f;
  float kd_max = 5.0f;
  float t_max = 18.0f;
};

// Host -> motor setpoint in motor units. Control law in the firmware:
// tau = kp * (p - theta) + kd * (v - omega) + t.
struct Command {
  float p = 0, v = 0, kp = 0, kd = 0, t = 0;
};

// The same command as the integers on the wire (p 16 bits, the others 12 bits).
struct CommandRaw {
  uint16_t p = 0, v = 0, kp = 0, kd = 0, t = 0;
};

// Motor -> host feedback.
struct Reply {
  uint8_t motor_id = 0;
  float p = 0, v = 0, t = 0;  // rad, rad/s, Nm
  uint8_t len = 0;            // 6, 7 or 8
  uint8_t byte6 = 0;          // len >= 7: bgkatz voltage-ish value, CubeMars temperature (raw)
  uint8_t error_code = 0;     // len == 8: CubeMars error code, 0 = none
};

struct ReplyRaw {
  uint8_t motor_id = 0;
  uint16_t p = 0, v = 0, t = 0;  // 16, 12, 12 bits
  uint8_t len = 0;
  uint8_t byte6 = 0;
  uint8_t error_code = 0;
};

// ---- float <-> integer fields (math_ops.c formulas) ----

// (int)((x - lo) * (2^bits - 1) / (hi - lo)) in float32, truncating, after saturating x to
// [lo, hi] (the firmware does not clamp; the host must). NaN maps to lo; callers reject NaN first.
uint32_t float_to_uint(float x, float lo, float hi, int bits);
// u * (hi - lo) / (2^bits - 1) + lo in float32.
float uint_to_float(uint32_t u, float lo, float hi, int bits);

// True when every field is finite.
bool is_finite(const Command& c);

// Saturating quantisation of every field at its range.
CommandRaw quantize(const Ranges& r, const Command& c);
Command dequantize(const Ranges& r, const CommandRaw& raw);

// ---- command frame (8 bytes, host -> motor, id = motor id) ----
//   byte 0: p[15..8]
//   byte 1: p[7..0]
//   byte 2: v[11..4]
//   byte 3: v[3..0]  << 4 | kp[11..8]
//   byte 4: kp[7..0]
//   byte 5: kd[11..4]
//   byte 6: kd[3..0] << 4 | t[11..8]
//   byte 7: t[7..0]
// Fields wider than their bit count are masked. A command whose bytes would equal a special
// frame (FF FF FF FF FF FF FF FC..FF: every field at its maximum) gets t lowered to 0xFFB, so
// a setpoint is never taken for enter / exit / zero.
void pack_command(const CommandRaw& raw, uint8_t out[kCommandLen]);
CommandRaw unpack_command(const uint8_t in[kCommandLen]);
// Quantise and pack. Returns false (and writes nothing) when a field is NaN or infinite.
bool pack_command(const Ranges& r, const Command& c, uint8_t out[kCommandLen]);

// ---- reply frame (6, 7 or 8 bytes, motor -> host, id = host id) ----
//   byte 0: motor id
//   byte 1: p[15..8]
//   byte 2: p[7..0]
//   byte 3: v[11..4]
//   byte 4: v[3..0] << 4 | t[11..8]
//   byte 5: t[7..0]
//   byte 6: (len >= 7) bgkatz HEAD: 8-bit value over 0..40 V; CubeMars: temperature
//   byte 7: (len == 8) CubeMars error code: 0 none, 1 over-temp, 2 over-current,
//           3 over-voltage, 4 under-voltage, 5 encoder, 6 phase-current unbalance
// Returns the frame length written (len must be 6, 7 or 8; other values give 0).
int pack_reply(const ReplyRaw& raw, uint8_t len, uint8_t out[8]);
// Returns false for a length other than 6, 7 or 8.
bool unpack_reply(const uint8_t* in, uint8_t len, ReplyRaw* out);
bool unpack_reply(const Ranges& r, const uint8_t* in, uint8_t len, Reply* out);

// ---- special frames (8 bytes, host -> motor, id = motor id) ----
inline constexpr uint8_t kEnterMotorModeFrame[kCommandLen] = {0xFF, 0xFF, 0xFF, 0xFF,
                                                              0xFF, 0xFF, 0xFF, 0xFC};
inline constexpr uint8_t kExitMotorModeFrame[kCommandLen] = {0xFF, 0xFF, 0xFF, 0xFF,
                                                             0xFF, 0xFF, 0xFF, 0xFD};
inline constexpr uint8_t kSetZeroFrame[kCommandLen] = {0xFF, 0xFF, 0xFF, 0xFF,
                                                       0xFF, 0xFF, 0xFF, 0xFE};

enum class FrameKind {
  kCommand,         // an 8-byte setpoint
  kEnterMotorMode,  // ...FC: gate driver on
  kExitMotorMode,   // ...FD: gate driver off, commands zeroed
  kSetZero,         // ...FE: current position becomes zero (flash write, ~1 s of silence)
  kMalformed,       // not 8 bytes
};

// What a host -> motor payload means to the firmware.
FrameKind classify_frame(const uint8_t* data, uint8_t len);
const char* frame_kind_name(FrameKind k);

// Error code name for logs ("over-temperature", ...); "unknown" past 6.
const char* reply_error_name(uint8_t code);

}  // namespace dodont::mit
