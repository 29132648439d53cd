// MIT mini-cheetah codec: float32 quantisation and big-endian bit packing (layouts in codec.h).
#include "protocol/mit/codec.h"

#include <cmath>
#include <cstring>

namespace dodont::mit {

uint32_t float_to_uint(float x, float lo, float hi, int bits) {
  const uint32_t top = (1u << bits) - 1u;
  // Saturate before the map; !(x > lo) also catches NaN.
  if (!(x > lo)) return 0;
  if (x >= hi) return top;
  const float span = hi - lo;
  // Same operation order as math_ops.c: multiply, then divide, then truncate.
  const float scaled = (x - lo) * static_cast<float>(top) / span;
  const uint32_t u = static_cast<uint32_t>(scaled);
  return u > top ? top : u;
}

float uint_to_float(uint32_t u, float lo, float hi, int bits) {
  const uint32_t top = (1u << bits) - 1u;
  const float span = hi - lo;
  return static_cast<float>(u) * span / static_cast<float>(top) + lo;
}

bool is_finite(const Command& c) {
  return std::isfinite(c.p) && std::isfinite(c.v) && std::isfinite(c.kp) && std::isfinite(c.kd) &&
         std::isfinite(c.t);
}

CommandRaw quantize(const Ranges& r, const Command& c) {
  CommandRaw raw;
  raw.p = static_cast<uint16_t>(float_to_uint(c.p, -r.p_max, r.p_max, kPositionBits));
  raw.v = static_cast<uint16_t>(float_to_uint(c.v, -r.v_max, r.v_max, kVelocityBits));
  raw.kp = static_cast<uint16_t>(float_to_uint(c.kp, 0.0f, r.kp_max, kGainBits));
  raw.kd = static_cast<uint16_t>(float_to_uint(c.kd, 0.0f, r.kd_max, kGainBits));
  raw.t = static_cast<uint16_t>(float_to_uint(c.t, -r.t_max, r.t_max, kTorqueBits));
  return raw;
}

Command dequantize(const Ranges& r, const CommandRaw& raw) {
  Command c;
  c.p = uint_to_float(raw.p, -r.p_max, r.p_max, kPositionBits);
  c.v = uint_to_float(raw.v, -r.v_max, r.v_max, kVelocityBits);
  c.kp = uint_to_float(raw.kp, 0.0f, r.kp_max, kGainBits);
  c.kd = uint_to_float(raw.kd, 0.0f, r.kd_max, kGainBits);
  c.t = uint_to_float(raw.t, -r.t_max, r.t_max, kTorqueBits);
  return c;
}

void pack_command(const CommandRaw& raw, uint8_t out[kCommandLen]) {
  const uint32_t v = raw.v & 0xFFFu, kp = raw.kp & 0xFFFu, kd = raw.kd & 0xFFFu;
  uint32_t t = raw.t & 0xFFFu;
  // All-ones p, v, kp, kd with t >= 0xFFC would read as a special frame; back t off.
  if (raw.p == 0xFFFFu && v == 0xFFFu && kp == 0xFFFu && kd == 0xFFFu && t >= 0xFFCu) t = 0xFFBu;
  out[0] = static_cast<uint8_t>(raw.p >> 8);
  out[1] = static_cast<uint8_t>(raw.p & 0xFFu);
  out[2] = static_cast<uint8_t>(v >> 4);
  out[3] = static_cast<uint8_t>((v & 0xFu) << 4 | kp >> 8);
  out[4] = static_cast<uint8_t>(kp & 0xFFu);
  out[5] = static_cast<uint8_t>(kd >> 4);
  out[6] = static_cast<uint8_t>((kd & 0xFu) << 4 | t >> 8);
  out[7] = static_cast<uint8_t>(t & 0xFFu);
}

CommandRaw unpack_command(const uint8_t in[kCommandLen]) {
  CommandRaw raw;
  raw.p = static_cast<uint16_t>(in[0] << 8 | in[1]);
  raw.v = static_cast<uint16_t>(in[2] << 4 | in[3] >> 4);
  raw.kp = static_cast<uint16_t>((in[3] & 0xF) << 8 | in[4]);
  raw.kd = static_cast<uint16_t>(in[5] << 4 | in[6] >> 4);
  raw.t = static_cast<uint16_t>((in[6] & 0xF) << 8 | in[7]);
  return raw;
}

bool pack_command(const Ranges& r, const Command& c, uint8_t out[kCommandLen]) {
  if (!is_finite(c)) return false;
  pack_command(quantize(r, c), out);
  return true;
}

int pack_reply(const ReplyRaw& raw, uint8_t len, uint8_t out[8]) {
  if (len < 6 || len > 8) return 0;
  const uint32_t v = raw.v & 0xFFFu, t = raw.t & 0xFFFu;
  out[0] = raw.motor_id;
  out[1] = static_cast<uint8_t>(raw.p >> 8);
  out[2] = static_cast<uint8_t>(raw.p & 0xFFu);
  out[3] = static_cast<uint8_t>(v >> 4);
  out[4] = static_cast<uint8_t>((v & 0xFu) << 4 | t >> 8);
  out[5] = static_cast<uint8_t>(t & 0xFFu);
  if (len >= 7) out[6] = raw.byte6;
  if (len == 8) out[7] = raw.error_code;
  return len;
}

bool unpack_reply(const uint8_t* in, uint8_t len, ReplyRaw* out) {
  if (len < 6 || len > 8) return false;
  out->motor_id = in[0];
  out->p = static_cast<uint16_t>(in[1] << 8 | in[2]);
  out->v = static_cast<uint16_t>(in[3] << 4 | in[4] >> 4);
  out->t = static_cast<uint16_t>((in[4] & 0xF) << 8 | in[5]);
  out->len = len;
  out->byte6 = len >= 7 ? in[6] : 0;
  out->error_code = len == 8 ? in[7] : 0;
  return true;
}

bool unpack_reply(const Ranges& r, const uint8_t* in, uint8_t len, Reply* out) {
  ReplyRaw raw;
  if (!unpack_reply(in, len, &raw)) return false;
  out->motor_id = raw.motor_id;
  out->p = uint_to_float(raw.p, -r.p_max, r.p_max, kPositionBits);
  out->v = uint_to_float(raw.v, -r.v_max, r.v_max, kVelocityBits);
  out->t = uint_to_float(raw.t, -r.t_max, r.t_max, kTorqueBits);
  out->len = raw.len;
  out->byte6 = raw.byte6;
  out->error_code = raw.error_code;
  return true;
}

FrameKind classify_frame(const uint8_t* data, uint8_t len) {
  if (len != kCommandLen) return FrameKind::kMalformed;
  if (std::memcmp(data, kEnterMotorModeFrame, 7) == 0) {
    switch (data[7]) {
      case 0xFC:
        return FrameKind::kEnterMotorMode;
      case 0xFD:
        return FrameKind::kExitMotorMode;
      case 0xFE:
        return FrameKind::kSetZero;
      default:
        break;
    }
  }
  return FrameKind::kCommand;
}

const char* frame_kind_name(FrameKind k) {
  switch (k) {
    case FrameKind::kCommand:
      return "command";
    case FrameKind::kEnterMotorMode:
      return "enter-motor-mode";
    case FrameKind::kExitMotorMode:
      return "exit-motor-mode";
    case FrameKind::kSetZero:
      return "set-zero";
    case FrameKind::kMalformed:
      return "malformed";
  }
  return "?";
}

const char* reply_error_name(uint8_t code) {
  static const char* const kNames[] = {
      "none",          "over-temperature", "over-current",           "over-voltage",
      "under-voltage", "encoder",          "phase-current-unbalance"};
  return code < 7 ? kNames[code] : "unknown";
}

}  // namespace dodont::mit
