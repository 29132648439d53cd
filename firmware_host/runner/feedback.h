// Feedback decoding shared by the live loop and replay: MIT replies on the host id become the
// latest raw reply per motor; everything else is counted and never reaches the policy.
#pragma once

#include <array>
#include <cstdint>

#include "can/can_frame.h"
#include "profile/profile.h"
#include "protocol/mit/codec.h"

namespace dodont::runner {

struct FeedbackCounters {
  uint64_t replies = 0;       // accepted replies
  uint64_t malformed = 0;     // host-id frames that are not 6..8-byte classic data frames
  uint64_t unknown_ids = 0;   // frames on other ids, or replies from motor ids not in the profile
  uint64_t own_commands = 0;  // frames on a motor's id (our commands seen in a log): ignored
  uint64_t saturated = 0;     // position at either end of the 16-bit field: not a position
  uint64_t motor_errors = 0;  // replies carrying a CubeMars error code
  uint64_t error_frames = 0;  // bus error frames
  uint64_t body_frames = 0;   // frames of the body-state node (decoded by body_state::Receiver)
};

enum class FeedbackResult : uint8_t { kReply, kIgnored, kRejected };

class FeedbackDecoder {
 public:
  void configure(const profile::RobotProfile& p) {
    profile_ = &p;
    for (auto& bus : by_id_) bus.fill(-1);
    for (int i = 0; i < p.motor_count; ++i)
      by_id_[p.motors[i].bus][p.motors[i].can_id] = static_cast<int8_t>(i);
    reset();
  }
  void reset() {
    valid_.fill(false);
    counters_ = {};
  }

  // One received frame on bus b. A reply is kept only when well formed, from a known motor, not
  // saturated and without an error code.
  FeedbackResult handle(int b, const can::CanFrame& f) {
    if (f.error()) {
      ++counters_.error_frames;
      return FeedbackResult::kIgnored;
    }
    if (profile_->body.present && b == profile_->body.bus &&
        body_state::frame_index(profile_->body.layout, f) >= 0) {
      ++counters_.body_frames;
      return FeedbackResult::kIgnored;
    }
    const uint32_t id = f.raw_id();
    if (f.extended() || id != profile_->host_id) {
      if (!f.extended() && id < 128 && by_id_[b][id] >= 0) {
        ++counters_.own_commands;
        return FeedbackResult::kIgnored;
      }
      ++counters_.unknown_ids;
      return FeedbackResult::kRejected;
    }
    if (f.fd || f.rtr() || f.len < 6 || f.len > 8) {
      ++counters_.malformed;
      return FeedbackResult::kRejected;
    }
    mit::ReplyRaw raw;
    mit::unpack_reply(f.data, f.len, &raw);
    const int i = raw.motor_id < 128 ? by_id_[b][raw.motor_id] : -1;
    if (i < 0) {
      ++counters_.unknown_ids;
      return FeedbackResult::kRejected;
    }
    if (raw.p == 0 || raw.p == 0xFFFF) {
      ++counters_.saturated;
      return FeedbackResult::kRejected;
    }
    if (raw.error_code != 0) {
      ++counters_.motor_errors;
      return FeedbackResult::kRejected;
    }
    latest_[static_cast<size_t>(i)] = raw;
    valid_[static_cast<size_t>(i)] = true;
    ++counters_.replies;
    return FeedbackResult::kReply;
  }

  // True once every motor has delivered one accepted reply.
  bool complete() const {
    for (int i = 0; i < profile_->motor_count; ++i) {
      if (!valid_[static_cast<size_t>(i)]) return false;
    }
    return true;
  }
  const mit::ReplyRaw* latest() const { return latest_.data(); }
  const FeedbackCounters& counters() const { return counters_; }

 private:
  const profile::RobotProfile* profile_ = nullptr;
  std::array<std::array<int8_t, 128>, profile::kMaxBuses> by_id_{};
  std::array<mit::ReplyRaw, profile::kMaxMotors> latest_{};
  std::array<bool, profile::kMaxMotors> valid_{};
  FeedbackCounters counters_;
};

}  // namespace dodont::runner
