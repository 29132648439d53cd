// Live loop of dodont-run: the runner over the command bridge on any set of CAN transports
// (SocketCAN in the app, the in-process bus in the closed-loop tests), driven by a host
// interface so the same loop runs against real time or a test's simulated time.
#pragma once

#include <cstdint>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

#include "bridge/bridge.h"
#include "bridge/exit_status.h"
#include "camera/frame_source.h"
#include "can/candump_log.h"
#include "can/transport.h"
#include "profile/profile.h"
#include "runner/feedback.h"
#include "runner/frame_log.h"
#include "runner/loop_stats.h"
#include "runner/runner.h"

namespace dodont::runner {

// Time and operator input of the live loop.
class LiveHost {
 public:
  virtual ~LiveHost() = default;
  virtual int64_t now_ns() = 0;  // CLOCK_MONOTONIC (or the test's bus time)
  // Blocks until deadline_ns; returns the wake time (>= deadline_ns).
  virtual int64_t sleep_until(int64_t deadline_ns) = 0;
  virtual bool estop_requested() = 0;  // SIGINT / SIGTERM in the app: latched e-stop
  virtual bool stats_requested() { return false; }
  virtual int64_t wall_ns() { return 0; }  // log stamps when a frame has none
};

struct LiveOptions {
  int64_t duration_ns = 0;            // > 0: deactivate after this long, 0: until e-stop
  can::CandumpWriter* log = nullptr;  // every frame sent and received (may be null / closed)
  std::vector<std::string> ifaces;    // log interface names, one per bus
  bridge::FrameSink* tap = nullptr;   // also sees every frame (tests)
  FILE* diag = stderr;                // events and decisions, one line each
  // A model scored from camera frames (Runner::needs_frames): the camera, configured, delivering
  // RGB24 at the runner's frame size; run_live activates it and deactivates it at the end. At
  // every runner step the newest frame is read and its age taken against now_ns().
  camera::FrameSource* camera = nullptr;
  FrameLogWriter* frame_log = nullptr;  // the camera's input to every step (may be null)
};

struct LiveResult {
  uint64_t ticks = 0;    // loop iterations (profile periods)
  uint64_t steps = 0;    // runner steps
  int runner_every = 1;  // runner steps every this many ticks
  bridge::State final_state = bridge::State::kUnconfigured;
  bridge::BridgeCounters bridge;
  FeedbackCounters feedback;
  body_state::ReceiverCounters body;
  uint64_t camera_frames = 0;  // new frames the runner got
  uint64_t camera_errors = 0;  // failed camera reads (the first one is printed)
};

// Runs until e-stop (returns 0), the end of duration (0), a fault (1) or a failed enable (1).
// The loop ticks at the profile period (the bridge's watchdogs assume it); the runner steps every
// round(runner period / profile period) ticks and its latest command, integer end to end, goes
// to the bridge (set_setpoints_raw) on every active tick. Configuration problems return -1 with
// *error set. Allocates nothing inside the loop.
int run_live(Runner& runner, const profile::RobotProfile& profile,
             std::span<can::CanTransport* const> buses, LiveHost& host, const LiveOptions& opt,
             LoopStats* stats, LiveResult* result, std::string* error);

// dodont-run's exit status for run_live's return and result (bridge/exit_status.h, the same
// convention as dodont-bridge): e-stop 3, fault or failed enable 2, configuration 1, else 0.
inline int live_exit_status(int rc, const LiveResult& r) {
  if (rc < 0) return bridge::kExitUsage;
  if (r.final_state == bridge::State::kEstop) return bridge::kExitStopped;
  return rc != 0 ? bridge::kExitFault : bridge::kExitOk;
}

}  // namespace dodont::runner
