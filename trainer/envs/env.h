// One simulated episode stream of a robot: reset(seed) -> observation, step(action) ->
// observation, 200 env steps per episode (unless constructed with another length), evaluation
// rewards and the x-y position for coverage.
//
// Lifecycle (mjpc's Allocate / Reset): the constructor allocates everything (one mjData, the
// observation and control buffers); reset() and step() never allocate. The RobotModel is shared
// and never written; one Env per thread.
//
// One env step = action_repeat (2; 1 under the stock DMC protocol) control steps; one control step
// = control_substeps physics steps with ctrl held (cheetah 1 x 0.01 s, quadruped 4 x 0.005 s, point
// mass 1 x 0.01 s). The stepping follows dm_control's legacy step: mj_step2 then mj_step1 per
// physics step, so positions, velocities and velocity sensors describe the final state, and
// acceleration-stage sensors (accelerometer, force, torque) come from the last mj_step2. Task
// rewards are evaluated after each control step and summed over the action repeat, as METRA's
// ActionRepeatWrapper does, so each lies in [0, action_repeat] per env step.
#pragma once

#include <mujoco/mujoco.h>

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "envs/rng.h"
#include "envs/robot.h"
#include "envs/robot_model.h"

namespace dodont::envs {

// World position of the torso geom in metres (METRA's coverage coordinate; y = 0 for the cheetah).
struct Position {
  double x = 0.0;
  double y = 0.0;
};

// The env's action map: a clamped to [-1, 1], then ctrl = lo + (a + 1) / 2 (hi - lo) over the
// actuator's ctrlrange (METRA's ActionScaleWrapper, docs/facts/metra-dmc.md §1.6).
inline double ctrl_from_action(double a, double lo, double hi) {
  const double u = a < -1.0 ? -1.0 : (a > 1.0 ? 1.0 : a);
  return lo + 0.5 * (u + 1.0) * (hi - lo);
}

class Env {
 public:
  static constexpr int kMaxTasks = 4;

  // Allocates the mjData and buffers. The env must be reset() before the first step().
  // episode_steps: env steps per episode, 0 for the protocol's (METRA's 200, stock DMC's 1000);
  // offline datasets (ExORL, HILP) record longer episodes. protocol: METRA's env (every online
  // run) or stock dm_control's (HILP's offline data), robot.h; EnvError for the point mass with
  // kStockDmc.
  explicit Env(std::shared_ptr<const RobotModel> model, int episode_steps = 0,
               Protocol protocol = Protocol::kMetra);
  ~Env();
  Env(const Env&) = delete;
  Env& operator=(const Env&) = delete;

  const RobotModel& model() const { return *model_; }
  const RobotSpec& spec() const { return model_->spec(); }
  Protocol protocol() const { return protocol_; }
  // spec().obs_dim under kMetra; without the global position's entries under kStockDmc.
  int obs_dim() const { return static_cast<int>(obs_.size()); }
  int action_repeat() const { return action_repeat_; }
  double env_step_seconds() const {
    return spec().physics_timestep * spec().control_substeps * action_repeat_;
  }
  int action_dim() const { return spec().action_dim; }

  // Starts an episode from the robot's reset distribution (see env.cc, per robot) and returns the
  // first observation (obs_dim floats, valid until the next reset or step). The same seed gives
  // the same episode for the same actions, bit for bit.
  std::span<const float> reset(uint64_t seed);
  // The same, drawing from the caller's stream (one stream for many episodes).
  std::span<const float> reset(Rng& rng);

  // Applies action (action_dim values in [-1, 1], clamped; ctrl = lo + (a + 1) / 2 (hi - lo) per
  // actuator) for one env step and returns the new observation. Throws EnvError for a wrong
  // size, a non-finite value, a step before reset() or after done().
  std::span<const float> step(std::span<const float> action);

  // True after episode_steps() steps: the last transition of an episode (METRA stores it with
  // done = 1). Nothing terminates earlier.
  bool done() const { return steps_ >= episode_steps_; }
  int episode_steps() const { return episode_steps_; }
  // Env steps taken since reset().
  int steps() const { return steps_; }

  std::span<const float> observation() const { return obs_; }
  Position position() const;

  // The task rewards of the last step, in spec().tasks order (0 right after reset).
  std::span<const double> rewards() const {
    return std::span<const double>(rewards_.data(), spec().tasks.size());
  }
  // One of them; throws EnvError for a task of another robot.
  double reward(Task task) const;

  // MuJoCo warnings (unstable simulation, contact buffer full, ...) counted since reset().
  int simulation_warnings() const;

  // For rendering and tests. Writing through mj_data() is the caller's risk: call
  // refresh_observation() afterwards.
  const mjModel* mj_model() const { return model_->mj(); }
  mjData* mj_data() const { return data_; }
  // Recomputes the derived quantities (mj_forward) and the observation from qpos/qvel/act.
  void refresh_observation();

 private:
  void reset_state(Rng& rng);
  void write_observation();

  std::shared_ptr<const RobotModel> model_;
  mjData* data_ = nullptr;
  std::vector<float> obs_;
  std::vector<float> metra_obs_;           // kStockDmc: the full observation obs_ is cut from
  std::vector<double> ctrl_lo_, ctrl_hi_;  // per actuator, from ctrlrange
  std::array<double, kMaxTasks> rewards_{};
  int episode_steps_ = 0;
  Protocol protocol_ = Protocol::kMetra;
  int action_repeat_ = 0;
  int dropped_entries_ = 0;  // leading observation entries kStockDmc drops
  int steps_ = 0;
  bool started_ = false;
};

}  // namespace dodont::envs
