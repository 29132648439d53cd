// Body-state node protocol (models/BODY_STATE.md): one sample of the robot's base state (position,
// orientation, velocities, IMU, foot forces; the fields the profile lists) as several classic CAN
// frames or one CAN FD frame, each protected end to end as AUTOSAR E2E Profile 1 protects a
// message: a 4-bit alive counter shared by the frames of one sample and a CRC-8 (SAE J1850
// polynomial 0x1D, start and final XOR 0x00) over a Data ID that is never transmitted, then the
// payload.
//
// Fields are int16, big-endian, value = raw * range / 32767; -32768 says "no valid estimate".
// Field order, ranges and units are configuration (the profile's body_state node), not protocol.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "can/can_frame.h"

namespace dodont::body_state {

inline constexpr int kFieldsPerClassicFrame = 3;  // 8 bytes: CRC, index|counter, 3 x int16
inline constexpr int kMaxClassicFrames = 16;      // the frame index is the high nibble of byte 1
inline constexpr int kMaxFields = kFieldsPerClassicFrame * kMaxClassicFrames;  // 48
// E2E P01 protects at most 240 bits (30 bytes) of data; the largest CAN FD length within it is 24.
inline constexpr int kMaxFdBytes = 24;
inline constexpr int kMaxFdFields = (kMaxFdBytes - 2) / 2;  // 11
inline constexpr uint8_t kCounterModulo = 15;               // P01: 0..14, 0xF is never sent
inline constexpr int16_t kInvalidValue = INT16_MIN;         // the node has no estimate
inline constexpr int32_t kFullScale = 32767;                // raw value of +range

enum class Transport : uint8_t { kClassic, kFd };

// What both ends must agree on to frame a sample (from the profile's body_state node).
struct Layout {
  Transport transport = Transport::kClassic;
  uint32_t base_id = 0;   // identifier of frame 0; classic frame k is on base_id + k
  bool extended = false;  // 29-bit identifiers
  uint16_t data_id = 0;   // E2E Data ID of frame 0; frame k uses data_id + k (mod 2^16)
  int field_count = 0;    // 1..kMaxFields (classic), 1..kMaxFdFields (FD)
};

// One sample: its alive counter (0..14) and the raw fields in profile order.
struct Sample {
  uint8_t counter = 0;
  std::array<int16_t, kMaxFields> value{};
};

// Frames per sample: classic ceil(field_count / 3), FD 1.
int frame_count(const Layout& l);
// Payload bytes of every frame: 8 classic; FD the smallest CAN FD length >= 2 + 2 * field_count.
int frame_length(const Layout& l);
// The smallest CAN FD payload length (0..8, 12, 16, 20, 24, 32, 48, 64) >= len, or -1 past 64.
int fd_length_at_least(int len);
// Identifier of frame k as CanFrame::id (with can::kEffFlag when extended).
uint32_t frame_id(const Layout& l, int k);
// Data ID of frame k.
uint16_t frame_data_id(const Layout& l, int k);
// Index of the layout's frame carried on f's identifier, or -1 (f is not this node's).
int frame_index(const Layout& l, const can::CanFrame& f);
// True when the layout can be framed (field count within the transport's bound, ids in range).
bool valid_layout(const Layout& l);

// CRC-8 with the SAE J1850 polynomial 0x1D, MSB first, continued from `crc` over `len` bytes, no
// final XOR. crc8_sae_j1850(d, n, 0xFF) ^ 0xFF is the AUTOSAR Crc_CalculateCRC8 (check 0x4B).
uint8_t crc8_sae_j1850(const uint8_t* data, size_t len, uint8_t crc);
// E2E P01 CRC (Data ID mode "both"): start 0x00 over the Data ID's low byte, its high byte, then
// `len` payload bytes (every byte of the frame but the CRC byte). Check value of "123456789"
// without a Data ID: 0x37.
uint8_t crc8_p01(uint16_t data_id, const uint8_t* data, size_t len);

// Real value <-> raw field for a field of +-range (configure time and emulation only; the host's
// step uses integer maps). to_raw rounds to nearest and saturates at +-32767; NaN gives
// kInvalidValue.
int16_t to_raw(double value, double range);
double to_real(int16_t raw, double range);

// Packs sample s into frame_count(l) frames at out (ids, lengths, FD flags, counter, CRC; padding
// zero). s.counter is taken modulo 15. Returns the number of frames, 0 for an invalid layout.
// Receive stamps are left 0.
int pack(const Layout& l, const Sample& s, can::CanFrame* out);

// Outcome of checking one frame of this node.
enum class FrameCheck : uint8_t {
  kOk,
  kNotOurs,       // not on one of the layout's identifiers
  kWrongLength,   // not a data frame of frame_length() bytes of the layout's kind (classic / FD)
  kWrongCrc,      // CRC over Data ID and payload does not match
  kWrongCounter,  // counter nibble 0xF (P01's error value)
  kWrongIndex,    // frame index nibble disagrees with the identifier
  kWrongPadding,  // unused bytes after the last field are not zero
};
const char* frame_check_name(FrameCheck c);

// Checks frame f of this node. On kOk writes its index, its counter and its fields into
// s->value (only the slots this frame carries; s->counter is not touched). On failure writes
// nothing.
FrameCheck unpack_frame(const Layout& l, const can::CanFrame& f, int* index, uint8_t* counter,
                        Sample* s);

}  // namespace dodont::body_state
