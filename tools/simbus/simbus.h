// The simulated motor bus: a robot's MuJoCo model behind one emulated MIT motor controller per
// profile motor, on one CAN transport per profile bus, with fault injection and a check of every
// received frame against the profile's limits.
//
// Time: service(now_ns) is the only clock input (CLOCK_MONOTONIC in dodont-simbus, the test's
// bus time in process). The firmware (watchdog, set-zero silence), the reply delays and the fault
// schedule run on it. Physics runs either in real time (mj_step until the simulated time reaches
// now) or in lockstep: one control period of physics per command cycle, where a cycle ends when
// a motor receives its second frame since the last step. Lockstep makes the trajectory depend
// only on the commands received, not on scheduling.
#pragma once

#include <mujoco/mujoco.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "body_node.h"
#include "can/transport.h"
#include "emulator/motor_firmware.h"
#include "faults.h"
#include "profile/profile.h"
#include "sim_model.h"

namespace dodont::simbus {

struct SimOptions {
  double physics_dt_s = 0.0005;  // mj_step length; the PD law is evaluated once per step
  bool lockstep = false;
  uint8_t reply_len = 8;  // firmware reply length: 6, 7 or 8
  int64_t watchdog_ns = 25000000;
  int64_t zero_silence_ns = 1000000000;
  uint64_t seed = 1;    // drop and noise faults draw from one generator seeded here
  FILE* log = nullptr;  // fault start / end lines ("[t s] fault ..."); nullptr: quiet
  // The profile's body-state node, when it has one: emulated unless body_node is false; ideal:
  // without the profile's noise, bias and latency.
  bool body_node = true;
  bool body_ideal = false;
};

// What the simbus saw of one motor's traffic.
struct MotorTraffic {
  uint64_t frames = 0;      // frames addressed to it, before faults
  uint64_t commands = 0;    // 8-byte setpoints among them
  uint64_t violations = 0;  // setpoints outside the profile's limits
  char first_violation[160] = "";
  int64_t first_violation_ns = -1;
  uint64_t lost = 0;  // frames lost to drop / silent / bus-off faults
  uint64_t replies_sent = 0;
  uint64_t replies_faulted = 0;  // delayed, wrong length or carrying an error code
};

struct SimCounters {
  uint64_t received = 0;  // every frame read from the transports
  uint64_t error_frames = 0;
  uint64_t foreign = 0;      // extended, remote, FD or on the host id
  uint64_t unknown_ids = 0;  // standard frames for no motor of that bus
  uint64_t send_failures = 0;
  uint64_t physics_steps = 0;
  uint64_t cycles = 0;           // lockstep command cycles
  uint64_t delayed_dropped = 0;  // delay queue full
  uint64_t late_steps = 0;       // real time: physics more than 50 ms behind the clock, skipped
  int64_t physics_ns = 0;        // wall time spent in physics steps (firmware torques + mj_step)
  int64_t physics_max_ns = 0;    // the longest one
};

// One fault-schedule transition.
struct FaultLogEntry {
  int64_t t_ns = 0;  // from start()
  int fault = 0;     // index into faults()
  bool started = true;
};

class SimBus {
 public:
  static constexpr int kDelayCapacity = 4096;  // replies held by delay faults
  static constexpr int kMaxFramesPerService = 512;

  SimBus() = default;
  SimBus(const SimBus&) = delete;
  SimBus& operator=(const SimBus&) = delete;
  ~SimBus();

  // Loads the model (see load_sim_model), binds the profile, creates one firmware per motor and
  // keeps the transports (profile bus order) and faults. False with one line in *error.
  bool configure(const std::string& robot_or_path, const profile::RobotProfile& profile,
                 std::span<can::CanTransport* const> buses, const SimOptions& options,
                 std::vector<Fault> faults, std::string* error);

  // Sets the time origin of the fault schedule and of the physics clock.
  void start(int64_t now_ns);
  // Applies fault transitions, handles every received frame (reply or not, per firmware and
  // faults), sends due delayed replies and advances physics. No allocation.
  void service(int64_t now_ns);
  // When service() next has work without new frames: a physics step or a delayed reply.
  int64_t next_deadline_ns() const;

  // Replaces the robot's state (nq positions, nv velocities; the rest of mjData is recomputed)
  // and sets the simulated time to 0, e.g. to start from a trainer env's reset. False with one
  // line when the sizes differ from the model's.
  bool set_state(std::span<const double> qpos, std::span<const double> qvel, std::string* error);
  // While held, neither command cycles (lockstep) nor the clock (real time) advance physics: the
  // robot keeps its state while the host enables the motors, and the physics clock restarts at
  // release. Frames are answered as usual.
  void hold_physics(bool hold);
  bool physics_held() const { return held_; }

  // Joint-space state of a motor's joint (rad, rad/s) and the torque applied to it (Nm).
  double joint_q(int motor) const;
  double joint_qd(int motor) const;
  double joint_tau(int motor) const;
  const emulator::MotorFirmware& firmware(int motor) const { return firmware_[motor]; }
  const MotorTraffic& traffic(int motor) const { return traffic_[motor]; }
  const BodyNode& body() const { return body_; }
  const SimCounters& counters() const { return counters_; }
  const std::vector<Fault>& faults() const { return faults_; }
  const std::vector<FaultLogEntry>& fault_log() const { return fault_log_; }
  uint64_t violations() const;
  double sim_time_s() const { return data_ ? data_->time : 0.0; }
  const profile::RobotProfile& profile() const { return profile_; }
  const std::string& model_path() const { return model_path_; }
  mjData* data() { return data_; }
  const mjModel* model() const { return model_.get(); }

  // The exit report: per-motor traffic, firmware state, limit violations, the fault log.
  void report(FILE* out) const;

 private:
  struct Delayed {
    int64_t due_ns;
    int bus;
    int motor;
    can::CanFrame frame;
  };

  void update_faults(int64_t now_ns);
  void handle_frame(int bus, const can::CanFrame& f, int64_t now_ns);
  void physics_step(int64_t fw_now_ns);
  // The encoder's shaft angle and velocity (motor space) after stuck / noise faults.
  void encoder(int motor, float* p, float* v);
  void send_reply(int bus, int motor, const can::CanFrame& f);
  void send_body_sample(int64_t now_ns);
  bool active(int fault_index, int motor) const;

  profile::RobotProfile profile_;
  SimOptions options_;
  ModelPtr model_;
  mjData* data_ = nullptr;
  std::string model_path_;
  std::array<JointBinding, profile::kMaxMotors> joints_{};
  std::array<emulator::MotorFirmware, profile::kMaxMotors> firmware_{};
  std::array<MotorTraffic, profile::kMaxMotors> traffic_{};
  std::array<int, profile::kMaxMotors> frames_since_step_{};
  std::array<float, profile::kMaxMotors> stuck_p_{};
  std::array<can::CanTransport*, profile::kMaxBuses> transports_{};
  BodyNode body_;
  std::array<std::array<int8_t, 128>, profile::kMaxBuses> by_id_{};
  std::vector<Fault> faults_;
  std::vector<uint8_t> fault_active_;     // per fault
  std::vector<FaultLogEntry> fault_log_;  // reserved: two entries per fault
  std::vector<Delayed> delayed_;          // reserved: kDelayCapacity
  std::mt19937_64 rng_;
  int64_t t0_ns_ = 0;          // fault schedule origin
  int64_t physics_t0_ns_ = 0;  // real time: physics step k ends at physics_t0_ns_ + k dt
  int64_t physics_steps_since_start_ = 0;
  int substeps_per_cycle_ = 1;
  bool held_ = false;
  int64_t last_service_ns_ = 0;
  SimCounters counters_;
};

}  // namespace dodont::simbus
