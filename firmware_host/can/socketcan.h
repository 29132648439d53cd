// SocketCAN (CAN_RAW) transport: one RAII socket bound to one interface, non-blocking, timestamped.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "can/transport.h"

namespace dodont::can {

// One CAN_RAW filter: a frame passes when (rx_id & mask) == (id & mask). Ids carry kEffFlag etc.
struct CanFilter {
  uint32_t id = 0;
  uint32_t mask = 0;
};

// Exact match on one standard id (mask includes EFF and RTR so extended and remote frames with the
// same low bits do not pass; this also takes the kernel's single-id fast path).
inline CanFilter exact_sff_filter(uint32_t id) {
  return {id & kSffMask, kEffFlag | kRtrFlag | kSffMask};
}

struct SocketCanOptions {
  std::string interface;           // "can0", "vcan0"
  bool fd_frames = false;          // CAN_RAW_FD_FRAMES: send and receive CAN FD (needs mtu 72)
  std::vector<CanFilter> filters;  // empty: receive everything
  // CAN_RAW_ERR_FILTER classes: bus-off, controller state, restarted, TX timeout, no ACK
  // (the set recommended for a control bridge; protocol errors may flood).
  uint32_t error_mask = 0x40 | 0x04 | 0x100 | 0x01 | 0x20 | 0x200;
  bool loopback = true;      // keep on: on vcan, local peers only see our frames through it
  bool receive_own = false;  // CAN_RAW_RECV_OWN_MSGS
  int receive_buffer = 0;    // SO_RCVBUF bytes, 0: kernel default
  int send_buffer = 0;       // SO_SNDBUF bytes, 0: kernel default (small keeps stale frames out)
};

// Owns the socket from the first syscall; closes it on destruction. Movable, not copyable.
class SocketCan final : public CanTransport {
 public:
  // Opens and binds. On failure returns null and sets *error to one line naming the interface,
  // the failing call and strerror (a missing device says so).
  static std::unique_ptr<SocketCan> open(const SocketCanOptions& options, std::string* error);

  ~SocketCan() override;
  SocketCan(const SocketCan&) = delete;
  SocketCan& operator=(const SocketCan&) = delete;
  SocketCan(SocketCan&& other) noexcept;
  SocketCan& operator=(SocketCan&& other) noexcept;

  SendResult send(const CanFrame& frame) override;
  ReceiveResult receive(CanFrame* out, ErrorFrameInfo* info, int64_t timeout_ns) override;
  const char* name() const override { return name_; }
  const char* last_error() const override { return error_; }
  const TransportCounters& counters() const override { return counters_; }

  int fd() const { return fd_; }                       // for poll() across several buses
  uint32_t kernel_drops() const { return rx_drops_; }  // SO_RXQ_OVFL: frames the kernel dropped

 private:
  SocketCan() = default;
  void set_error(const char* what, int err);

  int fd_ = -1;
  bool fd_frames_ = false;
  uint32_t rx_drops_ = 0;
  char name_[32] = {};
  char error_[160] = {};
  TransportCounters counters_;
};

// The buses of a program: one socket per interface name (bus k = interfaces[k]), all with
// `options` (its interface field ignored). On failure returns false with *error naming the
// interface (SocketCan::open's line) and leaves both vectors empty.
bool open_buses(const std::vector<std::string>& interfaces, const SocketCanOptions& options,
                std::vector<std::unique_ptr<SocketCan>>* sockets,
                std::vector<CanTransport*>* transports, std::string* error);

}  // namespace dodont::can
