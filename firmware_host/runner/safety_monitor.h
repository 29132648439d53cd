// Safety monitor: a windowed mean of the instruction/safety score p(s, s') against a threshold,
// with hysteresis, in the score's integer units (thresholds are quantised at configure time).
#pragma once

#include <array>
#include <cstdint>

namespace dodont::runner {

enum class MonitorMode : uint8_t { kNormal, kFallback };

struct MonitorConfig {
  int window = 10;        // scores in the mean (1..kMaxWindow)
  int32_t trip_q = 0;     // mean below this (score units) -> fallback
  int32_t recover_q = 0;  // mean at or above this -> normal again (>= trip_q)
};

class SafetyMonitor {
 public:
  static constexpr int kMaxWindow = 256;

  void configure(const MonitorConfig& c) {
    config_ = c;
    reset();
  }
  void reset() {
    count_ = head_ = 0;
    sum_ = 0;
    mode_ = MonitorMode::kNormal;
  }

  // Adds one score; returns true when the mode changed. Decisions need a full window, so one bad
  // transition right after start cannot trip it and one good one cannot clear it.
  bool update(int32_t score) {
    if (count_ == config_.window) {
      sum_ -= scores_[head_];
    } else {
      ++count_;
    }
    scores_[head_] = score;
    sum_ += score;
    head_ = (head_ + 1) % config_.window;
    if (count_ < config_.window) return false;
    const int64_t w = config_.window;
    if (mode_ == MonitorMode::kNormal && sum_ < w * config_.trip_q) {
      mode_ = MonitorMode::kFallback;
      return true;
    }
    if (mode_ == MonitorMode::kFallback && sum_ >= w * config_.recover_q) {
      mode_ = MonitorMode::kNormal;
      return true;
    }
    return false;
  }

  // The fallback at once, with an empty window, so that returning to normal needs a full window
  // of new scores at or above the recover level. Returns true when the mode changed.
  bool force_fallback() {
    const bool changed = mode_ != MonitorMode::kFallback;
    count_ = head_ = 0;
    sum_ = 0;
    mode_ = MonitorMode::kFallback;
    return changed;
  }

  MonitorMode mode() const { return mode_; }
  // Mean of the window in score units (rounded toward zero); 0 before the first score.
  int32_t mean() const { return count_ == 0 ? 0 : static_cast<int32_t>(sum_ / count_); }
  int count() const { return count_; }
  const MonitorConfig& config() const { return config_; }

 private:
  MonitorConfig config_;
  std::array<int32_t, kMaxWindow> scores_{};
  int count_ = 0, head_ = 0;
  int64_t sum_ = 0;
  MonitorMode mode_ = MonitorMode::kNormal;
};

}  // namespace dodont::runner
