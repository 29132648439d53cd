// One CAN or CAN FD frame as the robot host sees it, plus the bus events decoded from error frames.
#pragma once

#include <cstdint>

namespace dodont::can {

// Identifier flags, bit-compatible with <linux/can.h> so the SocketCAN layer copies can_id as is.
inline constexpr uint32_t kEffFlag = 0x80000000u;  // 29-bit extended identifier
inline constexpr uint32_t kRtrFlag = 0x40000000u;  // remote transmission request
inline constexpr uint32_t kErrFlag = 0x20000000u;  // error frame (receive only)
inline constexpr uint32_t kSffMask = 0x000007FFu;
inline constexpr uint32_t kEffMask = 0x1FFFFFFFu;

// CAN FD flags (struct canfd_frame.flags).
inline constexpr uint8_t kFdBrs = 0x01;  // bit-rate switch
inline constexpr uint8_t kFdEsi = 0x02;  // error state indicator
inline constexpr uint8_t kFdFdf = 0x04;  // FD frame (the kernel sets it on received FD frames)

inline constexpr int kClassicMaxLen = 8;
inline constexpr int kFdMaxLen = 64;

// A frame with its receive time. Plain data: copied by value, no heap.
struct CanFrame {
  uint32_t id = 0;    // identifier plus kEffFlag / kRtrFlag / kErrFlag
  uint8_t len = 0;    // payload bytes: 0..8 classic, 0..64 FD
  bool fd = false;    // CAN FD frame
  uint8_t flags = 0;  // FD flags (kFdBrs, kFdEsi, kFdFdf)
  uint8_t data[kFdMaxLen] = {};
  int64_t mono_ns = 0;  // receive time on CLOCK_MONOTONIC (watchdogs compare against this)
  int64_t wall_ns = 0;  // receive time on CLOCK_REALTIME (logs print this)

  bool extended() const { return (id & kEffFlag) != 0; }
  bool rtr() const { return (id & kRtrFlag) != 0; }
  bool error() const { return (id & kErrFlag) != 0; }
  uint32_t raw_id() const { return id & (extended() ? kEffMask : kSffMask); }
};

// Bus events decoded from an error frame (bit set; see decode_error_frame()).
enum BusEvent : uint32_t {
  kEventNone = 0,
  kEventBusOff = 1u << 0,        // controller left the bus: nothing is transmitted any more
  kEventErrorPassive = 1u << 1,  // TX or RX error counter above 127
  kEventErrorWarning = 1u << 2,  // TX or RX error counter above 96
  kEventRestarted = 1u << 3,     // controller restarted after bus-off
  kEventErrorActive = 1u << 4,   // back to error-active
  kEventTxTimeout = 1u << 5,     // a frame was not sent in time
  kEventNoAck = 1u << 6,         // nobody acknowledged our frame
  kEventOverflow = 1u << 7,      // controller RX or TX buffer overflow
  kEventProtocol = 1u << 8,      // bit, stuff or form error (berr-reporting)
  kEventLostArbitration = 1u << 9,
};

// Error-frame content as the kernel reports it.
struct ErrorFrameInfo {
  uint32_t events = kEventNone;  // BusEvent bits
  bool has_counters = false;     // CAN_ERR_CNT: tx/rx error counters valid
  uint8_t tx_errors = 0;
  uint8_t rx_errors = 0;
};

// Decodes an error frame (id & kErrFlag) into events; a non-error frame gives no events.
// Layout from <linux/can/error.h>: class bits in the id, controller state in data[1],
// error counters in data[6] (TX) and data[7] (RX).
ErrorFrameInfo decode_error_frame(const CanFrame& frame);

// Short name of one event bit, for logs ("bus-off", "error-passive", ...).
const char* bus_event_name(uint32_t event_bit);

}  // namespace dodont::can
