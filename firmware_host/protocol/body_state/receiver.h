// Host side of the body-state node protocol (models/BODY_STATE.md §7): assembles the frames of a
// sample, checks every frame (CRC, length, counter, index, padding), the counter across frames
// (torn) and across samples (repeated, out of order, lost), and tells how fresh the last accepted
// sample is. Plain data, no allocation: the bridge and the replay feed it every frame of the
// node's bus.
#pragma once

#include <cstdint>

#include "can/can_frame.h"
#include "protocol/body_state/codec.h"

namespace dodont::body_state {

// Why the body state cannot be used. kNone: a sample younger than the timeout, no fault since
// the last clear_fault().
enum class Fault : uint8_t {
  kNone,
  kMissing,     // no sample accepted yet
  kStale,       // the last accepted sample is older than the timeout (or was, when one arrived)
  kLength,      // frame of the wrong length or kind (classic / FD, remote)
  kCrc,         // CRC over Data ID and payload does not match
  kCounter,     // counter nibble 15
  kIndex,       // frame index disagrees with the identifier
  kPadding,     // non-zero padding
  kTorn,        // frames of one sample with different counters, or one frame twice
  kRepeated,    // a whole sample with the last accepted sample's counter
  kOutOfOrder,  // the counter moved back or skipped more than max_delta_counter
  kNoEstimate,  // a field holds -32768
};
const char* fault_name(Fault f);

struct ReceiverCounters {
  uint64_t frames = 0;   // frames on the node's ids that passed the frame checks
  uint64_t samples = 0;  // accepted samples
  uint64_t lost = 0;     // samples the counter says were skipped (within max_delta_counter)
  uint64_t length = 0, crc = 0, counter = 0, index = 0, padding = 0;
  uint64_t torn = 0, repeated = 0, out_of_order = 0, no_estimate = 0;
  uint64_t gaps = 0;  // samples that arrived more than the timeout after the previous one
  uint64_t faults() const {
    return length + crc + counter + index + padding + torn + repeated + out_of_order + no_estimate +
           gaps;
  }
};

enum class FrameResult : uint8_t {
  kNotOurs,  // not on the node's identifiers: the caller handles it
  kPart,     // a good frame of a sample still missing frames
  kSample,   // a sample was accepted
  kFault,    // refused; last_fault() says why (also latched)
};

class Receiver {
 public:
  // max_delta_counter 1..7, timeout_ns > 0.
  void configure(const Layout& layout, int max_delta_counter, int64_t timeout_ns);
  // Forgets every sample and fault (a new run).
  void reset();
  // Clears the latched fault (re-enable); samples and the counter sequence are kept.
  void clear_fault() { latched_ = Fault::kNone; }

  // One received frame. t_ns: its receive time (CLOCK_MONOTONIC).
  FrameResult handle(const can::CanFrame& f, int64_t t_ns);

  // kNone when the body state is usable at now_ns; else the latched fault, kMissing or kStale.
  Fault health(int64_t now_ns) const;

  const Layout& layout() const { return layout_; }
  bool has_sample() const { return have_sample_; }
  const Sample& latest() const { return latest_; }  // raw fields of the last accepted sample
  int64_t latest_ns() const { return latest_ns_; }  // receive time of its last frame
  Fault latched() const { return latched_; }
  Fault last_fault() const { return last_fault_; }
  const ReceiverCounters& counters() const { return counters_; }

 private:
  FrameResult fault(Fault f);

  Layout layout_;
  int frames_ = 0;
  int max_delta_ = 1;
  int64_t timeout_ns_ = 0;
  uint32_t all_mask_ = 0;

  Sample building_;
  uint32_t have_mask_ = 0;  // frames of building_ received
  uint8_t building_counter_ = 0;

  Sample latest_;
  bool have_sample_ = false;
  int64_t latest_ns_ = 0;
  bool have_counter_ = false;  // last_counter_ is a reference for the next delta
  uint8_t last_counter_ = 0;

  Fault latched_ = Fault::kNone;
  Fault last_fault_ = Fault::kNone;
  ReceiverCounters counters_;
};

}  // namespace dodont::body_state
