// In-process CAN bus for unit tests: ports implementing CanTransport, a test-driven clock, bounded
// per-port receive queues, and fault injection (dropped sends, error frames).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "can/transport.h"

namespace dodont::can {

class InprocBus;

// One endpoint on an InprocBus. Frames a port sends reach every other port (as on vcan with
// loopback on), never itself.
class InprocPort final : public CanTransport {
 public:
  SendResult send(const CanFrame& frame) override;
  ReceiveResult receive(CanFrame* out, ErrorFrameInfo* info, int64_t timeout_ns) override;
  const char* name() const override { return name_.c_str(); }
  const char* last_error() const override { return error_.c_str(); }
  const TransportCounters& counters() const override { return counters_; }

  // The next n send() calls return kDropped (as ENOBUFS would) and put nothing on the bus.
  void drop_next_sends(int n) { drop_sends_ = n; }
  // Every send() fails with kError until cleared (a dead interface).
  void fail_sends(bool on) { fail_sends_ = on; }
  // Frames waiting in this port's receive queue.
  size_t pending() const { return count_; }
  // Frames this port lost because its queue was full.
  uint64_t overflowed() const { return overflowed_; }

 private:
  friend class InprocBus;
  InprocPort(InprocBus* bus, std::string name, size_t capacity);
  void deliver(const CanFrame& frame);

  InprocBus* bus_;
  std::string name_;
  std::string error_;
  std::vector<CanFrame> ring_;  // fixed capacity, allocated once
  size_t head_ = 0, count_ = 0;
  uint64_t overflowed_ = 0;
  int drop_sends_ = 0;
  bool fail_sends_ = false;
  TransportCounters counters_;
};

class InprocBus {
 public:
  // Wall-clock timestamps are the bus time plus this epoch (2024-01-01T00:00:00Z).
  static constexpr int64_t kWallEpochNs = 1704067200LL * 1000000000LL;

  explicit InprocBus(std::string name = "inproc0") : name_(std::move(name)) {}

  // Adds a port with a bounded receive queue. The bus owns it; the pointer stays valid.
  InprocPort* add_port(const std::string& port_name, size_t queue_capacity = 256);

  // Bus time used to timestamp deliveries (tests advance it).
  void set_time_ns(int64_t t) { now_ns_ = t; }
  int64_t time_ns() const { return now_ns_; }

  // Puts an error frame on every port, as a CAN controller reports one.
  void inject_error_frame(uint32_t error_class, const uint8_t (&data)[8]);

  // Called for every frame that reaches the wire (after fault injection), with the sender's name.
  void set_tap(std::function<void(const CanFrame&, const char* sender)> tap) {
    tap_ = std::move(tap);
  }

  const std::string& name() const { return name_; }

 private:
  friend class InprocPort;
  void transmit(const InprocPort* from, const CanFrame& frame);

  std::string name_;
  int64_t now_ns_ = 0;
  std::vector<std::unique_ptr<InprocPort>> ports_;
  std::function<void(const CanFrame&, const char*)> tap_;
};

}  // namespace dodont::can
