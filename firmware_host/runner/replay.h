// Replay: a recorded candump -l feedback log through the runner's loop with no bus. Control ticks
// are log time t0 + k * period; each tick uses the replies and the body-state sample received up
// to it and writes one command frame per motor stamped with the tick time. A policy that observes
// the body state waits for its first sample; from the first tick at which the body state is
// faulty or stale (models/BODY_STATE.md §7, log time) every command is damping, as the bridge's
// would be until a re-enable. Integer only, so the same model and log give
// the same frames byte for byte on every platform.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "can/candump_log.h"
#include "protocol/body_state/receiver.h"
#include "runner/feedback.h"
#include "runner/frame_log.h"
#include "runner/loop_stats.h"
#include "runner/runner.h"

namespace dodont::runner {

struct ReplayLog {
  std::vector<can::CandumpRecord> records;
  uint64_t bad_lines = 0;  // lines that did not parse: counted, reported, skipped
};

// Reads the whole log before the loop (the loop allocates nothing). Prints at most 10 parse
// errors to `diag` as "PATH:LINE: message". False only when the file cannot be read.
bool read_replay_log(const std::string& path, ReplayLog* log, std::FILE* diag, std::string* error);

struct ReplayResult {
  uint64_t ticks = 0;
  uint64_t steps = 0;    // ticks with complete feedback: commands written
  uint64_t waiting = 0;  // ticks before every motor had replied
  uint64_t frames_out = 0;
  uint64_t foreign_iface = 0;  // records on an interface not in the bus list
  uint64_t body_damped = 0;    // steps written as damping: body state faulty or stale (latched)
  FeedbackCounters feedback;
  body_state::ReceiverCounters body;
  body_state::Fault body_fault = body_state::Fault::kNone;  // what first damped, if anything
  uint64_t after_frames = 0;  // ticks past the frame log's last step: not run, nothing written
};

// ifaces: the bus list (index = profile bus). Empty: interfaces are numbered in order of first
// appearance in the log. Runner decisions are printed to `diag`.
// frames: a model scored from camera frames needs the frame log of the live run (frame_log.h);
// runner step k gets its step k (the motor side ticks on log time, as always, so where the live
// loop missed periods the two steps differ in time, not in what the camera gave), and the replay
// stops stepping where the frame log ends.
bool run_replay(Runner& runner, const profile::RobotProfile& profile, const ReplayLog& log,
                std::vector<std::string> ifaces, can::CandumpWriter* out, std::FILE* diag,
                LoopStats* stats, ReplayResult* result, std::string* error,
                const FrameLog* frames = nullptr);

// Writes one command frame (id = motor CAN id, 8 bytes) for motor i.
can::CanFrame command_frame(const profile::MotorProfile& m, const mit::CommandRaw& c);

// Prints a runner decision as one log line.
void print_decision(std::FILE* out, const Runner& r, const DecisionRecord& d, int64_t t_ns);

}  // namespace dodont::runner
