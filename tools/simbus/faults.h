// Fault injection for the simulated motor bus: the fault kinds, the one-line grammar shared by
// --fault flags and scenario files, and the schedule that says which faults are active when.
//
// Line grammar (times in ms from the simbus start; '#' starts a comment):
//   AT_MS KIND TARGET [for=MS] [p=PROB] [ms=DELAY] [std=RAD] [len=N] [code=N]
//   KIND    drop        frames to TARGET are lost with probability p (default 1): no reply
//           delay       replies are sent ms (default 10) late
//           stuck       the encoder reads the value it had when the fault started
//           noise       the encoder adds Gaussian noise of std rad (default 0.01)
//           silent      the motor's CAN link is dead: frames lost, no reply (its own watchdog
//                       then zeroes the setpoint)
//           bus-off     the host's controller reports bus-off (error frame) and cannot transmit
//                       until the fault ends, then "restarted" is reported
//           error-passive  an error-passive error frame (the bus keeps working)
//           reply-len   replies carry len bytes (0..8) instead of the firmware's length
//           motor-error replies carry CubeMars error code (default 1, over-temperature)
//   Body-state node only (TARGET body; silent and drop apply to it too):
//           stale-counter  the alive counter stops advancing (values stay fresh)
//           bad-crc     every frame's CRC byte is wrong
//           frozen      the values stop changing (counter and CRC stay valid)
//           torn        the frames of one sample carry different counters
//   TARGET  a joint name, busN (every motor of bus N), all (every motor), or body (the profile's
//           body-state node; motor faults never reach it otherwise)
//   for=MS  duration (default: until the simbus exits)
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "profile/profile.h"

namespace dodont::simbus {

enum class FaultKind {
  kDrop,
  kDelay,
  kStuckEncoder,
  kNoisyEncoder,
  kSilent,
  kBusOff,
  kErrorPassive,
  kReplyLength,
  kMotorError,
  kStaleCounter,
  kBadCrc,
  kFrozen,
  kTorn,
};

const char* fault_kind_name(FaultKind k);

inline constexpr int64_t kForever = INT64_MAX;

struct Fault {
  FaultKind kind = FaultKind::kDrop;
  int64_t start_ns = 0;       // from the simbus start
  int64_t end_ns = kForever;  // exclusive
  int motor = -1;             // profile index, -1: every motor of `bus` (or all when bus = -1)
  int bus = -1;               // -1: all buses (only meaningful when motor = -1)
  bool body = false;          // targets the body-state node (motor = -1, bus = the node's)
  double value = 0;           // p, delay in ns, std in rad, length or error code (by kind)
  std::string text;           // the line it came from, for logs
};

// Parses one fault line against the profile's joints and buses. Empty / comment lines give
// *is_fault = false. On failure returns false and *error says which token is wrong.
bool parse_fault_line(std::string_view line, const profile::RobotProfile& p, Fault* out,
                      bool* is_fault, std::string* error);

// Reads a scenario file (one fault line each); *error names the file and line on failure.
bool load_fault_file(const std::string& path, const profile::RobotProfile& p,
                     std::vector<Fault>* out, std::string* error);

// True when fault f applies to motor i (profile index) on its bus.
bool fault_targets(const Fault& f, const profile::RobotProfile& p, int motor);

}  // namespace dodont::simbus
