// The bridge's watchdogs as pure functions of the profile's timing and CLOCK_MONOTONIC stamps:
// what an age means, not what the bridge then does (bridge.h: damping, disabling, faults).
#pragma once

#include <cstdint>

#include "profile/profile.h"

namespace dodont::bridge {

// A motor's feedback, by the age of its last reply (its receive stamp, or the activation when it
// has not replied since): fresh; older than reply_timeout (its bus damps); older than bus_lost
// (its bus stops).
enum class FeedbackAge : uint8_t { kFresh, kTimedOut, kLost };

inline FeedbackAge feedback_watchdog(int64_t age_ns, const profile::Timing& t) {
  if (age_ns > t.bus_lost_ns) return FeedbackAge::kLost;
  if (age_ns > t.reply_timeout_ns) return FeedbackAge::kTimedOut;
  return FeedbackAge::kFresh;
}

// The upstream setpoints while active: fresh; none for setpoint_timeout (damping from now on);
// stale for setpoint_exit more (disable). stale / stale_since: the state the bridge keeps.
enum class SetpointAge : uint8_t { kFresh, kGoesStale, kStillStale, kExit };

inline SetpointAge setpoint_watchdog(int64_t now_ns, int64_t last_setpoint_ns, bool stale,
                                     int64_t stale_since_ns, const profile::Timing& t) {
  if (!stale) {
    return now_ns - last_setpoint_ns > t.setpoint_timeout_ns ? SetpointAge::kGoesStale
                                                             : SetpointAge::kFresh;
  }
  return now_ns - stale_since_ns > t.setpoint_exit_ns ? SetpointAge::kExit
                                                      : SetpointAge::kStillStale;
}

}  // namespace dodont::bridge
