// The bus-vs-trainer return comparison (see return_gap.h).
#include "return_gap.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <span>

#include "bridge/safety/limiter.h"
#include "can/inproc_bus.h"
#include "can/socketcan.h"
#include "dodont/file_io.h"
#include "dodont/metadata.h"
#include "dodont/model_writer.h"
#include "dodont/runtime.h"
#include "envs/env.h"
#include "envs/observation.h"
#include "envs/reset_distribution.h"
#include "envs/rewards.h"
#include "envs/rng.h"
#include "envs/robot_model.h"
#include "export/export.h"
#include "export/float_graph.h"
#include "profile/profile.h"
#include "protocol/mit/codec.h"
#include "runner/live.h"
#include "runner/runner.h"
#include "simbus.h"

namespace dodont::simbus {
namespace {

using format::DType;
using format::OpType;

constexpr int kHidden = 32;
// qd is about ten times q in magnitude (rad/s vs rad): its weight columns are scaled down so both
// halves of the observation move the random policy.
constexpr double kVelocityColumnScale = 0.1;

struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// A model file's bytes in 8-byte aligned storage, loaded.
struct LoadedModel {
  FileStorage storage;
  Model model{};
  bool load(const std::vector<uint8_t>& bytes, const char* what, std::string* error) {
    storage.assign(bytes.size() / 8 + 1, 0);
    std::memcpy(storage.data(), bytes.data(), bytes.size());
    return load_storage(bytes.size(), what, error);
  }
  // storage already holds the file's `size` bytes
  bool load_storage(size_t size, const char* what, std::string* error) {
    Error err{};
    if (model_load(reinterpret_cast<const uint8_t*>(storage.data()), size, &model, &err) !=
        Status::kOk) {
      *error = std::string(what) + ": " + err.message;
      return false;
    }
    return true;
  }
};

// The float checkpoint: graph "policy" (obs, z) -> concat -> fc tanh -> fc tanh -> fc tanh, with
// the runner metadata the deployable needs (period, the named skill).
bool policy_checkpoint(int n_obs, int n_z, int n_act, const ReturnGapOptions& o, int64_t period_ns,
                       const std::vector<float>& gears, std::vector<uint8_t>* out,
                       std::string* error) {
  envs::Rng rng(o.policy_seed);
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  w.set_string("dodont.producer", "tools/simbus/return_gap");
  w.set_u32(runner_keys::kPeriodNs.name, static_cast<uint32_t>(period_ns));
  w.set_array_string(runner_keys::kSkillNames.name, {"probe"});
  w.set_array_f32(runner_keys::kSkills.name, std::vector<float>(o.skill.begin(), o.skill.end()));
  if (o.torque) {
    // The trainer's native actuation: t = gear * a (the lead's convention for the cheetah).
    w.set_string(runner_keys::kActionMode.name, "torque");
    w.set_array_f32(runner_keys::kActionOffsetNm.name, std::vector<float>(gears.size(), 0.0f));
    w.set_array_f32(runner_keys::kActionScaleNm.name, gears);
  }
  const uint32_t g = w.add_graph("policy", true);
  const auto u = [](int v) { return static_cast<uint32_t>(v); };
  const uint32_t obs = w.add_value(g, DType::kF32, {1, 1, u(n_obs)});
  const uint32_t z = w.add_value(g, DType::kF32, {1, 1, u(n_z)});
  uint32_t x = w.add_value(g, DType::kF32, {1, 1, u(n_obs + n_z)});
  w.add_op(g, OpSpec{OpType::kConcat, {obs, z}, x});
  const int sizes[] = {n_obs + n_z, kHidden, kHidden, n_act};
  for (int l = 1; l < 4; ++l) {
    const int k = sizes[l - 1], n = sizes[l];
    std::vector<float> wt(static_cast<size_t>(n) * static_cast<size_t>(k)),
        b(static_cast<size_t>(n));
    const double sd = o.policy_gain / std::sqrt(static_cast<double>(k));
    for (int r = 0; r < n; ++r) {
      for (int c = 0; c < k; ++c) {
        const bool velocity = l == 1 && c >= n_obs / 2 && c < n_obs;
        wt[static_cast<size_t>(r * k + c)] =
            static_cast<float>(sd * rng.normal() * (velocity ? kVelocityColumnScale : 1.0));
      }
      b[static_cast<size_t>(r)] = static_cast<float>(0.2 * rng.normal());
    }
    const uint32_t y = w.add_value(g, DType::kF32, {1, 1, u(n)});
    OpSpec fc{OpType::kFullyConnected, {x}, y};
    const std::string name = "policy/fc" + std::to_string(l - 1);
    fc.tensors[format::kSlotWeights] =
        w.add_tensor(name + ".weight", DType::kF32, {u(n), u(k)}, wt.data());
    fc.tensors[format::kSlotBias] = w.add_tensor(name + ".bias", DType::kF32, {u(n)}, b.data());
    w.add_op(g, fc);
    x = w.add_value(g, DType::kF32, {1, 1, u(n)});
    w.add_op(g, OpSpec{OpType::kTanh, {y}, x});
  }
  w.set_graph_io(g, {obs, z}, {x});
  return w.finish(out, error);
}

// One motor's joint as the env side drives it.
struct EnvJoint {
  int qpos = -1, dof = -1, actuator = -1;
  double q_off = 0, q_scale = 0;  // q_des = q_off + q_scale * a
  double kp = 0, kd = 0, t_max = 0;
  double torque_limit = 0;  // torque mode: the bridge's clamp of t_ff
  double gear = 1, ctrl_lo = -1, ctrl_hi = 1;
};

bool bind_env_joints(const mjModel* m, const profile::RobotProfile& p, std::vector<EnvJoint>* out,
                     std::string* error) {
  out->clear();
  for (int i = 0; i < p.motor_count; ++i) {
    const profile::MotorProfile& mp = p.motors[i];
    const int j = mj_name2id(m, mjOBJ_JOINT, mp.joint);
    int act = -1;
    for (int a = 0; a < m->nu; ++a) {
      if (m->actuator_trntype[a] == mjTRN_JOINT && m->actuator_trnid[2 * a] == j) act = a;
    }
    if (j < 0 || act < 0) {
      *error = std::string("trainer model: no torque actuator on joint '") + mp.joint + "'";
      return false;
    }
    const bridge::JointLimits lim = bridge::joint_limits(mp);
    EnvJoint e;
    e.qpos = m->jnt_qposadr[j];
    e.dof = m->jnt_dofadr[j];
    e.actuator = act;
    e.q_off = 0.5 * (double{lim.q_min} + lim.q_max);  // the runner's default action map
    e.q_scale = 0.5 * (double{lim.q_max} - lim.q_min);
    e.kp = mp.default_kp;
    e.kd = mp.default_kd;
    e.t_max = mp.ranges.t_max;  // the firmware's clamp
    e.torque_limit = mp.torque_limit_nm;
    e.gear = m->actuator_gear[6 * act];
    e.ctrl_lo = m->actuator_ctrlrange[2 * act];
    e.ctrl_hi = m->actuator_ctrlrange[2 * act + 1];
    out->push_back(e);
  }
  return true;
}

// The trainer's reset for a seed, at the env's own timestep; with start_x given (not NaN) the
// torso moved along x to it (the cheetah's rootx; the trainer's reset leaves it where the
// settling steps put it).
struct EnvEpisode {
  double ret = 0;
  int rewards = 0;
  double max_abs_action = 0;
  double distance = 0;
  double max_actuator_torque = 0;  // servo: the largest |hinge torque| the actuators applied
};

// What both sides of one comparison run: the reward, the action mode and the policy's inputs.
struct EpisodeSpec {
  envs::Task task = envs::Task::kCheetahRun;
  // The runner's action mode both sides run: position (the PD law below), torque (t = gear * a)
  // or servo (the quadruped: the trainer's own actuators with ctrl from a as the env maps it;
  // the bus side computes them on the host).
  runner::ActionMode action = runner::ActionMode::kPosition;
  // true: the trainer's observation (write_observation) then z as the policy's one input (a
  // trained checkpoint); false: (q then qd of the profile's motors, z) as two inputs.
  bool trainer_obs = false;
  bool clamp_torque = true;  // torque mode: clamp gear * a to the profile's torque_limit_nm
  std::vector<double> z;
  double start_x = NAN;  // torso x at the start (m); NaN: the trainer's reset
  // {qpos address, lo, hi} per motor joint: the trainer's reset noise puts a joint whose rest
  // pose is at its limit (fthigh: 0 against +0.4 deg) past it for half the seeds, where the
  // bridge refuses to enable, as a robot would; both sides start from the reset projected into
  // the profile's limits.
  std::vector<std::array<double, 3>> start_limits;
};

// The trainer's reset of `seed`, as EpisodeSpec says.
DataPtr trainer_reset(const envs::RobotModel& rm, uint64_t seed, const EpisodeSpec& es) {
  DataPtr d(mj_makeData(rm.mj()));
  envs::Rng rng(seed);
  envs::sample_initial_state(rm, d.get(), rng);
  if (!std::isnan(es.start_x)) d->qpos[0] = es.start_x;
  for (const auto& [adr, lo, hi] : es.start_limits) {
    double& q = d->qpos[static_cast<size_t>(adr)];
    q = std::clamp(q, lo, hi);
  }
  return d;
}

// One episode in the trainer's model `m` (the env's, or a copy with another timestep) from the
// reset of `seed`: float policy once per env step, PD law (or torque) per physics step through
// ctrl, legacy stepping, the task reward after every control step. `joints` are in action order.
// Appends the policy inputs to *rows. obs_delay > 0: from the second step on, the policy sees the
// state that many physics steps before the step boundary (the bus's reply-to-command delay), the
// first step the reset state.
EnvEpisode env_episode(const envs::RobotModel& rm, const mjModel* m, exporter::FloatGraph& policy,
                       const std::vector<EnvJoint>& joints, const EpisodeSpec& es, uint64_t seed,
                       int steps, exporter::InputRows* rows, int obs_delay = 0) {
  const envs::RobotSpec& spec = rm.spec();
  const DataPtr reset = trainer_reset(rm, seed, es);
  DataPtr d(mj_makeData(m));
  mju_copy(d->qpos, reset->qpos, m->nq);
  mju_copy(d->qvel, reset->qvel, m->nv);
  mj_forward(m, d.get());
  const double control_s = spec.physics_timestep * spec.control_substeps;
  const int substeps = std::max(1, static_cast<int>(std::lround(control_s / m->opt.timestep)));
  const size_t n = joints.size();
  const uint32_t out_v = policy.graph().outputs[0] - policy.graph().first_value;
  std::vector<std::vector<double>> in(es.trainer_obs ? 1 : 2);
  std::vector<double> obs;
  std::vector<float> trainer_obs(static_cast<size_t>(spec.obs_dim));
  std::vector<double> q_des(n), a_step(n);
  EnvEpisode ep;
  const double x0 = d->qpos[0];
  const int per_step = spec.action_repeat * substeps;
  const auto observe = [&] {
    obs.clear();
    if (es.trainer_obs) {
      envs::write_observation(rm, d.get(), trainer_obs);
      obs.assign(trainer_obs.begin(), trainer_obs.end());
      return;
    }
    for (const EnvJoint& j : joints) obs.push_back(d->qpos[j.qpos]);
    for (const EnvJoint& j : joints) obs.push_back(d->qvel[j.dof]);
  };
  observe();
  for (int t = 0; t < steps; ++t) {
    in[0] = obs;
    if (es.trainer_obs) {
      in[0].insert(in[0].end(), es.z.begin(), es.z.end());
    } else {
      in[1] = es.z;
    }
    if (rows != nullptr) rows->push_back(in);
    policy.run(in);
    const std::vector<double>& a = policy.value(out_v);
    for (size_t i = 0; i < n; ++i) {
      const double ai = std::clamp(a[i], -1.0, 1.0);
      ep.max_abs_action = std::max(ep.max_abs_action, std::fabs(ai));
      q_des[i] = joints[i].q_off + joints[i].q_scale * ai;
      a_step[i] = ai;
    }
    const bool servo = es.action == runner::ActionMode::kServo;
    if (servo) {
      for (int i = 0; i < m->nu; ++i) {
        const double ai = a[static_cast<size_t>(i)];
        ep.max_abs_action = std::max(ep.max_abs_action, std::min(std::fabs(ai), 1.0));
        d->ctrl[i] = envs::ctrl_from_action(ai, m->actuator_ctrlrange[2 * i],
                                            m->actuator_ctrlrange[2 * i + 1]);
      }
    }
    for (int r = 0; r < spec.action_repeat; ++r) {
      for (int k = 0; k < substeps; ++k) {
        for (size_t i = 0; i < n && !servo; ++i) {
          const EnvJoint& j = joints[i];
          const double limit = es.clamp_torque ? j.torque_limit : INFINITY;
          const double tau =
              es.action == runner::ActionMode::kTorque
                  ? std::clamp(j.gear * a_step[i], -limit, limit)
                  : std::clamp(j.kp * (q_des[i] - d->qpos[j.qpos]) - j.kd * d->qvel[j.dof],
                               -j.t_max, j.t_max);
          d->ctrl[j.actuator] = std::clamp(tau / j.gear, j.ctrl_lo, j.ctrl_hi);
        }
        mj_step2(m, d.get());
        mj_step1(m, d.get());
        if (servo) {
          for (int j = 0; j < m->nv; ++j)
            ep.max_actuator_torque =
                std::max(ep.max_actuator_torque, std::fabs(d->qfrc_actuator[j]));
        }
        if (r * substeps + k + 1 == per_step - std::min(obs_delay, per_step - 1)) observe();
      }
      ep.ret += envs::task_reward(es.task, rm, d.get());
      ++ep.rewards;
    }
  }
  ep.distance = d->qpos[0] - x0;
  return ep;
}

// A SocketCAN endpoint of the lockstep comparison (vcan): received frames carry the episode's bus
// time instead of the kernel's timestamps, so the bridge's and the firmware's watchdogs run on
// the same clock as over the in-process bus, and a receive waits for every frame the other side's
// socket on this bus has sent so far. The frames of a cycle are then all there when the cycle is
// serviced, whatever the (emulated) kernel's delivery latency: the episode is as deterministic as
// the in-process one.
class LockstepSocket final : public can::CanTransport {
 public:
  static constexpr int64_t kDeliveryWaitNs = 5000000000;  // a frame owed this long is lost

  LockstepSocket(std::unique_ptr<can::SocketCan> socket, const int64_t* bus_time)
      : socket_(std::move(socket)), bus_time_(bus_time) {}
  void set_peer(const can::CanTransport* peer) { peer_ = peer; }

  can::SendResult send(const can::CanFrame& frame) override { return socket_->send(frame); }
  can::ReceiveResult receive(can::CanFrame* out, can::ErrorFrameInfo* info,
                             int64_t timeout_ns) override {
    const bool owed = peer_ != nullptr && taken_ < peer_->counters().sent;
    const can::ReceiveResult r = socket_->receive(out, info, owed ? kDeliveryWaitNs : timeout_ns);
    if (r == can::ReceiveResult::kFrame || r == can::ReceiveResult::kBusEvent) {
      ++taken_;
      out->mono_ns = *bus_time_;
      out->wall_ns = *bus_time_ + can::InprocBus::kWallEpochNs;
    } else if (owed && r == can::ReceiveResult::kEmpty) {
      ++lost_;
    }
    return r;
  }
  const char* name() const override { return socket_->name(); }
  const char* last_error() const override { return socket_->last_error(); }
  const can::TransportCounters& counters() const override { return socket_->counters(); }

  uint64_t lost() const { return lost_ + socket_->kernel_drops(); }

 private:
  std::unique_ptr<can::SocketCan> socket_;
  const int64_t* bus_time_;
  const can::CanTransport* peer_ = nullptr;
  uint64_t taken_ = 0, lost_ = 0;
};

// dodont-run's clock for the bus episode: each sleep lets the simbus answer the last tick's frames
// (lockstep: one profile period of physics), then advances bus time to the deadline. The physics
// is held until the runner's first command has been stored, so the runner's first observation is
// the trainer's reset state; from then on the task reward is taken after every control step.
// Within a tick now_ns() also advances by the wall time since the wake, so the loop's step and
// compute statistics are the runner's real CPU time (bus time itself moves only at a sleep).
class GapHost final : public runner::LiveHost {
 public:
  GapHost(SimBus* sim, std::function<void(int64_t)> set_bus_time, const runner::Runner* run,
          const envs::RobotModel* rm, envs::Task task, int steps_per_control, int rewards_wanted,
          int64_t now)
      : sim_(sim),
        set_bus_time_(std::move(set_bus_time)),
        run_(run),
        rm_(rm),
        task_(task),
        steps_per_control_(steps_per_control),
        wanted_(rewards_wanted),
        now_(now),
        scratch_(mj_makeData(sim->model())) {}

  int64_t now_ns() override {
    if (!in_tick_) return now_;
    return now_ + std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::steady_clock::now() - woke_)
                      .count();
  }
  int64_t sleep_until(int64_t deadline) override {
    sim_->service(now_);
    if (camera_ && error_.empty()) camera_(sim_->data(), now_, &error_);
    watch_damping();
    if (sim_->physics_held()) {
      // The runner's first command went out on the last tick and the simbus has just stored it:
      // from here on it acts, starting from the state the runner observed.
      if (run_->counters().steps > 0) {
        sim_->hold_physics(false);
        start_steps_ = sim_->counters().physics_steps;
        x0_ = sim_->data()->qpos[0];
      }
    } else {
      collect_rewards();
    }
    now_ = deadline;
    set_bus_time_(deadline);
    in_tick_ = true;
    woke_ = std::chrono::steady_clock::now();
    return deadline;
  }
  bool estop_requested() override { return rewards_ >= wanted_ || !error_.empty(); }
  // Log stamps of sent frames on the in-process bus's wall clock (bus time from its epoch), as
  // its received frames carry: one continuous log a replay can run.
  int64_t wall_ns() override { return now_ + can::InprocBus::kWallEpochNs; }

  // From bus time t on, notes the first cycle in which every motor holds a damping command
  // (kp 0, kd > 0: the bridge's safe state; torque actions have kd 0, position actions kp > 0)
  // or is limp.
  void watch_damping_from(int64_t t) { watch_from_ = t; }
  int64_t damped_at() const { return damped_at_; }

  double ret() const { return ret_; }
  int rewards() const { return rewards_; }
  double distance() const { return x_end_ - x0_; }
  double x_start() const { return x0_; }
  double x_end() const { return x_end_; }
  double x_min() const { return x_min_; }
  int64_t trip_step() const { return trip_step_; }  // runner step of the first fallback, or -1
  double x_at_trip() const { return x_at_trip_; }
  const std::string& error() const { return error_; }
  uint64_t mode_mismatches() const { return mode_mismatches_; }
  void set_torque(bool torque) { torque_ = torque; }
  void set_camera(std::function<bool(const mjData*, int64_t, std::string*)> c) {
    camera_ = std::move(c);
  }

 private:
  void watch_damping() {
    if (damped_at_ >= 0 || now_ < watch_from_) return;
    for (int i = 0; i < sim_->profile().motor_count; ++i) {
      const mit::Command& c = sim_->firmware(i).command();
      // Damping, or limp: a motor the host cannot reach zeroes its command (watchdog).
      const bool limp = c.kp == 0.0f && c.kd == 0.0f && c.t == 0.0f && c.v == 0.0f;
      if (!(c.kp == 0.0f && c.kd > 0.0f) && !limp) return;
    }
    damped_at_ = now_;
  }

  void collect_rewards() {
    const uint64_t steps = sim_->counters().physics_steps - start_steps_;
    while (rewards_ < wanted_ && steps >= static_cast<uint64_t>(rewards_ + 1) *
                                              static_cast<uint64_t>(steps_per_control_)) {
      if (steps !=
          static_cast<uint64_t>(rewards_ + 1) * static_cast<uint64_t>(steps_per_control_)) {
        error_ = "bus episode: physics advanced past a control-step boundary in one cycle";
        return;
      }
      // Velocity-stage sensors for the current state, without touching the simulated robot.
      mj_copyData(scratch_.get(), sim_->model(), sim_->data());
      mj_forward(sim_->model(), scratch_.get());
      ret_ += envs::task_reward(task_, *rm_, scratch_.get());
      // The commands acting now are the policy's, in the mode asked for (torque: no gains),
      // until the safety monitor first falls back (damping then is the intended command).
      for (int i = 0; i < sim_->profile().motor_count && run_->counters().fallback_steps == 0;
           ++i) {
        const mit::Command& c = sim_->firmware(i).command();
        if (torque_ != (c.kp == 0.0f && c.kd == 0.0f)) ++mode_mismatches_;
      }
      ++rewards_;
      x_end_ = scratch_->qpos[0];
      x_min_ = std::min(x_min_, x_end_);
      if (trip_step_ < 0 && run_->mode() == runner::MonitorMode::kFallback) {
        trip_step_ = static_cast<int64_t>(run_->counters().steps);
        x_at_trip_ = x_end_;
      }
    }
  }

  SimBus* sim_;
  std::function<void(int64_t)> set_bus_time_;
  const runner::Runner* run_;
  const envs::RobotModel* rm_;
  envs::Task task_;
  int steps_per_control_;
  int wanted_;
  int64_t now_;
  bool in_tick_ = false;
  int64_t watch_from_ = INT64_MAX, damped_at_ = -1;
  double x_min_ = INFINITY, x_at_trip_ = 0;
  int64_t trip_step_ = -1;
  std::chrono::steady_clock::time_point woke_;
  DataPtr scratch_;
  uint64_t start_steps_ = 0;
  double ret_ = 0, x0_ = 0, x_end_ = 0;
  int rewards_ = 0;
  bool torque_ = false;
  uint64_t mode_mismatches_ = 0;
  std::function<bool(const mjData*, int64_t, std::string*)> camera_;
  std::string error_;
};

// Everything both comparisons share: the profile, the trainer's robot and its model at the
// simbus's physics step, the episode length and the control-step arithmetic.
struct Setup {
  profile::RobotProfile prof;
  std::shared_ptr<const envs::RobotModel> rm;
  ModelPtr fine;  // the trainer's model at the simbus's physics step
  int steps = 0, steps_per_control = 0, steps_per_period = 0;
  int64_t period_ns = 0;  // one env step
};

void start_inside_limits(const Setup& s, EpisodeSpec* es) {
  for (const profile::MotorProfile& mp : s.prof.motors) {
    const int j = mj_name2id(s.rm->mj(), mjOBJ_JOINT, mp.joint);
    if (j < 0) continue;
    es->start_limits.push_back({static_cast<double>(s.rm->mj()->jnt_qposadr[j]),
                                mp.position_min_rad, mp.position_max_rad});
  }
}

bool setup(const ReturnGapOptions& o, Setup* s, std::string* error,
           envs::Robot robot = envs::Robot::kCheetah) {
  if (!profile::load_profile(o.profile_path, &s->prof, error)) return false;
  s->prof.timing.gain_ramp_ns = o.gain_ramp_ns;
  if (!o.can_interfaces.empty() && static_cast<int>(o.can_interfaces.size()) != s->prof.bus_count) {
    *error = std::to_string(o.can_interfaces.size()) + " CAN interface(s) given but profile '" +
             s->prof.name + "' has " + std::to_string(s->prof.bus_count) + " bus(es)";
    return false;
  }
  try {
    s->rm = envs::load_robot(robot);
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  const envs::RobotSpec& spec = s->rm->spec();
  s->steps = o.episode_steps > 0 ? o.episode_steps : spec.episode_steps;
  const double control_s = spec.physics_timestep * spec.control_substeps;
  s->period_ns = std::llround(control_s * spec.action_repeat * 1e9);
  s->steps_per_control = static_cast<int>(std::lround(control_s / o.physics_dt_s));
  if (s->steps_per_control < 1 ||
      std::fabs(s->steps_per_control * o.physics_dt_s - control_s) > 1e-12 ||
      s->prof.timing.period_ns % std::llround(o.physics_dt_s * 1e9) != 0) {
    *error = "physics step must divide the control step (" +
             std::to_string(std::lround(control_s * 1e3)) + " ms) and the profile period";
    return false;
  }
  s->steps_per_period =
      static_cast<int>(s->prof.timing.period_ns / std::llround(o.physics_dt_s * 1e9));
  s->fine.reset(mj_copyModel(nullptr, s->rm->mj()));
  s->fine->opt.timestep = o.physics_dt_s;
  return true;
}

// The env-side returns of one policy: at the simbus's physics step (the reference), observing one
// profile period late, and at the env's own step.
bool env_returns(const Setup& s, exporter::FloatGraph& policy, const std::vector<EnvJoint>& joints,
                 const EpisodeSpec& es, const ReturnGapOptions& o, ReturnGapResult* result,
                 std::string* error) {
  const EnvEpisode env =
      env_episode(*s.rm, s.fine.get(), policy, joints, es, o.reset_seed, s.steps, nullptr);
  std::vector<EnvJoint> native_joints;
  const bool servo = es.action == runner::ActionMode::kServo;
  if (!servo && !bind_env_joints(s.rm->mj(), s.prof, &native_joints, error)) return false;
  std::vector<EnvJoint> native_ordered(joints.size());
  for (size_t k = 0; k < joints.size(); ++k) {
    for (size_t i = 0; i < native_joints.size(); ++i) {
      if (native_joints[i].qpos == joints[k].qpos) native_ordered[k] = native_joints[i];
    }
  }
  const EnvEpisode delayed = env_episode(*s.rm, s.fine.get(), policy, joints, es, o.reset_seed,
                                         s.steps, nullptr, s.steps_per_period);
  const EnvEpisode native =
      env_episode(*s.rm, s.rm->mj(), policy, native_ordered, es, o.reset_seed, s.steps, nullptr);
  result->env_return = env.ret;
  result->env_native_return = native.ret;
  result->env_delayed_return = delayed.ret;
  result->max_abs_action = env.max_abs_action;
  result->max_servo_torque = env.max_actuator_torque;
  result->robot = s.rm->spec().name;
  result->servo = servo;
  result->native_dt_ms = s.rm->spec().physics_timestep * 1e3;
  result->servo_t_max = INFINITY;
  for (int i = 0; i < s.prof.motor_count; ++i)
    result->servo_t_max = std::min<double>(result->servo_t_max, s.prof.motors[i].ranges.t_max);
  result->distance_env = env.distance;
  result->episode_steps = s.steps;
  result->rewards = env.rewards;
  if (es.action == runner::ActionMode::kTorque) {
    EpisodeSpec unclamped = es;
    unclamped.clamp_torque = false;
    result->env_unclamped_return =
        env_episode(*s.rm, s.fine.get(), policy, joints, unclamped, o.reset_seed, s.steps, nullptr)
            .ret;
  }
  return true;
}

// The bus side: the simbus in lockstep on in-process buses (or SocketCAN), started from the
// trainer's reset state, and dodont-run's live loop with `dep` configured by `ro`.
bool bus_episode(const Setup& s, const Model& dep, const runner::RunnerOptions& ro,
                 const EpisodeSpec& es, const ReturnGapOptions& o, ReturnGapResult* result,
                 std::string* error) {
  const profile::RobotProfile& prof = s.prof;
  const int n = prof.motor_count;
  int64_t now = 1000000000;  // bus time starts at 1 s (0 reads as "no timestamp")
  std::vector<std::unique_ptr<can::InprocBus>> buses;
  std::vector<std::unique_ptr<LockstepSocket>> sockets;  // host side of bus b, then simbus side
  std::vector<can::CanTransport*> host, motors;
  if (o.can_interfaces.empty()) {
    for (int b = 0; b < prof.bus_count; ++b) {
      buses.push_back(std::make_unique<can::InprocBus>("inproc" + std::to_string(b)));
      host.push_back(buses.back()->add_port("host", 1024));
      motors.push_back(buses.back()->add_port("simbus", 1024));
    }
  } else {
    for (int side = 0; side < 2; ++side) {
      std::vector<std::unique_ptr<can::SocketCan>> opened;
      std::vector<can::CanTransport*> unused;
      can::SocketCanOptions so;
      so.error_mask = side == 0 ? so.error_mask : 0;  // the motors ignore bus errors
      so.receive_buffer = 1 << 20;  // a cycle's frames wait here while the other side runs
      if (!can::open_buses(o.can_interfaces, so, &opened, &unused, error)) return false;
      for (auto& sock : opened) {
        sockets.push_back(std::make_unique<LockstepSocket>(std::move(sock), &now));
        (side == 0 ? host : motors).push_back(sockets.back().get());
      }
    }
    const size_t nb = o.can_interfaces.size();
    for (size_t b = 0; b < nb; ++b) {
      sockets[b]->set_peer(sockets[nb + b].get());
      sockets[nb + b]->set_peer(sockets[b].get());
    }
  }
  SimOptions so;
  so.lockstep = true;
  so.physics_dt_s = o.physics_dt_s;
  so.body_ideal = o.body_ideal;
  std::vector<Fault> faults;
  int64_t first_fault_ns = INT64_MAX;
  for (const std::string& line : o.faults) {
    Fault f;
    bool is_fault = false;
    if (!parse_fault_line(line, prof, &f, &is_fault, error)) return false;
    if (!is_fault) continue;
    first_fault_ns = std::min(first_fault_ns, f.start_ns);
    faults.push_back(f);
  }
  SimBus sim;
  if (!sim.configure(s.rm->spec().name, prof, motors, so, faults, error)) return false;
  const DataPtr reset = trainer_reset(*s.rm, o.reset_seed, es);
  if (!sim.set_state(std::span<const double>(reset->qpos, static_cast<size_t>(s.rm->mj()->nq)),
                     std::span<const double>(reset->qvel, static_cast<size_t>(s.rm->mj()->nv)),
                     error)) {
    return false;
  }
  sim.hold_physics(true);
  for (auto& b : buses) b->set_time_ns(now);
  sim.start(now);

  runner::Runner run;
  if (!run.configure(dep, prof, ro, error)) return false;
  if (run.action_mode() != es.action) {
    *error = "the runner's action mode is not the env side's";
    return false;
  }
  const auto set_bus_time = [&](int64_t t) {
    now = t;
    for (auto& b : buses) b->set_time_ns(t);
  };
  GapHost gh(&sim, set_bus_time, &run, s.rm.get(), es.task, s.steps_per_control, result->rewards,
             now);
  gh.set_torque(es.action != runner::ActionMode::kPosition);  // servo commands are torques
  gh.set_camera(o.camera_offer);
  const int64_t start_ns = now;
  if (!faults.empty()) gh.watch_damping_from(start_ns + first_fault_ns);
  runner::LiveOptions lo;
  // The event lines go to o.diag, or are kept for the result (faults) or dropped.
  char* events = nullptr;
  size_t events_len = 0;
  FILE* sink = o.diag != nullptr ? nullptr : open_memstream(&events, &events_len);
  lo.diag = o.diag != nullptr ? o.diag : sink;
  lo.camera = o.camera;
  lo.frame_log = o.frame_log;
  if (o.bus_log != nullptr) {
    lo.log = o.bus_log;
    for (int b = 0; b < prof.bus_count; ++b) lo.ifaces.push_back("inproc" + std::to_string(b));
  }
  runner::LoopStats stats;
  runner::LiveResult res;
  const int rc = runner::run_live(run, prof, host, gh, lo, &stats, &res, error);
  result->camera_frames = res.camera_frames;
  result->stale_frame_steps = run.stale_frame_steps();
  if (sink != nullptr) std::fclose(sink);
  if (events != nullptr) {
    result->events.assign(events, events_len);
    std::free(events);
  }
  if (rc < 0) return false;
  result->live_rc = rc;
  result->final_state = bridge::state_name(res.final_state);
  result->body_trips = res.bridge.body_trips;
  if (gh.damped_at() >= 0) result->damped_after_ns = gh.damped_at() - (start_ns + first_fault_ns);
  for (const auto& sock : sockets) {
    if (sock->lost() > 0) {
      *error = std::string("bus episode: ") + std::to_string(sock->lost()) + " frame(s) sent on " +
               sock->name() + " never arrived (or the kernel dropped them)";
      return false;
    }
  }
  for (const can::CanTransport* t : host) result->frames += t->counters().received;
  for (const can::CanTransport* t : motors) result->frames += t->counters().received;
  if (!gh.error().empty()) {
    *error = gh.error();
    return false;
  }
  result->bus_return = gh.ret();
  result->distance_bus = gh.distance();
  result->x_start_bus = gh.x_start();
  result->x_end_bus = gh.x_end();
  result->x_min_bus = gh.x_min();
  result->trip_step = gh.trip_step();
  result->x_at_trip = gh.x_at_trip();
  result->runner_steps = res.steps;
  result->violations = sim.violations();
  result->fallback_steps = run.counters().fallback_steps;
  if (!faults.empty()) return true;  // the episode may end early or damp: the caller judges
  if (rc != 0 || res.final_state != bridge::State::kEstop || gh.rewards() != result->rewards) {
    *error = "bus episode ended early: live loop rc " + std::to_string(rc) + ", " +
             std::to_string(gh.rewards()) + " of " + std::to_string(result->rewards) +
             " control steps (run with diagnostics to see the bridge events)";
    return false;
  }
  if (gh.mode_mismatches() > 0) {
    *error = std::string("bus episode: ") + std::to_string(gh.mode_mismatches()) +
             " motor commands were not " +
             (es.action != runner::ActionMode::kPosition
                  ? "torque commands (kp = kd = 0): the runner does not honour its action mode"
                  : "position commands (kp > 0)");
    return false;
  }
  result->step_live_mean_ns = stats.step.mean_ns();
  result->step_live_max_ns = stats.step.max_ns();
  // Back to back: the same runner on the last feedback it stepped on, nothing else in between.
  std::array<mit::ReplyRaw, profile::kMaxMotors> fb{};
  for (int i = 0; i < n; ++i) {
    const profile::MotorProfile& mp = prof.motors[i];
    const auto p = static_cast<float>(mp.direction * (sim.joint_q(i) - mp.offset_rad));
    const auto v = static_cast<float>(mp.direction * sim.joint_qd(i));
    mit::ReplyRaw& r = fb[static_cast<size_t>(i)];
    r.motor_id = static_cast<uint8_t>(mp.can_id);
    r.p = static_cast<uint16_t>(
        mit::float_to_uint(p, -mp.ranges.p_max, mp.ranges.p_max, mit::kPositionBits));
    r.v = static_cast<uint16_t>(
        mit::float_to_uint(v, -mp.ranges.v_max, mp.ranges.v_max, mit::kVelocityBits));
    r.t = static_cast<uint16_t>(1u << (mit::kTorqueBits - 1));
    r.len = 8;
  }
  std::array<int16_t, body_state::kMaxFields> body{};
  for (int k = 0; k < prof.body.field_count(); ++k) {
    body[static_cast<size_t>(k)] = body_state::to_raw(
        sim.body().true_value(k), prof.body.fields[static_cast<size_t>(k)].range);
  }
  std::array<mit::CommandRaw, profile::kMaxMotors> cmd{};
  // A pixel scorer scores a new (mid-grey) frame at every step, as the camera gives one.
  std::vector<uint8_t> grey(run.needs_frames() ? static_cast<size_t>(run.frame_width()) *
                                                     static_cast<size_t>(run.frame_height()) * 3
                                               : 0,
                            128);
  runner::FrameInput frame{grey.data(), 0};
  // Best of 5 batches: a batch the scheduler preempted (the machine is shared) does not count.
  constexpr int kBackToBack = 2000;
  const uint64_t damped = run.counters().body_missing;
  int64_t best = INT64_MAX;
  for (int batch = 0; batch < 5; ++batch) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < kBackToBack; ++k) {
      run.step(fb.data(), prof.body.present ? body.data() : nullptr,
               run.needs_frames() ? &frame : nullptr, cmd.data());
    }
    best = std::min<int64_t>(best, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                       std::chrono::steady_clock::now() - t0)
                                       .count());
  }
  result->step_b2b_mean_ns = best / kBackToBack;
  result->step_live_p50_us = stats.step.quantile_us(500);
  result->has_safety = run.has_safety();
  if (run.counters().body_missing != damped) {
    *error = "back-to-back steps: the runner found no body state (it damped instead of stepping)";
    return false;
  }
  return true;
}

// A model file read into aligned storage and loaded; errors read "WHAT PATH: reason".
bool load_file(const std::string& path, const char* what, LoadedModel* out, std::string* error) {
  size_t size = 0;
  if (!read_file_aligned(path, &out->storage, &size, error)) {
    *error = std::string(what) + " " + *error;
    return false;
  }
  return out->load_storage(size, (std::string(what) + " " + path).c_str(), error);
}

// Widens each body_state field to the range its element of every graph input can represent
// (what the runner asks of it), so the deployable can be run with the profile's node otherwise
// as it is. Appends one description per widened field.
bool widen_body_ranges(const Model& dep, profile::RobotProfile* prof,
                       std::vector<std::string>* widened, std::string* error) {
  std::vector<std::string> layout;
  if (!metadata::read_strings(dep, runner_keys::kObservation.name, &layout, error)) {
    if (error->empty()) *error = std::string("model has no ") + runner_keys::kObservation.name;
    return false;
  }
  for (const char* graph : {"policy", "safety"}) {
    if (model_find_graph(dep, graph) == format::kNone) continue;
    const std::string key = std::string(graph) + ".input0";
    std::vector<double> scale, zp;
    if (!metadata::read_numbers(dep, key + ".scale", &scale, error) ||
        !metadata::read_numbers(dep, key + ".zero_point", &zp, error) ||
        zp.size() != scale.size()) {
      if (error->empty()) *error = "model has no " + key + ".scale / .zero_point";
      return false;
    }
    // The observation fills the input from element 0 (a safety scorer's s, then s').
    for (size_t e = 0; e < scale.size(); ++e) {
      const int f = prof->body.find_field(layout[e % layout.size()]);
      if (f < 0) continue;
      profile::BodyField& bf = prof->body.fields[static_cast<size_t>(f)];
      const double need = std::max(std::fabs((INT16_MIN - zp[e]) * scale[e]),
                                   std::fabs((INT16_MAX - zp[e]) * scale[e]));
      if (bf.range >= need) continue;
      const auto wide = static_cast<float>(std::ceil(need * 1000.0) / 1000.0);
      char line[160];
      std::snprintf(line, sizeof line, "%s +-%g -> +-%g %s", bf.name, double{bf.range},
                    double{wide}, bf.unit);
      widened->push_back(line);
      bf.range = wide;
    }
  }
  return true;
}

}  // namespace

bool compare_returns(const ReturnGapOptions& o, ReturnGapResult* result, std::string* error) {
  *result = {};
  if (!o.model_path.empty() || !o.checkpoint_path.empty()) {
    return compare_trained(o, result, error);
  }
  Setup s;
  if (!setup(o, &s, error)) return false;
  const profile::RobotProfile& prof = s.prof;
  std::vector<EnvJoint> joints;
  if (!bind_env_joints(s.fine.get(), prof, &joints, error)) return false;

  // Float policy; calibration rows from env episodes on other reset seeds.
  const int n = prof.motor_count;
  std::vector<uint8_t> ckpt;
  std::vector<float> gears;
  for (const EnvJoint& j : joints) gears.push_back(static_cast<float>(j.gear));
  if (!policy_checkpoint(2 * n, static_cast<int>(o.skill.size()), n, o, s.period_ns, gears, &ckpt,
                         error)) {
    *error = "policy checkpoint: " + *error;
    return false;
  }
  LoadedModel float_model;
  if (!float_model.load(ckpt, "policy checkpoint", error)) return false;
  exporter::FloatGraph policy;
  if (!policy.init(float_model.model, model_find_graph(float_model.model, "policy"), error)) {
    return false;
  }
  EpisodeSpec es;
  es.action = o.torque ? runner::ActionMode::kTorque : runner::ActionMode::kPosition;
  es.z = o.skill;
  start_inside_limits(s, &es);
  exporter::CalibrationSet calib;
  exporter::InputRows& rows = calib.graphs["policy"];
  for (int k = 0; k < o.calibration_episodes; ++k) {
    env_episode(*s.rm, s.fine.get(), policy, joints, es, o.reset_seed + 1000 + k, s.steps, &rows);
  }
  if (!env_returns(s, policy, joints, es, o, result, error)) return false;

  // Deployable: the exporter's 16x8 quantisation.
  exporter::ExportOptions eo;
  std::vector<uint8_t> deployable;
  exporter::Report report;
  if (!exporter::export_model({{"return-gap policy", ckpt}}, calib, eo, &deployable, &report,
                              error)) {
    *error = "export: " + *error;
    return false;
  }
  for (const exporter::GraphReport& g : report.graphs) {
    if (g.graph == "policy") result->export_action_error = g.action_max_error;
  }
  LoadedModel dep;
  if (!dep.load(deployable, "deployable", error)) return false;
  runner::RunnerOptions ro;
  ro.skill_name = "probe";
  result->skill = o.skill;
  return bus_episode(s, dep.model, ro, es, o, result, error);
}

bool compare_trained(const ReturnGapOptions& o, ReturnGapResult* result, std::string* error) {
  *result = {};
  if (o.model_path.empty() || o.checkpoint_path.empty()) {
    *error =
        "a trained skill needs both --model (the deployable) and --checkpoint (the float "
        "checkpoint it was exported from)";
    return false;
  }
  LoadedModel ckpt, dep;
  if (!load_file(o.checkpoint_path, "checkpoint", &ckpt, error) ||
      !load_file(o.model_path, "model", &dep, error)) {
    return false;
  }
  const uint32_t pg = model_find_graph(ckpt.model, "policy");
  if (pg == format::kNone || (model_graph(ckpt.model, pg).flags & 1u) == 0) {
    *error = "checkpoint " + o.checkpoint_path + ": no float 'policy' graph";
    return false;
  }
  std::vector<std::string> env_name;
  std::string e2;
  const std::optional<envs::Robot> robot =
      metadata::read_strings(ckpt.model, "dodont.train.env", &env_name, &e2) && env_name.size() == 1
          ? envs::robot_from_name(env_name[0])
          : std::nullopt;
  if (!robot || *robot == envs::Robot::kPointMass) {
    *error = "checkpoint " + o.checkpoint_path + ": not trained on the cheetah or the quadruped";
    return false;
  }
  Setup s;
  if (!setup(o, &s, error, *robot)) return false;
  if (s.prof.name != env_name[0]) {
    *error = "profile '" + s.prof.name + "' is not the " + env_name[0] + "'s, which checkpoint " +
             o.checkpoint_path + " was trained on";
    return false;
  }
  const std::optional<envs::Task> task = envs::task_from_name(*robot, o.task);
  if (!task) {
    *error =
        "--task '" + o.task + "': the " + env_name[0] + "'s tasks are " +
        (*robot == envs::Robot::kCheetah ? "run, run_backward and flip" : "walk, run and upright");
    return false;
  }
  // The deployable must come from this checkpoint: the training provenance the exporter keeps
  // and the runner's layout agree.
  for (const char* key :
       {"dodont.train.env", "dodont.train.variant", "dodont.train.seed", "dodont.train.epoch",
        "dodont.train.skill_dim", runner_keys::kObservation.name, runner_keys::kAction.name,
        runner_keys::kActionMode.name, runner_keys::kPeriodNs.name}) {
    const uint32_t ia = model_find_meta(ckpt.model, key), ib = model_find_meta(dep.model, key);
    bool same = ia == format::kNone && ib == format::kNone;
    if (ia != format::kNone && ib != format::kNone) {
      const MetaView va = model_meta(ckpt.model, ia), vb = model_meta(dep.model, ib);
      same = va.type == vb.type && va.raw_bytes == vb.raw_bytes &&
             std::memcmp(va.raw, vb.raw, va.raw_bytes) == 0;
    }
    if (!same) {
      *error = "model " + o.model_path + " was not exported from checkpoint " + o.checkpoint_path +
               ": " + key + " differs";
      return false;
    }
  }
  std::vector<std::string> mode;
  if (!metadata::read_strings(ckpt.model, runner_keys::kActionMode.name, &mode, &e2) ||
      mode.size() != 1 || (mode[0] != "torque" && mode[0] != "servo")) {
    *error = "checkpoint " + o.checkpoint_path + std::string(": ") + runner_keys::kActionMode.name +
             " is neither 'torque' (the cheetah's motors) nor 'servo' (the "
             "quadruped's position servos)";
    return false;
  }
  const bool servo = mode[0] == "servo";

  // Torque mode: the env's joints in action order, with the checkpoint's torque map (t = scale *
  // a). Servo mode: the env's own actuators (the runner's servos are checked against them).
  std::vector<EnvJoint> joints;
  std::vector<std::string> action;
  if (!servo) {
    std::vector<double> scale, offset;
    if (!metadata::read_strings(ckpt.model, runner_keys::kAction.name, &action, &e2) ||
        !metadata::read_numbers(ckpt.model, runner_keys::kActionScaleNm.name, &scale, &e2) ||
        scale.size() != action.size()) {
      *error = "checkpoint " + o.checkpoint_path + ": " + runner_keys::kAction.name + " / " +
               runner_keys::kActionScaleNm.name + " missing";
      return false;
    }
    metadata::read_numbers(ckpt.model, runner_keys::kActionOffsetNm.name, &offset, &e2);
    std::vector<EnvJoint> by_motor;
    if (!bind_env_joints(s.fine.get(), s.prof, &by_motor, error)) return false;
    for (size_t k = 0; k < action.size(); ++k) {
      const int i = s.prof.find_joint(action[k]);
      if (i < 0) {
        *error = std::string(runner_keys::kAction.name) + "[" + std::to_string(k) + "] '" +
                 action[k] + "' is not a motor of profile '" + s.prof.name + "'";
        return false;
      }
      EnvJoint j = by_motor[static_cast<size_t>(i)];
      if (std::fabs(scale[k] - j.gear) > 1e-3 * j.gear || (k < offset.size() && offset[k] != 0.0)) {
        *error = std::string(runner_keys::kActionScaleNm.name) + " / offset_nm of '" + action[k] +
                 "' is not the trainer's gear * a (the env side applies ctrl = a)";
        return false;
      }
      joints.push_back(j);
    }
  }

  // The skill: a named one from the deployable, or a z of the policy's skill dimension.
  std::vector<double> z = o.skill;
  runner::RunnerOptions ro;
  ro.camera = o.camera != nullptr;
  if (!o.skill_name.empty()) {
    std::vector<std::string> names;
    std::vector<double> table;
    metadata::read_strings(dep.model, runner_keys::kSkillNames.name, &names, &e2);
    metadata::read_numbers(dep.model, runner_keys::kSkills.name, &table, &e2);
    const auto it = std::find(names.begin(), names.end(), o.skill_name);
    if (it == names.end() || names.empty() || table.size() % names.size() != 0) {
      std::string list;
      for (const std::string& nm : names) list += (list.empty() ? "" : ", ") + nm;
      *error = "--skill " + o.skill_name +
               ": the model names no such skill (has: " + (list.empty() ? "none" : list) + ")";
      return false;
    }
    const size_t d = table.size() / names.size();
    const auto r = static_cast<size_t>(it - names.begin());
    z.assign(table.begin() + static_cast<std::ptrdiff_t>(r * d),
             table.begin() + static_cast<std::ptrdiff_t>((r + 1) * d));
    ro.skill_name = o.skill_name;
  } else {
    ro.skill = z;
  }
  exporter::FloatGraph policy;
  if (!policy.init(ckpt.model, pg, error)) return false;
  const GraphView g = model_graph(ckpt.model, pg);
  const uint64_t in_n = model_value(ckpt.model, g.inputs[0]).elements;
  if (g.input_count != 1 || in_n != static_cast<uint64_t>(s.rm->spec().obs_dim) + z.size()) {
    *error = "skill has " + std::to_string(z.size()) + " values; the checkpoint's policy takes " +
             std::to_string(in_n) + " inputs for a " + std::to_string(s.rm->spec().obs_dim) +
             "-element observation";
    return false;
  }
  if (o.widen_body_ranges && !widen_body_ranges(dep.model, &s.prof, &result->widened, error)) {
    return false;
  }
  EpisodeSpec es;
  es.task = *task;
  es.action = servo ? runner::ActionMode::kServo : runner::ActionMode::kTorque;
  es.trainer_obs = true;
  es.z = z;
  es.start_x = o.start_x;
  start_inside_limits(s, &es);
  if (!env_returns(s, policy, joints, es, o, result, error)) return false;
  result->skill = z;
  if (o.env_only) return true;
  return bus_episode(s, dep.model, ro, es, o, result, error);
}

}  // namespace dodont::simbus
