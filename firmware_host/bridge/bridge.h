// Command bridge: runs the MIT motors of one robot profile over CAN transports with a lifecycle
// (configure, activate, read, write, deactivate) and the safety layer (limits, watchdogs, e-stop).
//
// What each state guarantees:
//   kUnconfigured  no transport, nothing is sent.
//   kInactive      buses open; each write() sends only zero-gain commands (kp = kd = v = t = 0)
//                  to poll feedback, or set-zero when requested. Setpoints are ignored (counted):
//                  no write() in this state can make a motor produce torque.
//   kEnabling      zero-gain command, then enter motor mode, then zero-gain commands until every
//                  motor has replied after enter with a sane reply (inside its joint limits
//                  widened by the profile's enable_tolerance_rad, no error code); else it
//                  disables again. Never sends set-zero.
//   kActive        one limited setpoint per motor per write(), gains and feed-forward torque
//                  ramped from 0 over gain_ramp. No fresh setpoint for setpoint_timeout -> damping
//                  (kp 0, kd damping_kd); for setpoint_exit more -> disable. A motor whose last
//                  reply is older than reply_timeout puts its bus in damping until the next enable.
//   kDisabling     damping for damp_before_exit, then exit motor mode (3 frames), then the
//                  target state (kInactive, kFault or kEstop).
//   kFault         a bus went bus-off, lost its motors for bus_lost or dropped frames for
//                  enobufs_fault_cycles cycles: that bus is silent, the others were damped and
//                  exited. Only rearm() leaves this state (to kInactive), and only once the bus
//                  is usable again.
//   kEstop         latched: damping, exit motor mode, then silence until the process ends.
//
// Body state (models/BODY_STATE.md): frames on the profile's body_state node ids are decoded by
// the bridge's body_state::Receiver in every state (body() for status and the runner). When
// set_body_required(true) (dodont-run with a policy that observes the body state): enabling waits
// for a usable sample (else it fails after enable_reply_timeout), and while active a node fault
// (CRC, length, counter, index, padding, torn, repeated, out of order, no estimate: at the frame)
// or a stale/missing sample (older than body_state.timeout_us <= reply_timeout_us: at the next
// read()) damps every motor until the next enable, like a silent motor damps its bus.
//
// Two setpoint paths: set_setpoint() takes joint-space floats (dodont-bridge's operator commands);
// set_setpoint_raw() takes the MIT command fields as integers in motor space (dodont-run), clamped
// in the integer domain to the codes of the profile's limits (raw_limits()) and ramped with an
// integer gain factor, so the runner's integer commands reach the wire unchanged when inside.
//
// Encoder faults (kActive, from each reply with a valid position, motor space; the rule is
// safety/encoder_check.h, the watchdogs' ages safety/watchdog.h):
//   stuck        the position code is identical in encoder.stuck_replies replies in a row while
//                the joint must be moving: the commanded target moved more than stuck_motion_rad
//                since the code froze (with kp > 0), or every frozen reply reported |v| >=
//                stuck_velocity_rad_s. Both mean "should have changed by many codes".
//   implausible  a jump between consecutive replies larger than v_max * dt + jump_margin_rad
//                (at once), or implausible_count of the last implausible_window replies with
//                |dp/dt - mean(v)| > velocity_error_rad_s (dt from receive stamps, checked when
//                period/2 <= dt <= 4 periods). Real encoder noise (a few counts) stays far below.
//   Either: the motor's bus damps at once, then the whole robot disables into kFault (damping for
//   damp_before_exit, exit motor mode), counted in MotorStatus and logged as an event.
//
// Time: every method takes now_ns on CLOCK_MONOTONIC; watchdogs compare it with receive
// timestamps (CanFrame::mono_ns), never with loop counts. read() and write() do not allocate.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>

#include "bridge/joint_map.h"
#include "bridge/safety/encoder_check.h"
#include "bridge/safety/limiter.h"
#include "bridge/safety/raw_limits.h"
#include "bridge/safety/watchdog.h"
#include "can/socketcan.h"
#include "can/transport.h"
#include "profile/profile.h"
#include "protocol/body_state/receiver.h"

namespace dodont::bridge {

enum class State { kUnconfigured, kInactive, kEnabling, kActive, kDisabling, kFault, kEstop };
enum class Status { kOk, kError, kDeactivate };
enum class BusMode { kNormal, kDamping, kStopped };

const char* state_name(State s);

// Observes every frame the bridge sends or receives (for candump logs). Must not block.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  virtual void on_frame(int bus, const can::CanFrame& frame, bool transmitted) = 0;
};

enum class EventKind : uint8_t {
  kEnableStarted,
  kEnabled,
  kEnableFailedNoReply,      // motor did not reply to enter-motor-mode in time
  kEnableFailedOutOfLimits,  // reply position outside the joint limits
  kEnableFailedMotorError,   // reply carried an error code
  kEnableRefused,            // activate() in the wrong state or during set-zero silence
  kDisableStarted,
  kDisabled,
  kSetpointStale,  // -> damping
  kSetpointResumed,
  kReplyTimeout,  // motor reply too old: its bus damps
  kBusLost,       // motor silent for bus_lost: fault
  kBusOff,
  kErrorPassive,
  kErrorWarning,
  kRestarted,
  kDropFault,   // ENOBUFS/EAGAIN for enobufs_fault_cycles cycles
  kSendFault,   // transport send error
  kMotorError,  // reply error code while active
  kFault,
  kEstop,
  kRearmed,
  kRearmRefused,
  kZeroSent,
  kEncoderStuck,             // position code frozen while the joint must move: fault
  kEncoderImplausible,       // position jump or velocity inconsistent with position: fault
  kBodyFault,                // body-state node frame or sample refused (detail: body_state::Fault)
  kBodyStale,                // body state missing or older than its timeout (detail: age in us)
  kEnableFailedNoBodyState,  // no usable body-state sample by enable_reply_timeout
};

const char* event_name(EventKind k);

struct Event {
  int64_t t_ns = 0;
  EventKind kind = EventKind::kFault;
  int16_t motor = -1;  // profile index, -1 if none
  int16_t bus = -1;
  int32_t detail = 0;  // error code, count, ...
};

struct MotorStatus {
  JointState joint;             // last valid feedback, joint space
  mit::ReplyRaw raw;            // last reply as on the wire
  bool position_valid = false;  // a reply with an unsaturated position has arrived
  int64_t reply_mono_ns = -1;   // receive time of the last reply, -1: never
  bool replied_since_enter = false;
  uint64_t replies = 0;
  uint64_t saturated = 0;      // replies with position at the field's end (0 or 0xFFFF)
  uint64_t error_replies = 0;  // replies with a CubeMars error code
  uint64_t clamps = 0;         // setpoints the limiter changed
  uint64_t reply_timeouts = 0;
  uint64_t implausible_replies = 0;  // replies failing the jump or velocity-consistency check
  uint64_t encoder_faults = 0;       // stuck or implausible trips
};

struct BusStatus {
  BusMode mode = BusMode::kNormal;
  bool bus_off = false;  // latched until a restarted event
  bool error_passive = false;
  uint64_t malformed = 0;    // replies of a wrong length or kind (FD, extended, remote)
  uint64_t unknown_ids = 0;  // frames from ids / motor ids not in the profile
  uint64_t dropped = 0;      // ENOBUFS / EAGAIN drops
  uint64_t send_errors = 0;
  int drop_cycles = 0;  // consecutive write() cycles with a drop or error
  uint64_t bus_events = 0;
};

struct BridgeCounters {
  uint64_t cycles = 0;
  uint64_t setpoints_accepted = 0;
  uint64_t setpoints_ignored = 0;   // not active
  uint64_t setpoints_rejected = 0;  // non-finite or bad index: never turned into a command
  uint64_t clamps = 0;
  uint64_t stale_trips = 0;
  uint64_t events_lost = 0;  // event ring overflow
  uint64_t encoder_faults = 0;
  uint64_t body_trips = 0;  // body-state faults or staleness that damped the robot
};

// Socket options of a host program on the profile's buses: kernel filters that pass the motor
// replies (host id) and the body-state node's frames, CAN FD when the node sends FD.
can::SocketCanOptions host_socket_options(const profile::RobotProfile& p);

class Bridge {
 public:
  static constexpr int kExitFrames = 3;      // exit-motor-mode frames sent when disabling
  static constexpr int kEventCapacity = 64;  // event ring size
  static constexpr int64_t kZeroSilenceNs = 1500000000;  // motors are silent ~1 s after set-zero
  static constexpr int kMaxFramesPerRead = 256;          // per bus per read(): bounded loop

  // Validates the profile and binds one transport per profile bus (same order). kInactive on
  // success; on failure *error says why and the bridge stays kUnconfigured.
  bool configure(const profile::RobotProfile& profile, std::span<can::CanTransport* const> buses,
                 std::string* error);

  // Starts the enable sequence (kInactive only).
  Status activate(int64_t now_ns);
  // Damps, then exits motor mode, then kInactive.
  Status deactivate(int64_t now_ns);
  // Latched emergency stop: damping, exit motor mode, then silence. Safe to call repeatedly.
  void estop(int64_t now_ns);
  // kFault -> kInactive once no bus is bus-off. Refused otherwise (event says why).
  Status rearm(int64_t now_ns);
  // Sends set-zero to one motor (index) or all (-1) at the next write(); kInactive only.
  Status zero(int motor, int64_t now_ns);

  // Setpoint for one joint, or all joints in profile order. Ignored unless active; rejected
  // (counted) when non-finite or the index is out of range.
  bool set_setpoint(int motor, const JointCommand& c, int64_t now_ns);
  bool set_setpoints(std::span<const JointCommand> c, int64_t now_ns);
  // Raw MIT fields (motor space) for one motor, or all motors in profile order. Same state rules
  // as set_setpoint(); out-of-range codes are clamped at write() (counted in clamps).
  bool set_setpoint_raw(int motor, const mit::CommandRaw& c, int64_t now_ns);
  bool set_setpoints_raw(std::span<const mit::CommandRaw> c, int64_t now_ns);

  // Drains every bus: replies update feedback; error frames update bus state; then watchdogs.
  Status read(int64_t now_ns);
  // Sends this cycle's frame to every motor according to the state.
  Status write(int64_t now_ns);

  State state() const { return state_; }
  const profile::RobotProfile& profile() const { return profile_; }
  const MotorStatus& motor(int i) const { return motors_[i]; }
  const BusStatus& bus(int b) const { return buses_[b]; }
  const BridgeCounters& counters() const { return counters_; }
  const RawLimits& raw_limit(int i) const { return raw_limits_[i]; }
  // The last command frame's fields sent to motor i (zero before the first).
  const mit::CommandRaw& last_command(int i) const { return last_sent_[i]; }
  bool setpoint_stale() const { return stale_; }
  // Gain ramp factor in [0, 1] at now_ns (1 when not ramping).
  float ramp(int64_t now_ns) const;

  // Oldest unread event; false when none.
  bool pop_event(Event* out);
  // One line for an event ("motor 'bthigh' (bus 0 id 1): reply-timeout").
  void format_event(const Event& e, char* buf, size_t size) const;

  void set_frame_sink(FrameSink* sink) { sink_ = sink; }

  // Whether the body state must be usable to enable and stay undamped (see the top comment).
  // Refused (false) when the profile has no body_state node.
  bool set_body_required(bool required);
  bool body_required() const { return body_required_; }
  // The body-state node as decoded from the bus (empty without a body_state node).
  const body_state::Receiver& body() const { return body_rx_; }
  // True while the robot damps because of the body state (until the next enable).
  bool body_damping() const { return body_damping_; }

 private:
  struct Slot {
    JointCommand setpoint;
    mit::CommandRaw raw;  // used when is_raw
    bool is_raw = false;
    bool pending_zero = false;
  };
  void push_event(int64_t t, EventKind k, int motor = -1, int bus = -1, int32_t detail = 0);
  void handle_frame(int b, const can::CanFrame& f, int64_t now_ns);
  void check_encoder(int i, const mit::ReplyRaw& raw, int64_t t_ns, int64_t now_ns);
  void encoder_fault(int i, EventKind why, int32_t detail, int64_t now_ns);
  bool accept_setpoint(int64_t now_ns);
  void handle_bus_event(int b, uint32_t events, int64_t now_ns);
  void stop_bus(int b, EventKind why, int64_t now_ns, int motor = -1);
  void begin_disable(State target, int64_t now_ns);
  void run_watchdogs(int64_t now_ns);
  void finish_enable_check(int64_t now_ns);
  bool send(int b, const can::CanFrame& f);
  bool send_command(int i, const mit::Command& c);
  bool send_raw(int i, const mit::CommandRaw& c);
  bool send_special(int i, const uint8_t (&payload)[8]);
  JointCommand damping(int i) const;
  void body_trip(EventKind why, int32_t detail, int64_t now_ns);

  profile::RobotProfile profile_;
  std::array<can::CanTransport*, profile::kMaxBuses> transports_{};
  std::array<BusStatus, profile::kMaxBuses> buses_{};
  std::array<std::array<int8_t, 128>, profile::kMaxBuses> by_id_{};  // motor index by can id
  std::array<MotorStatus, profile::kMaxMotors> motors_{};
  std::array<Slot, profile::kMaxMotors> slots_{};
  std::array<RawLimits, profile::kMaxMotors> raw_limits_{};
  std::array<mit::CommandRaw, profile::kMaxMotors> last_sent_{};
  std::array<EncoderTrack, profile::kMaxMotors> encoder_{};
  std::array<bool, profile::kMaxBuses> dropped_this_cycle_{};
  BridgeCounters counters_;

  State state_ = State::kUnconfigured;
  State disable_target_ = State::kInactive;
  enum class EnablePhase { kZeroGain, kEnter, kAwaitReplies } phase_ = EnablePhase::kZeroGain;
  int64_t enter_sent_ns_ = 0;
  int64_t active_since_ns_ = 0;  // watchdog reference right after enabling
  int64_t ramp_start_ns_ = 0;
  int64_t last_setpoint_ns_ = 0;
  int64_t stale_since_ns_ = 0;
  bool stale_ = false;
  int64_t disable_start_ns_ = 0;
  int exit_frames_sent_ = 0;
  int64_t zero_quiet_until_ns_ = 0;

  std::array<Event, kEventCapacity> events_{};
  int event_head_ = 0, event_count_ = 0;
  FrameSink* sink_ = nullptr;

  body_state::Receiver body_rx_;
  bool body_required_ = false;
  bool body_damping_ = false;
};

}  // namespace dodont::bridge
