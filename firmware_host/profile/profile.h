// Robot hardware profile: joint <-> CAN id mapping, protocol ranges, limits, gains and watchdog
// timeouts, loaded from a JSON file (format in models/profiles/README.md) and validated.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "protocol/body_state/codec.h"
#include "protocol/mit/codec.h"

namespace dodont::profile {

inline constexpr int kMaxMotors = 32;  // bounded state: every per-motor array has this size
inline constexpr int kMaxBuses = 8;
inline constexpr int kMaxJointName = 32;  // bytes including NUL
inline constexpr int kMaxCanId = 127;     // the firmware's CAN_ID setting is 7 bits

struct MotorProfile {
  char joint[kMaxJointName] = {};  // joint name as in the MJCF model
  uint8_t can_id = 0;              // 1..127, unique per bus
  uint8_t bus = 0;                 // index into the interface list (--can IFACE,IFACE...)
  int8_t direction = 1;            // +1 or -1: joint = direction * motor + offset
  float offset_rad = 0;            // joint angle at motor zero
  mit::Ranges ranges;              // protocol ranges, must match the motor's firmware
  float position_min_rad = 0;      // joint-space position limits
  float position_max_rad = 0;
  float torque_limit_nm = 0;  // |feed-forward torque| cap, <= ranges.t_max
  float default_kp = 0;       // Nm/rad, gains used when holding and for streams without gains
  float default_kd = 0;       // Nm*s/rad
  float damping_kd = 0;       // Nm*s/rad, damping mode: kp = 0, kd = damping_kd, v = t = 0
};

// Watchdogs and sequencing, all in nanoseconds on CLOCK_MONOTONIC.
struct Timing {
  int64_t period_ns = 2000000;                  // control period (500 Hz, Mini Cheetah)
  int64_t setpoint_timeout_ns = 6000000;        // no fresh setpoint for this long -> damping
  int64_t setpoint_exit_ns = 500000000;         // damping from staleness for this long -> exit
  int64_t reply_timeout_ns = 6000000;           // motor reply older than this -> its bus damps
  int64_t bus_lost_ns = 100000000;              // motor silent this long -> bus lost, fault
  int64_t enable_reply_timeout_ns = 100000000;  // replies to enter-motor-mode must arrive by then
  int64_t gain_ramp_ns = 500000000;             // kp, kd ramp from 0 after enabling
  int64_t damp_before_exit_ns = 100000000;      // disable / e-stop: damp this long, then exit
  int enobufs_fault_cycles = 10;                // consecutive cycles with drops -> fault
};

// Encoder plausibility checks of the bridge (bridge.h, "Encoder faults"). Motor space.
struct EncoderChecks {
  int stuck_replies = 25;             // identical position codes in a row before "stuck" (0: off)
  float stuck_motion_rad = 0.1f;      // commanded target moved this far (kp > 0) since the freeze
  float stuck_velocity_rad_s = 0.5f;  // or every frozen reply reported |v| at least this
  float jump_margin_rad = 0.02f;      // jump between replies > v_max * dt + margin: implausible
  float velocity_error_rad_s = 5.0f;  // |dp/dt - mean(v)| above this: an inconsistent reply
  int implausible_window = 20;        // replies considered (1..32)
  int implausible_count = 5;          // inconsistent replies in the window -> fault (0: off)
};

inline constexpr int kMaxBodyFieldName = 48;  // bytes including NUL
inline constexpr int kMaxBodyUnit = 16;

// One field of the body-state node (models/BODY_STATE.md): an observation element the trainer
// writes, its unit, and the range +-range that maps to raw +-32767.
struct BodyField {
  char name[kMaxBodyFieldName] = {};  // "q:rootx", "sensor:imu_gyro:2", "upright:torso"
  char unit[kMaxBodyUnit] = {};       // "m", "rad", "m/s", "rad/s", "m/s^2", "1", "asinh(N)", ...
  float range = 0;                    // > 0, in unit
  float sim_noise_std = 0;            // emulation only (dodont-simbus): white noise, in unit
  float sim_bias = 0;                 // emulation only: constant offset, in unit
};

// The body-state node: a state-estimation board on one of the CAN buses.
struct BodyStateNode {
  bool present = false;
  int bus = 0;
  body_state::Layout layout;   // transport, ids, Data ID, field count
  int rate_hz = 0;             // samples per second the node sends
  int64_t timeout_ns = 0;      // no new valid sample for this long -> damping
  int max_delta_counter = 2;   // counter steps accepted between samples (1: no loss allowed)
  int64_t sim_latency_ns = 0;  // emulation only: state-to-frame delay
  std::array<BodyField, body_state::kMaxFields> fields{};

  int field_count() const { return layout.field_count; }
  // Index of the field carrying observation element `name`, or -1.
  int find_field(const std::string& name) const;
  int64_t sample_period_ns() const { return rate_hz > 0 ? 1000000000LL / rate_hz : 0; }
};

struct RobotProfile {
  std::string name;                 // "cheetah", "quadruped"
  std::string model;                // MJCF file name in models/mjcf/ the joints refer to
  uint32_t host_id = mit::kHostId;  // id the motors reply on
  int bus_count = 0;
  int motor_count = 0;
  std::array<MotorProfile, kMaxMotors> motors{};
  Timing timing;
  EncoderChecks encoder;
  // Enable accepts a joint measured up to this far outside its position limits (a joint resting
  // at a hard stop just past the software limit); commands are still clamped inside the limits.
  float enable_tolerance_rad = 0.03f;
  BodyStateNode body;  // present when the profile has a body_state section

  // Index of a joint by name, or -1.
  int find_joint(const std::string& joint) const;
};

// Parses and validates JSON text. source names the file in messages. On failure returns false and
// *error is one line saying what and where ("motors[3] 'knee': can_id 2 already used by ...").
bool parse_profile(const std::string& json_text, const std::string& source, RobotProfile* out,
                   std::string* error);

// Reads path, then parse_profile().
bool load_profile(const std::string& path, RobotProfile* out, std::string* error);

// Checks a profile built in code; returns an empty string when it is valid, else the message.
std::string validate_profile(const RobotProfile& p);

// Worst-case bus time of one MIT exchange (8-byte command + 8-byte reply, fully stuffed,
// 1 Mbit/s): 2 x (55 + 10 * 8) bits = 270 us (ISO 11898-1 frame format).
inline constexpr int64_t kExchangeWorstNs = 270000;

// Worst-case bus time of one body-state frame at 1 Mbit/s with full stuffing (ISO 11898-1 frame
// format): 55 + 10 * bytes bits with an 11-bit id, 25 more with a 29-bit id; FD frames are
// counted with their payload at the nominal rate (no bit-rate switch assumed) plus 20 bits for
// the longer control field and CRC.
int64_t body_frame_worst_ns(const body_state::Layout& l);

}  // namespace dodont::profile
