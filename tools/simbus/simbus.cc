// The simulated motor bus: frame handling with faults and limit checks, the fault schedule, and
// physics stepping with the firmware's torques on the joints.
#include "simbus.h"

#include "command_check.h"

#include <linux/can/error.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

namespace dodont::simbus {
namespace {

constexpr int64_t kMaxLagNs = 50000000;  // real time: further behind than this, skip ahead

}  // namespace

SimBus::~SimBus() {
  if (data_ != nullptr) mj_deleteData(data_);
}

bool SimBus::configure(const std::string& robot_or_path, const profile::RobotProfile& profile,
                       std::span<can::CanTransport* const> buses, const SimOptions& options,
                       std::vector<Fault> faults, std::string* error) {
  const std::string problem = profile::validate_profile(profile);
  if (!problem.empty()) {
    *error = "profile " + profile.name + ": " + problem;
    return false;
  }
  if (static_cast<int>(buses.size()) != profile.bus_count) {
    *error = "profile '" + profile.name + "' has " + std::to_string(profile.bus_count) +
             " bus(es) but " + std::to_string(buses.size()) + " CAN interface(s) were given";
    return false;
  }
  if (options.reply_len < 6 || options.reply_len > 8) {
    *error = "reply length must be 6, 7 or 8";
    return false;
  }
  model_ = load_sim_model(robot_or_path, options.physics_dt_s, &model_path_, error);
  if (!model_) return false;
  if (!bind_profile(model_.get(), profile, &joints_, error)) {
    *error = model_path_ + ": " + *error;
    return false;
  }
  data_ = mj_makeData(model_.get());
  mj_forward(model_.get(), data_);
  profile::BodyStateNode node = profile.body;
  node.present = node.present && options.body_node;
  if (!body_.configure(model_.get(), node, options.body_ideal, options.seed, error)) {
    *error = model_path_ + ": " + *error;
    return false;
  }
  body_.reset(data_);
  profile_ = profile;
  options_ = options;
  for (size_t b = 0; b < buses.size(); ++b) transports_[b] = buses[b];
  for (auto& ids : by_id_) ids.fill(-1);
  for (int i = 0; i < profile_.motor_count; ++i) {
    const profile::MotorProfile& mp = profile_.motors[i];
    by_id_[mp.bus][mp.can_id] = static_cast<int8_t>(i);
    emulator::FirmwareConfig fc;
    fc.can_id = mp.can_id;
    fc.host_id = profile_.host_id;
    fc.ranges = mp.ranges;
    fc.reply_len = options.reply_len;
    fc.watchdog_ns = options.watchdog_ns;
    fc.zero_silence_ns = options.zero_silence_ns;
    firmware_[i] = emulator::MotorFirmware(fc);
  }
  faults_ = std::move(faults);
  fault_active_.assign(faults_.size(), 0);
  fault_log_.reserve(2 * faults_.size());
  delayed_.reserve(kDelayCapacity);
  rng_.seed(options.seed);
  const double cycles =
      static_cast<double>(profile_.timing.period_ns) * 1e-9 / options.physics_dt_s;
  substeps_per_cycle_ = std::max(1, static_cast<int>(std::lround(cycles)));
  return true;
}

void SimBus::start(int64_t now_ns) {
  t0_ns_ = physics_t0_ns_ = last_service_ns_ = now_ns;
  physics_steps_since_start_ = 0;
  body_.start(now_ns);
}

bool SimBus::active(int k, int motor) const {
  return fault_active_[static_cast<size_t>(k)] != 0 &&
         fault_targets(faults_[static_cast<size_t>(k)], profile_, motor);
}

void SimBus::update_faults(int64_t now_ns) {
  const int64_t t = now_ns - t0_ns_;
  for (size_t k = 0; k < faults_.size(); ++k) {
    const Fault& f = faults_[k];
    const bool should = t >= f.start_ns && t < f.end_ns;
    if (should == (fault_active_[k] != 0)) continue;
    fault_active_[k] = should ? 1 : 0;
    fault_log_.push_back({t, static_cast<int>(k), should});
    if (options_.log != nullptr) {
      std::fprintf(options_.log, "dodont-simbus: [%.3f s] fault %s: %s\n",
                   static_cast<double>(t) * 1e-9, should ? "start" : "end", f.text.c_str());
    }
    if (should && f.kind == FaultKind::kStuckEncoder) {
      for (int i = 0; i < profile_.motor_count; ++i) {
        if (!fault_targets(f, profile_, i)) continue;
        const JointBinding& j = joints_[i];
        const profile::MotorProfile& mp = profile_.motors[i];
        stuck_p_[i] = static_cast<float>(mp.direction) *
                      (static_cast<float>(data_->qpos[j.qpos_adr]) - mp.offset_rad);
      }
    }
    // Bus-level faults reach the host as error frames, as its CAN controller reports them.
    uint32_t cls = 0;
    uint8_t ctrl = 0;
    if (f.kind == FaultKind::kBusOff) {
      cls = should ? CAN_ERR_BUSOFF : CAN_ERR_RESTARTED;
    } else if (f.kind == FaultKind::kErrorPassive) {
      cls = CAN_ERR_CRTL;
      ctrl = should ? (CAN_ERR_CRTL_TX_PASSIVE | CAN_ERR_CRTL_RX_PASSIVE) : CAN_ERR_CRTL_ACTIVE;
    }
    if (cls == 0) continue;
    for (int b = 0; b < profile_.bus_count; ++b) {
      if (f.bus >= 0 && f.bus != b) continue;
      can::CanFrame e;
      e.id = can::kErrFlag | cls;
      e.len = 8;
      e.data[1] = ctrl;
      if (transports_[b]->send(e) != can::SendResult::kSent) ++counters_.send_failures;
    }
  }
}

void SimBus::encoder(int i, float* p, float* v) {
  const JointBinding& j = joints_[i];
  const profile::MotorProfile& mp = profile_.motors[i];
  const float d = static_cast<float>(mp.direction);
  *p = d * (static_cast<float>(data_->qpos[j.qpos_adr]) - mp.offset_rad);
  *v = d * static_cast<float>(data_->qvel[j.dof_adr]);
  for (size_t k = 0; k < faults_.size(); ++k) {
    if (!active(static_cast<int>(k), i)) continue;
    if (faults_[k].kind == FaultKind::kStuckEncoder) {
      *p = stuck_p_[i];
      *v = 0;
    } else if (faults_[k].kind == FaultKind::kNoisyEncoder) {
      std::normal_distribution<float> n(0.0f, static_cast<float>(faults_[k].value));
      *p += n(rng_);
    }
  }
}

void SimBus::send_reply(int b, int i, const can::CanFrame& f) {
  if (transports_[b]->send(f) == can::SendResult::kSent) {
    ++traffic_[i].replies_sent;
  } else {
    ++counters_.send_failures;
  }
}

void SimBus::handle_frame(int b, const can::CanFrame& f, int64_t now_ns) {
  ++counters_.received;
  if (f.error()) {
    ++counters_.error_frames;
    return;
  }
  if (f.extended() || f.rtr() || f.fd || f.raw_id() == profile_.host_id) {
    ++counters_.foreign;  // not MIT host traffic (or another motor's reply)
    return;
  }
  const uint32_t id = f.raw_id();
  const int i = id < 128 ? by_id_[b][id] : -1;
  if (i < 0) {
    ++counters_.unknown_ids;
    return;
  }
  MotorTraffic& tr = traffic_[i];
  ++tr.frames;
  // What the host put on the wire is checked before any fault can hide it.
  if (mit::classify_frame(f.data, f.len) == mit::FrameKind::kCommand) {
    ++tr.commands;
    char why[128];
    if (!command_within_limits(profile_.motors[i], f.data, why, sizeof why)) {
      if (tr.violations++ == 0) {
        std::snprintf(tr.first_violation, sizeof tr.first_violation, "%s", why);
        tr.first_violation_ns = now_ns - t0_ns_;
      }
    }
  }
  // Lockstep: a second frame for the same motor starts the next command cycle.
  if (options_.lockstep && !held_) {
    if (frames_since_step_[i] > 0) {
      for (int s = 0; s < substeps_per_cycle_; ++s) physics_step(now_ns);
      ++counters_.cycles;
      frames_since_step_.fill(0);
    }
    ++frames_since_step_[i];
  }
  // Faults on the way in: the host's controller is bus-off, the motor's link is dead, or the
  // frame is lost.
  int64_t delay_ns = 0;
  int reply_len = -1;
  uint8_t error_code = 0;  // motor-error: the firmware puts it in its reply
  for (size_t k = 0; k < faults_.size(); ++k) {
    if (!active(static_cast<int>(k), i)) continue;
    const Fault& ft = faults_[k];
    switch (ft.kind) {
      case FaultKind::kBusOff:
      case FaultKind::kSilent:
        ++tr.lost;
        return;
      case FaultKind::kDrop:
        if (std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < ft.value) {
          ++tr.lost;
          return;
        }
        break;
      case FaultKind::kDelay:
        delay_ns = std::max(delay_ns, static_cast<int64_t>(ft.value));
        break;
      case FaultKind::kReplyLength:
        reply_len = static_cast<int>(ft.value);
        break;
      case FaultKind::kMotorError:
        error_code = static_cast<uint8_t>(ft.value);
        break;
      default:
        break;
    }
  }
  float p = 0, v = 0;
  encoder(i, &p, &v);
  firmware_[i].set_error_code(error_code);
  can::CanFrame reply;
  if (!firmware_[i].receive(f.data, f.len, now_ns, p, v, &reply)) return;
  // Faults on the way out.
  if (reply_len >= 0) {
    for (int k = reply_len; k < 8; ++k) reply.data[k] = 0;
    reply.len = static_cast<uint8_t>(reply_len);
  }
  if (error_code != 0 || reply_len >= 0 || delay_ns > 0) ++tr.replies_faulted;
  if (delay_ns > 0) {
    if (static_cast<int>(delayed_.size()) >= kDelayCapacity) {
      ++counters_.delayed_dropped;
      return;
    }
    delayed_.push_back({now_ns + delay_ns, b, i, reply});
    return;
  }
  send_reply(b, i, reply);
}

void SimBus::physics_step(int64_t fw_now_ns) {
  const auto started = std::chrono::steady_clock::now();
  const mjModel* m = model_.get();
  for (int i = 0; i < profile_.motor_count; ++i) {
    float p = 0, v = 0;
    encoder(i, &p, &v);
    const float tau = firmware_[i].torque(p, v, fw_now_ns, m->opt.timestep);
    data_->qfrc_applied[joints_[i].dof_adr] =
        static_cast<double>(profile_.motors[i].direction) * static_cast<double>(tau);
  }
  mj_step(m, data_);
  body_.record(data_);
  ++counters_.physics_steps;
  const int64_t ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::steady_clock::now() - started)
                         .count();
  counters_.physics_ns += ns;
  counters_.physics_max_ns = std::max(counters_.physics_max_ns, ns);
}

void SimBus::service(int64_t now_ns) {
  last_service_ns_ = now_ns;
  update_faults(now_ns);
  for (int b = 0; b < profile_.bus_count; ++b) {
    for (int n = 0; n < kMaxFramesPerService; ++n) {
      can::CanFrame f;
      can::ErrorFrameInfo info;
      const can::ReceiveResult r = transports_[b]->receive(&f, &info, 0);
      if (r == can::ReceiveResult::kEmpty || r == can::ReceiveResult::kError) break;
      handle_frame(b, f, now_ns);
    }
  }
  // Delayed replies whose time has come, in arrival order (stable erase keeps the bound).
  size_t kept = 0;
  for (size_t k = 0; k < delayed_.size(); ++k) {
    if (delayed_[k].due_ns <= now_ns) {
      send_reply(delayed_[k].bus, delayed_[k].motor, delayed_[k].frame);
    } else {
      delayed_[kept++] = delayed_[k];
    }
  }
  delayed_.resize(kept);
  if (!options_.lockstep && !held_) {
    const int64_t dt_ns = static_cast<int64_t>(std::llround(model_->opt.timestep * 1e9));
    const int64_t target = (now_ns - physics_t0_ns_) / dt_ns;
    if (target - physics_steps_since_start_ > kMaxLagNs / dt_ns) {
      counters_.late_steps += static_cast<uint64_t>(target - physics_steps_since_start_ - 1);
      physics_steps_since_start_ = target - 1;
    }
    while (physics_steps_since_start_ < target) {
      ++physics_steps_since_start_;
      physics_step(physics_t0_ns_ + physics_steps_since_start_ * dt_ns);
    }
  }
  send_body_sample(now_ns);
}

void SimBus::send_body_sample(int64_t now_ns) {
  if (!body_.present()) return;
  BodyFaults bf;
  for (size_t k = 0; k < faults_.size(); ++k) {
    const Fault& f = faults_[k];
    if (fault_active_[k] == 0 || !f.body) continue;
    switch (f.kind) {
      case FaultKind::kSilent:
        bf.silent = true;
        break;
      case FaultKind::kDrop:
        bf.drop_p = std::max(bf.drop_p, f.value);
        break;
      case FaultKind::kStaleCounter:
        bf.stale_counter = true;
        break;
      case FaultKind::kBadCrc:
        bf.bad_crc = true;
        break;
      case FaultKind::kFrozen:
        bf.frozen = true;
        break;
      case FaultKind::kTorn:
        bf.torn = true;
        break;
      default:
        break;
    }
  }
  can::CanFrame frames[body_state::kMaxClassicFrames];
  const int n = body_.poll(now_ns, bf, frames);
  for (int k = 0; k < n; ++k) {
    if (transports_[body_.bus()]->send(frames[k]) != can::SendResult::kSent) {
      ++counters_.send_failures;
    }
  }
}

int64_t SimBus::next_deadline_ns() const {
  int64_t next = INT64_MAX;
  if (!options_.lockstep && !held_) {
    const int64_t dt_ns = static_cast<int64_t>(std::llround(model_->opt.timestep * 1e9));
    next = physics_t0_ns_ + (physics_steps_since_start_ + 1) * dt_ns;
  }
  for (const Delayed& d : delayed_) next = std::min(next, d.due_ns);
  next = std::min(next, body_.next_due_ns());
  for (size_t k = 0; k < faults_.size(); ++k) {
    const Fault& f = faults_[k];
    if (fault_active_[k] == 0 && f.end_ns > f.start_ns) {
      next = std::min(next, t0_ns_ + f.start_ns);
    } else if (fault_active_[k] != 0 && f.end_ns != kForever) {
      next = std::min(next, t0_ns_ + f.end_ns);
    }
  }
  return next;
}

bool SimBus::set_state(std::span<const double> qpos, std::span<const double> qvel,
                       std::string* error) {
  const mjModel* m = model_.get();
  if (static_cast<int>(qpos.size()) != m->nq || static_cast<int>(qvel.size()) != m->nv) {
    *error = "state has " + std::to_string(qpos.size()) + " positions and " +
             std::to_string(qvel.size()) + " velocities, the model " + std::to_string(m->nq) +
             " and " + std::to_string(m->nv);
    return false;
  }
  mj_resetData(m, data_);
  std::copy(qpos.begin(), qpos.end(), data_->qpos);
  std::copy(qvel.begin(), qvel.end(), data_->qvel);
  mj_forward(m, data_);
  body_.reset(data_);
  return true;
}

void SimBus::hold_physics(bool hold) {
  if (held_ && !hold) {
    // Real time restarts from the last service: the held interval is never caught up. Lockstep:
    // the frames of the last cycle count, so the next frame steps with the commands now stored.
    const int64_t dt_ns = static_cast<int64_t>(std::llround(model_->opt.timestep * 1e9));
    physics_t0_ns_ = last_service_ns_ - physics_steps_since_start_ * dt_ns;
    frames_since_step_.fill(1);
  }
  held_ = hold;
}

double SimBus::joint_q(int i) const {
  return data_->qpos[joints_[i].qpos_adr];
}
double SimBus::joint_qd(int i) const {
  return data_->qvel[joints_[i].dof_adr];
}
double SimBus::joint_tau(int i) const {
  return static_cast<double>(profile_.motors[i].direction) *
         static_cast<double>(firmware_[i].last_torque());
}

uint64_t SimBus::violations() const {
  uint64_t n = 0;
  for (int i = 0; i < profile_.motor_count; ++i) n += traffic_[i].violations;
  return n;
}

void SimBus::report(FILE* out) const {
  std::fprintf(out,
               "simbus: robot '%s' model %s, sim time %.3f s, %llu physics steps (%.3f ms)%s\n",
               profile_.name.c_str(), model_path_.c_str(), sim_time_s(),
               static_cast<unsigned long long>(counters_.physics_steps), model_->opt.timestep * 1e3,
               options_.lockstep ? ", lockstep" : "");
  std::fprintf(out, "%-20s %3s %3s %-5s %8s %8s %8s %6s %7s %5s %10s %9s\n", "joint", "bus", "id",
               "mode", "frames", "commands", "replies", "lost", "faulted", "wdog", "violations",
               "q_rad");
  for (int i = 0; i < profile_.motor_count; ++i) {
    const profile::MotorProfile& mp = profile_.motors[i];
    const MotorTraffic& t = traffic_[i];
    std::fprintf(
        out, "%-20s %3d %3d %-5s %8llu %8llu %8llu %6llu %7llu %5llu %10llu %9.4f\n", mp.joint,
        mp.bus, mp.can_id, firmware_[i].mode() == emulator::Mode::kMotor ? "motor" : "menu",
        static_cast<unsigned long long>(t.frames), static_cast<unsigned long long>(t.commands),
        static_cast<unsigned long long>(t.replies_sent), static_cast<unsigned long long>(t.lost),
        static_cast<unsigned long long>(t.replies_faulted),
        static_cast<unsigned long long>(firmware_[i].counters().watchdog_trips),
        static_cast<unsigned long long>(t.violations), joint_q(i));
  }
  for (int i = 0; i < profile_.motor_count; ++i) {
    if (traffic_[i].violations == 0) continue;
    std::fprintf(out, "violation: '%s' first at %.3f s: %s\n", profile_.motors[i].joint,
                 static_cast<double>(traffic_[i].first_violation_ns) * 1e-9,
                 traffic_[i].first_violation);
  }
  if (body_.present()) {
    const BodyNodeCounters& c = body_.counters();
    std::fprintf(out,
                 "body-state node on bus %d: %d fields, %d Hz, %llu samples, %llu frames sent, "
                 "%llu lost, %llu faulted\n",
                 body_.bus(), body_.node().field_count(), body_.node().rate_hz,
                 static_cast<unsigned long long>(c.samples),
                 static_cast<unsigned long long>(c.frames_sent),
                 static_cast<unsigned long long>(c.frames_lost),
                 static_cast<unsigned long long>(c.frames_faulted));
  }
  for (const FaultLogEntry& e : fault_log_) {
    std::fprintf(out, "fault %s at %.3f s: %s\n", e.started ? "start" : "end",
                 static_cast<double>(e.t_ns) * 1e-9,
                 faults_[static_cast<size_t>(e.fault)].text.c_str());
  }
  std::fprintf(out,
               "frames %llu (error %llu, foreign %llu, unknown ids %llu), send failures %llu, "
               "late physics steps %llu, violations %llu\n",
               static_cast<unsigned long long>(counters_.received),
               static_cast<unsigned long long>(counters_.error_frames),
               static_cast<unsigned long long>(counters_.foreign),
               static_cast<unsigned long long>(counters_.unknown_ids),
               static_cast<unsigned long long>(counters_.send_failures),
               static_cast<unsigned long long>(counters_.late_steps),
               static_cast<unsigned long long>(violations()));
  if (counters_.physics_steps > 0) {
    std::fprintf(out, "physics step %.1f us mean, %.1f us max (%.1f us of simulated time)\n",
                 1e-3 * static_cast<double>(counters_.physics_ns) /
                     static_cast<double>(counters_.physics_steps),
                 1e-3 * static_cast<double>(counters_.physics_max_ns), model_->opt.timestep * 1e6);
  }
}

}  // namespace dodont::simbus
