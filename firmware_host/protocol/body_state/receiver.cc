// Body-state receiver: sample assembly and the E2E checks of models/BODY_STATE.md §7.
#include "protocol/body_state/receiver.h"

namespace dodont::body_state {

const char* fault_name(Fault f) {
  switch (f) {
    case Fault::kNone:
      return "ok";
    case Fault::kMissing:
      return "missing (no sample yet)";
    case Fault::kStale:
      return "stale (no new sample within timeout)";
    case Fault::kLength:
      return "wrong frame length";
    case Fault::kCrc:
      return "wrong CRC";
    case Fault::kCounter:
      return "invalid counter 15";
    case Fault::kIndex:
      return "frame index disagrees with id";
    case Fault::kPadding:
      return "non-zero padding";
    case Fault::kTorn:
      return "torn sample (frames with different counters)";
    case Fault::kRepeated:
      return "repeated counter";
    case Fault::kOutOfOrder:
      return "counter out of order";
    case Fault::kNoEstimate:
      return "field without an estimate (-32768)";
  }
  return "?";
}

void Receiver::configure(const Layout& layout, int max_delta_counter, int64_t timeout_ns) {
  layout_ = layout;
  frames_ = valid_layout(layout) ? frame_count(layout) : 0;
  max_delta_ = max_delta_counter;
  timeout_ns_ = timeout_ns;
  all_mask_ = frames_ > 0 ? (frames_ >= 32 ? ~0u : (1u << frames_) - 1u) : 0;
  reset();
}

void Receiver::reset() {
  have_mask_ = 0;
  have_sample_ = false;
  have_counter_ = false;
  latest_ = Sample{};
  latest_ns_ = 0;
  latched_ = last_fault_ = Fault::kNone;
  counters_ = {};
}

FrameResult Receiver::fault(Fault f) {
  switch (f) {
    case Fault::kLength:
      ++counters_.length;
      break;
    case Fault::kCrc:
      ++counters_.crc;
      break;
    case Fault::kCounter:
      ++counters_.counter;
      break;
    case Fault::kIndex:
      ++counters_.index;
      break;
    case Fault::kPadding:
      ++counters_.padding;
      break;
    case Fault::kTorn:
      ++counters_.torn;
      break;
    case Fault::kRepeated:
      ++counters_.repeated;
      break;
    case Fault::kOutOfOrder:
      ++counters_.out_of_order;
      break;
    case Fault::kNoEstimate:
      ++counters_.no_estimate;
      break;
    case Fault::kStale:
      ++counters_.gaps;
      break;
    default:
      break;
  }
  last_fault_ = f;
  if (latched_ == Fault::kNone) latched_ = f;
  return FrameResult::kFault;
}

FrameResult Receiver::handle(const can::CanFrame& f, int64_t t_ns) {
  if (frames_ == 0 || frame_index(layout_, f) < 0) return FrameResult::kNotOurs;
  int k = -1;
  uint8_t c = 0;
  switch (unpack_frame(layout_, f, &k, &c, &building_)) {
    case FrameCheck::kOk:
      break;
    case FrameCheck::kNotOurs:
      return FrameResult::kNotOurs;
    case FrameCheck::kWrongLength:
      return fault(Fault::kLength);
    case FrameCheck::kWrongCrc:
      return fault(Fault::kCrc);
    case FrameCheck::kWrongCounter:
      return fault(Fault::kCounter);
    case FrameCheck::kWrongIndex:
      return fault(Fault::kIndex);
    case FrameCheck::kWrongPadding:
      return fault(Fault::kPadding);
  }
  ++counters_.frames;
  const uint32_t bit = 1u << k;
  FrameResult torn = FrameResult::kPart;
  if (have_mask_ != 0 && (c != building_counter_ || (have_mask_ & bit) != 0)) {
    // The sample being assembled will never complete: drop it, start over with this frame
    // (its fields are already in building_).
    torn = fault(Fault::kTorn);
    have_mask_ = 0;
  }
  if (have_mask_ == 0) building_counter_ = c;
  have_mask_ |= bit;
  if (have_mask_ != all_mask_) return torn;
  have_mask_ = 0;

  // A complete sample: every field holds an estimate, the counter advanced.
  for (int i = 0; i < layout_.field_count; ++i) {
    if (building_.value[static_cast<size_t>(i)] == kInvalidValue) return fault(Fault::kNoEstimate);
  }
  // A sample after a silence longer than the timeout: the silence is a stale fault, whoever
  // polls health(); the counter cannot be compared across it (it may have wrapped), so the
  // receiver takes the sample and follows its counter.
  const bool gap = have_sample_ && t_ns - latest_ns_ > timeout_ns_;
  if (have_counter_ && !gap) {
    const int delta = (c + kCounterModulo - last_counter_) % kCounterModulo;
    if (delta == 0) return fault(Fault::kRepeated);
    if (delta > max_delta_) {
      last_counter_ = c;  // follow the new sequence; the fault stays latched
      return fault(Fault::kOutOfOrder);
    }
    counters_.lost += static_cast<uint64_t>(delta - 1);
  }
  have_counter_ = true;
  last_counter_ = c;
  building_.counter = c;
  latest_ = building_;
  have_sample_ = true;
  latest_ns_ = t_ns;
  ++counters_.samples;
  if (gap) return fault(Fault::kStale);
  return torn == FrameResult::kFault ? FrameResult::kFault : FrameResult::kSample;
}

Fault Receiver::health(int64_t now_ns) const {
  if (latched_ != Fault::kNone) return latched_;
  if (!have_sample_) return Fault::kMissing;
  if (now_ns - latest_ns_ > timeout_ns_) return Fault::kStale;
  return Fault::kNone;
}

}  // namespace dodont::body_state
