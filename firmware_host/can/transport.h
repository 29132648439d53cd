// The CAN transport interface the bridge talks to: SocketCAN on a robot, an in-process bus in
// tests.
#pragma once

#include <cstdint>

#include "can/can_frame.h"

namespace dodont::can {

enum class SendResult {
  kSent,     // handed to the driver
  kDropped,  // queue full (ENOBUFS / EAGAIN): the frame is gone and must not be resent stale
  kError,    // any other failure; last_error() says what
};

enum class ReceiveResult {
  kFrame,     // a data or remote frame was stored in *out
  kBusEvent,  // an error frame was stored in *out and decoded into *events
  kEmpty,     // nothing arrived before the timeout
  kError,     // the socket failed; last_error() says what
};

// Counters every transport keeps (read by the bridge's status and logs).
struct TransportCounters {
  uint64_t sent = 0;
  uint64_t dropped = 0;  // ENOBUFS / EAGAIN, frame dropped
  uint64_t send_errors = 0;
  uint64_t received = 0;
  uint64_t error_frames = 0;
  uint64_t receive_errors = 0;
};

// One bus endpoint. Implementations are single-threaded: one control thread per bus calls them.
// Neither send() nor receive() allocates.
class CanTransport {
 public:
  virtual ~CanTransport() = default;

  // Sends one frame without blocking. A full queue drops the frame (counted) rather than waiting.
  virtual SendResult send(const CanFrame& frame) = 0;

  // Waits up to timeout_ns (0: poll) for one frame. Receive timestamps are filled in *out.
  // For kBusEvent, *info holds the decoded error frame.
  virtual ReceiveResult receive(CanFrame* out, ErrorFrameInfo* info, int64_t timeout_ns) = 0;

  // Interface name for messages and logs ("can0", "inproc0").
  virtual const char* name() const = 0;

  // Last failure as one line: interface name, operation and strerror.
  virtual const char* last_error() const = 0;

  virtual const TransportCounters& counters() const = 0;
};

}  // namespace dodont::can
