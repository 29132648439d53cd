// Emulation of the body-state node (models/BODY_STATE.md): the robot's state-estimation board on
// one of the CAN buses, sending one sample of the profile's body_state fields (root position and
// velocity, orientation, IMU, ... by observation-element name) every 1 / rate_hz seconds, read from
// MuJoCo's state, with the profile's per-field noise and bias and its state-to-frame latency.
//
// Latency: every physics step records the fields' true values with the simulated time; a sample
// sent at bus time t carries the record closest to (simulated time now - latency), so the latency
// is in simulated time and the same in lockstep and in real time.
//
// Faults (faults.h, target `body`): silent (nothing sent), drop (frames lost with p), stale-counter
// (the alive counter stops, values stay fresh), bad-crc (the CRC byte is wrong), frozen (values
// stop, the counter goes on) and torn (the frames of one sample carry different counters: frame 0
// of the new sample with the others of the previous one).
#pragma once

#include <mujoco/mujoco.h>

#include <array>
#include <cstdint>
#include <random>
#include <string>

#include "can/can_frame.h"
#include "profile/profile.h"
#include "protocol/body_state/codec.h"

namespace dodont::simbus {

// How a field is read from mjData.
enum class BodySource : uint8_t {
  kQpos,
  kQvel,
  kXpos,
  kGeomXpos,
  kSensor,
  kAsinhSensor,
  kUpright,
  kAct
};

struct BodyFieldBinding {
  BodySource source = BodySource::kQpos;
  int index = 0;  // address into the mjData array the source names
};

// Binds one observation-element name ("q:rootx", "sensor:imu_gyro:2", "upright:torso", ...) to
// the model. False with one line naming the element when the model has no such thing.
bool bind_body_field(const mjModel* m, const std::string& name, BodyFieldBinding* out,
                     std::string* error);
// The element's value in d (positions and velocities as MuJoCo holds them after mj_step).
double read_body_field(const mjModel* m, const mjData* d, const BodyFieldBinding& b);

// Per-sample fault switches, set by the simbus from its fault schedule.
struct BodyFaults {
  bool silent = false;
  double drop_p = 0;
  bool stale_counter = false;
  bool bad_crc = false;
  bool frozen = false;
  bool torn = false;
};

struct BodyNodeCounters {
  uint64_t samples = 0;  // samples framed (sent or not)
  uint64_t frames_sent = 0;
  uint64_t frames_lost = 0;     // silent / drop
  uint64_t frames_faulted = 0;  // stale counter, bad CRC, frozen or torn
};

class BodyNode {
 public:
  static constexpr int kHistory =
      512;  // physics records kept for the latency (>= 256 ms at 0.5 ms)

  // Binds the profile's node to the model. ideal: no noise, bias or latency (tests; comparisons
  // that want the bus effects alone). False with one line.
  bool configure(const mjModel* m, const profile::BodyStateNode& node, bool ideal, uint64_t seed,
                 std::string* error);
  bool present() const { return present_; }
  int bus() const { return node_.bus; }

  // Forgets the history and records d as the state at its simulated time (reset, set_state).
  void reset(const mjData* d);
  // After every physics step: the fields' true values at d->time.
  void record(const mjData* d);
  // Starts the sample clock: the first sample is due at now_ns.
  void start(int64_t now_ns);
  // When the next sample is due.
  int64_t next_due_ns() const { return next_due_ns_; }
  // If a sample is due at now_ns, frames it into out (at most kMaxClassicFrames) with the faults
  // applied and advances the sample clock; returns the frames to send (0: none due, silent or all
  // dropped). No allocation.
  int poll(int64_t now_ns, const BodyFaults& faults, can::CanFrame* out);

  // The real value sample field k would carry now without noise, bias or latency (tests).
  double true_value(int k) const;
  const profile::BodyStateNode& node() const { return node_; }
  const BodyNodeCounters& counters() const { return counters_; }

 private:
  struct Record {
    double time = 0;
    std::array<double, body_state::kMaxFields> value{};
  };
  const Record& delayed() const;

  bool present_ = false;
  bool ideal_ = false;
  const mjModel* model_ = nullptr;
  profile::BodyStateNode node_;
  std::array<BodyFieldBinding, body_state::kMaxFields> bind_{};
  std::array<Record, kHistory> history_{};
  int head_ = 0, count_ = 0;  // history_[head_ - 1] is the newest
  int64_t period_ns_ = 0, next_due_ns_ = INT64_MAX;
  uint8_t counter_ = 0;
  bool was_frozen_ = false, was_stale_ = false;
  body_state::Sample frozen_{}, previous_{};
  uint8_t stale_counter_ = 0;
  bool have_previous_ = false;
  std::mt19937_64 rng_;
  BodyNodeCounters counters_;
};

}  // namespace dodont::simbus
