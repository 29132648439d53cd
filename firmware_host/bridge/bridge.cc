// Command bridge: lifecycle state machine, reply demultiplexing, watchdogs and the frames each
// state sends (guarantees per state in bridge.h).
#include "bridge/bridge.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace dodont::bridge {
namespace {

constexpr mit::Command kZeroGain{};  // p = v = kp = kd = t = 0: no torque in any mode

int severity(State target) {
  return target == State::kEstop ? 2 : target == State::kFault ? 1 : 0;
}

}  // namespace

const char* state_name(State s) {
  switch (s) {
    case State::kUnconfigured:
      return "unconfigured";
    case State::kInactive:
      return "inactive";
    case State::kEnabling:
      return "enabling";
    case State::kActive:
      return "active";
    case State::kDisabling:
      return "disabling";
    case State::kFault:
      return "fault";
    case State::kEstop:
      return "estop";
  }
  return "?";
}

const char* event_name(EventKind k) {
  switch (k) {
    case EventKind::kEnableStarted:
      return "enable-started";
    case EventKind::kEnabled:
      return "enabled";
    case EventKind::kEnableFailedNoReply:
      return "enable-failed: no reply to enter-motor-mode";
    case EventKind::kEnableFailedOutOfLimits:
      return "enable-failed: position outside limits";
    case EventKind::kEnableFailedMotorError:
      return "enable-failed: motor reports an error";
    case EventKind::kEnableRefused:
      return "enable-refused";
    case EventKind::kDisableStarted:
      return "disable-started";
    case EventKind::kDisabled:
      return "disabled (exit motor mode sent)";
    case EventKind::kSetpointStale:
      return "setpoint-stale: damping";
    case EventKind::kSetpointResumed:
      return "setpoint-resumed";
    case EventKind::kReplyTimeout:
      return "reply-timeout: bus damping";
    case EventKind::kBusLost:
      return "bus-lost: motor silent";
    case EventKind::kBusOff:
      return "bus-off";
    case EventKind::kErrorPassive:
      return "error-passive";
    case EventKind::kErrorWarning:
      return "error-warning";
    case EventKind::kRestarted:
      return "controller-restarted";
    case EventKind::kDropFault:
      return "persistent send drops (ENOBUFS/EAGAIN) or errors";
    case EventKind::kSendFault:
      return "transport-error";
    case EventKind::kMotorError:
      return "motor-error: bus damping";
    case EventKind::kFault:
      return "fault: re-arm required";
    case EventKind::kEstop:
      return "e-stop latched";
    case EventKind::kRearmed:
      return "re-armed";
    case EventKind::kRearmRefused:
      return "re-arm refused: bus still bus-off";
    case EventKind::kZeroSent:
      return "set-zero sent";
    case EventKind::kEncoderStuck:
      return "encoder-stuck: position frozen while moving, fault";
    case EventKind::kEncoderImplausible:
      return "encoder-implausible: position jump or velocity mismatch, fault";
    case EventKind::kBodyFault:
      return "body-state fault: damping";
    case EventKind::kBodyStale:
      return "body-state stale: damping";
    case EventKind::kEnableFailedNoBodyState:
      return "enable-failed: no usable body-state sample";
  }
  return "?";
}

bool Bridge::configure(const profile::RobotProfile& profile,
                       std::span<can::CanTransport* const> buses, std::string* error) {
  if (state_ != State::kUnconfigured) {
    *error = "bridge: already configured";
    return false;
  }
  const std::string problem = profile::validate_profile(profile);
  if (!problem.empty()) {
    *error = "profile " + profile.name + ": " + problem;
    return false;
  }
  if (static_cast<int>(buses.size()) != profile.bus_count) {
    *error = "bridge: profile '" + profile.name + "' needs " + std::to_string(profile.bus_count) +
             " CAN interface(s), got " + std::to_string(buses.size());
    return false;
  }
  for (size_t b = 0; b < buses.size(); ++b) {
    if (buses[b] == nullptr) {
      *error = "bridge: transport " + std::to_string(b) + " is null";
      return false;
    }
    transports_[b] = buses[b];
  }
  profile_ = profile;
  for (auto& ids : by_id_) ids.fill(-1);
  for (int i = 0; i < profile_.motor_count; ++i) {
    by_id_[profile_.motors[i].bus][profile_.motors[i].can_id] = static_cast<int8_t>(i);
    raw_limits_[i] = raw_limits(profile_.motors[i]);
  }
  if (profile_.body.present) {
    body_rx_.configure(profile_.body.layout, profile_.body.max_delta_counter,
                       profile_.body.timeout_ns);
  }
  state_ = State::kInactive;
  return true;
}

can::SocketCanOptions host_socket_options(const profile::RobotProfile& p) {
  can::SocketCanOptions o;
  o.filters = {can::exact_sff_filter(p.host_id)};
  if (p.body.present) {
    const body_state::Layout& l = p.body.layout;
    for (int k = 0; k < body_state::frame_count(l); ++k) {
      const uint32_t id = body_state::frame_id(l, k);
      o.filters.push_back(l.extended
                              ? can::CanFilter{id, can::kEffFlag | can::kRtrFlag | can::kEffMask}
                              : can::exact_sff_filter(id));
    }
    o.fd_frames = l.transport == body_state::Transport::kFd;
  }
  return o;
}

bool Bridge::set_body_required(bool required) {
  if (required && !profile_.body.present) return false;
  body_required_ = required;
  return true;
}

void Bridge::body_trip(EventKind why, int32_t detail, int64_t now_ns) {
  if (!body_required_ || state_ != State::kActive || body_damping_) return;
  body_damping_ = true;
  ++counters_.body_trips;
  push_event(now_ns, why, -1, profile_.body.bus, detail);
}

void Bridge::push_event(int64_t t, EventKind k, int motor, int bus, int32_t detail) {
  if (event_count_ == kEventCapacity) {
    // Keep the newest: drop the oldest and count it.
    event_head_ = (event_head_ + 1) % kEventCapacity;
    --event_count_;
    ++counters_.events_lost;
  }
  Event& e = events_[(event_head_ + event_count_) % kEventCapacity];
  e = {t, k, static_cast<int16_t>(motor), static_cast<int16_t>(bus), detail};
  ++event_count_;
}

bool Bridge::pop_event(Event* out) {
  if (event_count_ == 0) return false;
  *out = events_[event_head_];
  event_head_ = (event_head_ + 1) % kEventCapacity;
  --event_count_;
  return true;
}

void Bridge::format_event(const Event& e, char* buf, size_t size) const {
  char who[96] = "";
  if (e.motor >= 0 && e.motor < profile_.motor_count) {
    const profile::MotorProfile& m = profile_.motors[e.motor];
    std::snprintf(who, sizeof who, "motor '%s' (bus %d id %d): ", m.joint, m.bus, m.can_id);
  } else if (e.bus >= 0 && e.bus < profile_.bus_count) {
    std::snprintf(who, sizeof who, "bus %d (%s): ", e.bus, transports_[e.bus]->name());
  }
  if (e.kind == EventKind::kBodyFault || e.kind == EventKind::kEnableFailedNoBodyState) {
    std::snprintf(who, sizeof who, "body node (bus %d id 0x%X): ", profile_.body.bus,
                  static_cast<unsigned>(profile_.body.layout.base_id));
    std::snprintf(buf, size, "[%.3f s] %s%s (%s)", static_cast<double>(e.t_ns) * 1e-9, who,
                  event_name(e.kind),
                  body_state::fault_name(static_cast<body_state::Fault>(e.detail)));
    return;
  }
  if (e.kind == EventKind::kBodyStale) {
    std::snprintf(who, sizeof who, "body node (bus %d id 0x%X): ", profile_.body.bus,
                  static_cast<unsigned>(profile_.body.layout.base_id));
  }
  std::snprintf(buf, size, "[%.3f s] %s%s%s", static_cast<double>(e.t_ns) * 1e-9, who,
                event_name(e.kind), e.detail != 0 ? " " : "");
  if (e.detail != 0) {
    const size_t n = std::strlen(buf);
    std::snprintf(buf + n, size - n, "(%d)", e.detail);
  }
}

Status Bridge::activate(int64_t now_ns) {
  if (state_ != State::kInactive || now_ns < zero_quiet_until_ns_) {
    push_event(now_ns, EventKind::kEnableRefused, -1, -1, static_cast<int32_t>(state_));
    return Status::kError;
  }
  for (int i = 0; i < profile_.motor_count; ++i) {
    motors_[i].replied_since_enter = false;
    encoder_[i] = {};
  }
  for (int b = 0; b < profile_.bus_count; ++b) buses_[b].mode = BusMode::kNormal;
  stale_ = false;
  body_damping_ = false;
  body_rx_.clear_fault();  // a fault before this enable does not block it; a new one does
  phase_ = EnablePhase::kZeroGain;
  state_ = State::kEnabling;
  push_event(now_ns, EventKind::kEnableStarted);
  return Status::kOk;
}

Status Bridge::deactivate(int64_t now_ns) {
  if (state_ == State::kEnabling || state_ == State::kActive) {
    begin_disable(State::kInactive, now_ns);
    return Status::kOk;
  }
  return state_ == State::kInactive || state_ == State::kDisabling ? Status::kOk : Status::kError;
}

void Bridge::estop(int64_t now_ns) {
  if (state_ == State::kEstop ||
      (state_ == State::kDisabling && disable_target_ == State::kEstop)) {
    return;
  }
  push_event(now_ns, EventKind::kEstop);
  if (state_ == State::kUnconfigured) {
    state_ = State::kEstop;
    return;
  }
  begin_disable(State::kEstop, now_ns);
}

Status Bridge::rearm(int64_t now_ns) {
  if (state_ == State::kInactive) return Status::kOk;
  if (state_ != State::kFault) {
    push_event(now_ns, EventKind::kRearmRefused, -1, -1, static_cast<int32_t>(state_));
    return Status::kError;
  }
  for (int b = 0; b < profile_.bus_count; ++b) {
    if (buses_[b].bus_off) {
      push_event(now_ns, EventKind::kRearmRefused, -1, b);
      return Status::kError;
    }
  }
  for (int b = 0; b < profile_.bus_count; ++b) {
    buses_[b].mode = BusMode::kNormal;
    buses_[b].drop_cycles = 0;
  }
  state_ = State::kInactive;
  push_event(now_ns, EventKind::kRearmed);
  return Status::kOk;
}

Status Bridge::zero(int motor, int64_t now_ns) {
  if (state_ != State::kInactive || motor < -1 || motor >= profile_.motor_count) {
    return Status::kError;
  }
  for (int i = 0; i < profile_.motor_count; ++i) {
    if (motor == -1 || motor == i) slots_[i].pending_zero = true;
  }
  zero_quiet_until_ns_ = now_ns + kZeroSilenceNs;
  return Status::kOk;
}

bool Bridge::set_setpoint(int motor, const JointCommand& c, int64_t now_ns) {
  const bool finite = std::isfinite(c.q) && std::isfinite(c.qd) && std::isfinite(c.kp) &&
                      std::isfinite(c.kd) && std::isfinite(c.tau);
  if (motor < 0 || motor >= profile_.motor_count || !finite) {
    ++counters_.setpoints_rejected;
    return false;
  }
  if (!accept_setpoint(now_ns)) return false;
  slots_[motor].setpoint = c;
  slots_[motor].is_raw = false;
  return true;
}

bool Bridge::accept_setpoint(int64_t now_ns) {
  if (state_ != State::kActive) {
    ++counters_.setpoints_ignored;
    return false;
  }
  last_setpoint_ns_ = now_ns;
  ++counters_.setpoints_accepted;
  if (stale_) {
    // Fresh input again: leave damping, ramp the gains up from zero as after enabling.
    stale_ = false;
    ramp_start_ns_ = now_ns;
    push_event(now_ns, EventKind::kSetpointResumed);
  }
  return true;
}

bool Bridge::set_setpoint_raw(int motor, const mit::CommandRaw& c, int64_t now_ns) {
  if (motor < 0 || motor >= profile_.motor_count) {
    ++counters_.setpoints_rejected;
    return false;
  }
  if (!accept_setpoint(now_ns)) return false;
  slots_[motor].raw = c;
  slots_[motor].is_raw = true;
  return true;
}

bool Bridge::set_setpoints_raw(std::span<const mit::CommandRaw> c, int64_t now_ns) {
  if (static_cast<int>(c.size()) != profile_.motor_count) {
    ++counters_.setpoints_rejected;
    return false;
  }
  bool ok = true;
  for (int i = 0; i < profile_.motor_count; ++i) ok = set_setpoint_raw(i, c[i], now_ns) && ok;
  return ok;
}

bool Bridge::set_setpoints(std::span<const JointCommand> c, int64_t now_ns) {
  if (static_cast<int>(c.size()) != profile_.motor_count) {
    ++counters_.setpoints_rejected;
    return false;
  }
  // All or nothing: one bad joint rejects the whole line so joints never mix two setpoints.
  for (const JointCommand& j : c) {
    if (!(std::isfinite(j.q) && std::isfinite(j.qd) && std::isfinite(j.kp) && std::isfinite(j.kd) &&
          std::isfinite(j.tau))) {
      ++counters_.setpoints_rejected;
      return false;
    }
  }
  bool ok = true;
  for (int i = 0; i < profile_.motor_count; ++i) ok = set_setpoint(i, c[i], now_ns) && ok;
  return ok;
}

float Bridge::ramp(int64_t now_ns) const {
  if (state_ != State::kActive) return 1.0f;
  const int64_t dt = now_ns - ramp_start_ns_;
  if (dt <= 0) return 0.0f;
  if (dt >= profile_.timing.gain_ramp_ns) return 1.0f;
  return static_cast<float>(static_cast<double>(dt) /
                            static_cast<double>(profile_.timing.gain_ramp_ns));
}

void Bridge::begin_disable(State target, int64_t now_ns) {
  if (state_ == State::kDisabling) {
    if (severity(target) > severity(disable_target_)) disable_target_ = target;
    return;
  }
  if (state_ == State::kEstop) return;
  if (target == State::kFault && (state_ == State::kInactive || state_ == State::kFault)) {
    // Nothing is enabled: no damping phase needed (stop_bus() logged the fault).
    state_ = State::kFault;
    return;
  }
  state_ = State::kDisabling;
  disable_target_ = target;
  disable_start_ns_ = now_ns;
  exit_frames_sent_ = 0;
  push_event(now_ns, EventKind::kDisableStarted);
}

void Bridge::stop_bus(int b, EventKind why, int64_t now_ns, int motor) {
  if (buses_[b].mode == BusMode::kStopped) return;
  buses_[b].mode = BusMode::kStopped;
  push_event(now_ns, why, motor, motor >= 0 ? -1 : b);
  if (state_ == State::kUnconfigured || state_ == State::kEstop) return;
  if (state_ != State::kDisabling) push_event(now_ns, EventKind::kFault, -1, b);
  begin_disable(State::kFault, now_ns);
}

void Bridge::handle_bus_event(int b, uint32_t ev, int64_t now_ns) {
  BusStatus& bs = buses_[b];
  ++bs.bus_events;
  if (ev & can::kEventRestarted) {
    bs.bus_off = false;
    push_event(now_ns, EventKind::kRestarted, -1, b);
  }
  if (ev & can::kEventErrorActive) bs.error_passive = false;
  if (ev & can::kEventErrorWarning) push_event(now_ns, EventKind::kErrorWarning, -1, b);
  if (ev & can::kEventErrorPassive) {
    if (!bs.error_passive) push_event(now_ns, EventKind::kErrorPassive, -1, b);
    bs.error_passive = true;
  }
  if (ev & can::kEventBusOff) {
    bs.bus_off = true;
    stop_bus(b, EventKind::kBusOff, now_ns);
  }
}

void Bridge::handle_frame(int b, const can::CanFrame& f, int64_t now_ns) {
  BusStatus& bs = buses_[b];
  if (profile_.body.present && b == profile_.body.bus) {
    const body_state::FrameResult r = body_rx_.handle(f, f.mono_ns > 0 ? f.mono_ns : now_ns);
    if (r == body_state::FrameResult::kFault) {
      body_trip(EventKind::kBodyFault, static_cast<int32_t>(body_rx_.last_fault()), now_ns);
    }
    if (r != body_state::FrameResult::kNotOurs) return;
  }
  const bool on_host_id = !f.extended() && f.raw_id() == profile_.host_id;
  if (!on_host_id) {
    ++bs.unknown_ids;  // another node's traffic (or a command from a second host)
    return;
  }
  if (f.fd || f.rtr() || f.len < 6 || f.len > 8) {
    ++bs.malformed;
    return;
  }
  mit::ReplyRaw raw;
  mit::unpack_reply(f.data, f.len, &raw);
  const int i = raw.motor_id < 128 ? by_id_[b][raw.motor_id] : -1;
  if (i < 0) {
    ++bs.unknown_ids;
    return;
  }
  MotorStatus& ms = motors_[i];
  const profile::MotorProfile& mp = profile_.motors[i];
  ++ms.replies;
  ms.raw = raw;
  ms.reply_mono_ns = f.mono_ns > 0 ? f.mono_ns : now_ns;
  if (state_ == State::kEnabling && phase_ == EnablePhase::kAwaitReplies &&
      ms.reply_mono_ns >= enter_sent_ns_) {
    ms.replied_since_enter = true;
  }
  // A position at either end of the 16-bit field is saturated or wrapped: not a position.
  const bool saturated = raw.p == 0 || raw.p == 0xFFFF;
  if (saturated) {
    ++ms.saturated;
    ms.position_valid = false;
  } else {
    const mit::Ranges& r = mp.ranges;
    ms.joint = to_joint(mp, mit::uint_to_float(raw.p, -r.p_max, r.p_max, mit::kPositionBits),
                        mit::uint_to_float(raw.v, -r.v_max, r.v_max, mit::kVelocityBits),
                        mit::uint_to_float(raw.t, -r.t_max, r.t_max, mit::kTorqueBits));
    ms.position_valid = true;
    check_encoder(i, raw, ms.reply_mono_ns, now_ns);
  }
  if (raw.error_code != 0) {
    ++ms.error_replies;
    if (state_ == State::kActive && bs.mode == BusMode::kNormal) {
      bs.mode = BusMode::kDamping;
      push_event(now_ns, EventKind::kMotorError, i, -1, raw.error_code);
    }
  }
}

void Bridge::encoder_fault(int i, EventKind why, int32_t detail, int64_t now_ns) {
  ++motors_[i].encoder_faults;
  ++counters_.encoder_faults;
  buses_[profile_.motors[i].bus].mode = BusMode::kDamping;
  push_event(now_ns, why, i, -1, detail);
  push_event(now_ns, EventKind::kFault, -1, profile_.motors[i].bus);
  begin_disable(State::kFault, now_ns);
}

void Bridge::check_encoder(int i, const mit::ReplyRaw& raw, int64_t t_ns, int64_t now_ns) {
  const EncoderVerdict v =
      check_encoder_reply(profile_.encoder, profile_.motors[i].ranges, profile_.timing.period_ns,
                          last_sent_[i], raw, t_ns, state_ == State::kActive, &encoder_[i]);
  if (v.inconsistent) ++motors_[i].implausible_replies;
  if (v.fault == EncoderFault::kImplausible) {
    encoder_fault(i, EventKind::kEncoderImplausible, v.detail, now_ns);
  } else if (v.fault == EncoderFault::kStuck) {
    encoder_fault(i, EventKind::kEncoderStuck, v.detail, now_ns);
  }
}

void Bridge::finish_enable_check(int64_t now_ns) {
  for (int i = 0; i < profile_.motor_count; ++i) {
    if (!motors_[i].replied_since_enter) return;
  }
  // A policy that observes the body state cannot start without it: wait (run_watchdogs fails
  // the enable after enable_reply_timeout).
  if (body_required_ && body_rx_.health(now_ns) != body_state::Fault::kNone) return;
  // Every motor answered after enter-motor-mode: check each reply before commanding anything.
  for (int i = 0; i < profile_.motor_count; ++i) {
    const MotorStatus& ms = motors_[i];
    const profile::MotorProfile& mp = profile_.motors[i];
    if (ms.raw.error_code != 0) {
      push_event(now_ns, EventKind::kEnableFailedMotorError, i, -1, ms.raw.error_code);
      begin_disable(State::kInactive, now_ns);
      return;
    }
    // A joint resting at its hard stop may read slightly past the limit: accept it within the
    // profile's tolerance (the held pose below is clamped inside the limits at write()).
    const float tol = profile_.enable_tolerance_rad;
    if (!ms.position_valid || ms.joint.q < mp.position_min_rad - tol ||
        ms.joint.q > mp.position_max_rad + tol) {
      push_event(now_ns, EventKind::kEnableFailedOutOfLimits, i, -1,
                 static_cast<int32_t>(ms.joint.q * 1000.0f));
      begin_disable(State::kInactive, now_ns);
      return;
    }
  }
  // Hold the measured pose with the default gains; the ramp starts them at zero.
  for (int i = 0; i < profile_.motor_count; ++i) {
    const profile::MotorProfile& mp = profile_.motors[i];
    slots_[i].setpoint = {motors_[i].joint.q, 0.0f, mp.default_kp, mp.default_kd, 0.0f};
  }
  state_ = State::kActive;
  active_since_ns_ = ramp_start_ns_ = last_setpoint_ns_ = now_ns;
  stale_ = false;
  push_event(now_ns, EventKind::kEnabled);
}

void Bridge::run_watchdogs(int64_t now_ns) {
  const profile::Timing& t = profile_.timing;
  if (state_ == State::kEnabling && phase_ == EnablePhase::kAwaitReplies &&
      now_ns - enter_sent_ns_ > t.enable_reply_timeout_ns) {
    bool all_replied = true;
    for (int i = 0; i < profile_.motor_count; ++i) {
      if (!motors_[i].replied_since_enter) {
        push_event(now_ns, EventKind::kEnableFailedNoReply, i);
        all_replied = false;
        break;
      }
    }
    if (all_replied && body_required_) {
      push_event(now_ns, EventKind::kEnableFailedNoBodyState, -1, profile_.body.bus,
                 static_cast<int32_t>(body_rx_.health(now_ns)));
    }
    begin_disable(State::kInactive, now_ns);
    return;
  }
  if (state_ != State::kActive) return;
  // Upstream staleness: damping first, exit after setpoint_exit more.
  switch (setpoint_watchdog(now_ns, last_setpoint_ns_, stale_, stale_since_ns_, t)) {
    case SetpointAge::kGoesStale:
      stale_ = true;
      stale_since_ns_ = now_ns;
      ++counters_.stale_trips;
      push_event(now_ns, EventKind::kSetpointStale);
      break;
    case SetpointAge::kExit:
      begin_disable(State::kInactive, now_ns);
      return;
    case SetpointAge::kFresh:
    case SetpointAge::kStillStale:
      break;
  }
  // Body state: missing or stale (faults trip at the frame, in handle_frame()).
  if (body_required_ && !body_damping_) {
    const body_state::Fault h = body_rx_.health(now_ns);
    if (h == body_state::Fault::kStale || h == body_state::Fault::kMissing) {
      const int64_t age = body_rx_.has_sample() ? now_ns - body_rx_.latest_ns() : -1;
      body_trip(EventKind::kBodyStale, static_cast<int32_t>(age / 1000), now_ns);
    } else if (h != body_state::Fault::kNone) {
      body_trip(EventKind::kBodyFault, static_cast<int32_t>(h), now_ns);
    }
  }
  // Feedback staleness per motor, from receive timestamps.
  for (int i = 0; i < profile_.motor_count && state_ == State::kActive; ++i) {
    const int b = profile_.motors[i].bus;
    BusStatus& bs = buses_[b];
    if (bs.mode == BusMode::kStopped) continue;
    const int64_t ref = std::max(motors_[i].reply_mono_ns, active_since_ns_);
    const int64_t age = now_ns - ref;
    const FeedbackAge fa = feedback_watchdog(age, t);
    if (fa == FeedbackAge::kLost) {
      stop_bus(b, EventKind::kBusLost, now_ns, i);
    } else if (fa == FeedbackAge::kTimedOut && bs.mode == BusMode::kNormal) {
      bs.mode = BusMode::kDamping;
      ++motors_[i].reply_timeouts;
      push_event(now_ns, EventKind::kReplyTimeout, i, -1, static_cast<int32_t>(age / 1000));
    }
  }
}

Status Bridge::read(int64_t now_ns) {
  if (state_ == State::kUnconfigured) return Status::kError;
  for (int b = 0; b < profile_.bus_count; ++b) {
    can::CanTransport* tr = transports_[b];
    for (int k = 0; k < kMaxFramesPerRead; ++k) {
      can::CanFrame f;
      can::ErrorFrameInfo info;
      const can::ReceiveResult r = tr->receive(&f, &info, 0);
      if (r == can::ReceiveResult::kEmpty) break;
      if (r == can::ReceiveResult::kError) {
        push_event(now_ns, EventKind::kSendFault, -1, b);
        break;
      }
      if (sink_ != nullptr) sink_->on_frame(b, f, false);
      if (r == can::ReceiveResult::kBusEvent) {
        handle_bus_event(b, info.events, now_ns);
      } else {
        handle_frame(b, f, now_ns);
      }
    }
  }
  if (state_ == State::kEnabling && phase_ == EnablePhase::kAwaitReplies) {
    finish_enable_check(now_ns);
  }
  run_watchdogs(now_ns);
  if (state_ == State::kFault) return Status::kError;
  if (state_ == State::kDisabling || state_ == State::kEstop) return Status::kDeactivate;
  return Status::kOk;
}

bool Bridge::send(int b, const can::CanFrame& f) {
  const can::SendResult r = transports_[b]->send(f);
  if (r == can::SendResult::kSent) {
    if (sink_ != nullptr) sink_->on_frame(b, f, true);
    return true;
  }
  if (r == can::SendResult::kDropped) {
    ++buses_[b].dropped;
  } else {
    ++buses_[b].send_errors;
  }
  dropped_this_cycle_[b] = true;
  return false;
}

bool Bridge::send_command(int i, const mit::Command& c) {
  if (!mit::is_finite(c)) {
    ++counters_.setpoints_rejected;
    return false;
  }
  // quantize saturates at the protocol range: a second limit behind the limiter.
  return send_raw(i, mit::quantize(profile_.motors[i].ranges, c));
}

bool Bridge::send_raw(int i, const mit::CommandRaw& c) {
  const profile::MotorProfile& mp = profile_.motors[i];
  can::CanFrame f;
  f.id = mp.can_id;
  f.len = mit::kCommandLen;
  mit::pack_command(c, f.data);
  last_sent_[i] = c;
  return send(mp.bus, f);
}

bool Bridge::send_special(int i, const uint8_t (&payload)[8]) {
  const profile::MotorProfile& mp = profile_.motors[i];
  can::CanFrame f;
  f.id = mp.can_id;
  f.len = mit::kCommandLen;
  std::memcpy(f.data, payload, 8);
  return send(mp.bus, f);
}

JointCommand Bridge::damping(int i) const {
  const profile::MotorProfile& mp = profile_.motors[i];
  // kp = 0 makes q irrelevant; keep it at the measured value so logs read sensibly.
  const float q = std::clamp(motors_[i].joint.q, mp.position_min_rad, mp.position_max_rad);
  return {q, 0.0f, 0.0f, mp.damping_kd, 0.0f};
}

Status Bridge::write(int64_t now_ns) {
  if (state_ == State::kUnconfigured) return Status::kError;
  ++counters_.cycles;
  dropped_this_cycle_.fill(false);
  const int n = profile_.motor_count;
  const auto bus_ok = [&](int i) {
    return buses_[profile_.motors[i].bus].mode != BusMode::kStopped;
  };
  switch (state_) {
    case State::kUnconfigured:
    case State::kFault:
    case State::kEstop:
      break;
    case State::kInactive:
      for (int i = 0; i < n; ++i) {
        if (!bus_ok(i)) continue;
        if (slots_[i].pending_zero) {
          slots_[i].pending_zero = false;
          if (send_special(i, mit::kSetZeroFrame)) push_event(now_ns, EventKind::kZeroSent, i);
        } else if (now_ns >= zero_quiet_until_ns_) {
          send_command(i, kZeroGain);
        }
      }
      break;
    case State::kEnabling:
      // Zero-gain first: the firmware applies its last stored command on enter (the "kick").
      for (int i = 0; i < n; ++i) {
        if (!bus_ok(i)) continue;
        if (phase_ == EnablePhase::kEnter) {
          send_special(i, mit::kEnterMotorModeFrame);
        } else {
          send_command(i, kZeroGain);
        }
      }
      if (phase_ == EnablePhase::kZeroGain) {
        phase_ = EnablePhase::kEnter;
      } else if (phase_ == EnablePhase::kEnter) {
        phase_ = EnablePhase::kAwaitReplies;
        enter_sent_ns_ = now_ns;
      }
      break;
    case State::kActive: {
      const float s = ramp(now_ns);
      for (int i = 0; i < n; ++i) {
        if (!bus_ok(i)) continue;
        const profile::MotorProfile& mp = profile_.motors[i];
        JointCommand c;
        if (stale_ || body_damping_ || buses_[mp.bus].mode == BusMode::kDamping) {
          c = damping(i);
        } else if (slots_[i].is_raw) {
          mit::CommandRaw rc = slots_[i].raw;
          if (enforce_raw(raw_limits_[i], &rc) != 0) {
            ++motors_[i].clamps;
            ++counters_.clamps;
          }
          // Integer ramp: code * elapsed / ramp (truncating, like the float path's quantiser).
          const int64_t dt = now_ns - ramp_start_ns_;
          const int64_t ramp_ns = profile_.timing.gain_ramp_ns;
          if (ramp_ns > 0 && dt < ramp_ns) {
            const int64_t num = dt < 0 ? 0 : dt;
            rc.kp = static_cast<uint16_t>(int64_t{rc.kp} * num / ramp_ns);
            rc.kd = static_cast<uint16_t>(int64_t{rc.kd} * num / ramp_ns);
            // feed-forward torque too (a torque-mode policy has kp = kd = 0): from the zero
            // code, truncating toward it
            const int64_t t0 =
                mit::float_to_uint(0.0f, -mp.ranges.t_max, mp.ranges.t_max, mit::kTorqueBits);
            rc.t = static_cast<uint16_t>(t0 + (int64_t{rc.t} - t0) * num / ramp_ns);
          }
          send_raw(i, rc);
          continue;
        } else {
          c = slots_[i].setpoint;
          if (enforce(joint_limits(mp), &c).clamped()) {
            ++motors_[i].clamps;
            ++counters_.clamps;
          }
          c.kp *= s;
          c.kd *= s;
          c.tau *= s;
        }
        send_command(i, to_motor(mp, c));
      }
      break;
    }
    case State::kDisabling: {
      const bool damp = now_ns - disable_start_ns_ < profile_.timing.damp_before_exit_ns;
      for (int i = 0; i < n; ++i) {
        if (!bus_ok(i)) continue;
        if (damp) {
          send_command(i, to_motor(profile_.motors[i], damping(i)));
        } else {
          send_special(i, mit::kExitMotorModeFrame);
        }
      }
      if (!damp && ++exit_frames_sent_ >= kExitFrames) {
        state_ = disable_target_;
        push_event(now_ns, EventKind::kDisabled);
      }
      break;
    }
  }
  // Persistent drops: a bus that cannot take one frame per motor per cycle is not controlled.
  for (int b = 0; b < profile_.bus_count; ++b) {
    BusStatus& bs = buses_[b];
    if (!dropped_this_cycle_[b]) {
      bs.drop_cycles = 0;
    } else if (++bs.drop_cycles >= profile_.timing.enobufs_fault_cycles) {
      stop_bus(b, EventKind::kDropFault, now_ns);
    }
  }
  if (state_ == State::kFault) return Status::kError;
  if (state_ == State::kDisabling || state_ == State::kEstop) return Status::kDeactivate;
  return Status::kOk;
}

}  // namespace dodont::bridge
