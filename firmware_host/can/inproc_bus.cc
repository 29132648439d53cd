// In-process CAN bus: synchronous delivery to the other ports' bounded queues.
#include "can/inproc_bus.h"

#include <cstring>

namespace dodont::can {

InprocPort::InprocPort(InprocBus* bus, std::string name, size_t capacity)
    : bus_(bus), name_(std::move(name)), ring_(capacity == 0 ? 1 : capacity) {}

SendResult InprocPort::send(const CanFrame& frame) {
  if (fail_sends_) {
    error_ = "inproc " + name_ + ": send: Network is down";
    ++counters_.send_errors;
    return SendResult::kError;
  }
  if (drop_sends_ > 0) {
    --drop_sends_;
    ++counters_.dropped;
    return SendResult::kDropped;
  }
  if (frame.len > (frame.fd ? kFdMaxLen : kClassicMaxLen)) {
    error_ = "inproc " + name_ + ": send: payload too long";
    ++counters_.send_errors;
    return SendResult::kError;
  }
  ++counters_.sent;
  bus_->transmit(this, frame);
  return SendResult::kSent;
}

ReceiveResult InprocPort::receive(CanFrame* out, ErrorFrameInfo* info, int64_t /*timeout_ns*/) {
  // The test drives time, so waiting would never see new frames: report empty at once.
  if (count_ == 0) return ReceiveResult::kEmpty;
  *out = ring_[head_];
  head_ = (head_ + 1) % ring_.size();
  --count_;
  if (out->error()) {
    ++counters_.error_frames;
    *info = decode_error_frame(*out);
    return ReceiveResult::kBusEvent;
  }
  ++counters_.received;
  return ReceiveResult::kFrame;
}

void InprocPort::deliver(const CanFrame& frame) {
  if (count_ == ring_.size()) {
    ++overflowed_;
    return;
  }
  ring_[(head_ + count_) % ring_.size()] = frame;
  ++count_;
}

InprocPort* InprocBus::add_port(const std::string& port_name, size_t queue_capacity) {
  ports_.emplace_back(new InprocPort(this, port_name, queue_capacity));
  return ports_.back().get();
}

void InprocBus::transmit(const InprocPort* from, const CanFrame& frame) {
  CanFrame f = frame;
  f.mono_ns = now_ns_;
  f.wall_ns = now_ns_ + kWallEpochNs;
  if (tap_) tap_(f, from != nullptr ? from->name_.c_str() : "controller");
  for (auto& p : ports_) {
    if (p.get() != from) p->deliver(f);
  }
}

void InprocBus::inject_error_frame(uint32_t error_class, const uint8_t (&data)[8]) {
  CanFrame f;
  f.id = kErrFlag | (error_class & 0x1FFFFFFFu);
  f.len = 8;
  std::memcpy(f.data, data, 8);
  transmit(nullptr, f);
}

}  // namespace dodont::can
