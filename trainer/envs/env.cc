// Env: allocation at construction, reset, the legacy-step loop, rewards and positions.
#include "envs/env.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "envs/observation.h"
#include "envs/reset_distribution.h"
#include "envs/rewards.h"

namespace dodont::envs {

Env::Env(std::shared_ptr<const RobotModel> model, int episode_steps, Protocol protocol)
    : model_(std::move(model)), protocol_(protocol) {
  if (!model_) throw EnvError("Env needs a loaded RobotModel, got null");
  if (episode_steps < 0) {
    throw EnvError(std::string(spec().name) + ": episode length " + std::to_string(episode_steps) +
                   " is negative");
  }
  const bool stock = protocol == Protocol::kStockDmc;
  const int default_steps = stock ? kStockDmcEpisodeSteps : spec().episode_steps;
  episode_steps_ = episode_steps > 0 ? episode_steps : default_steps;
  action_repeat_ = stock ? 1 : spec().action_repeat;
  dropped_entries_ = stock ? global_position_entries(spec().robot) : 0;
  const mjModel* m = model_->mj();
  if (spec().tasks.size() > kMaxTasks) throw EnvError("robot has more tasks than Env::kMaxTasks");
  data_ = mj_makeData(m);
  if (data_ == nullptr) throw EnvError(std::string(spec().name) + ": mj_makeData failed");
  obs_.assign(static_cast<size_t>(spec().obs_dim - dropped_entries_), 0.0f);
  if (stock) metra_obs_.assign(static_cast<size_t>(spec().obs_dim), 0.0f);
  for (int i = 0; i < m->nu; ++i) {
    ctrl_lo_.push_back(m->actuator_ctrlrange[2 * i]);
    ctrl_hi_.push_back(m->actuator_ctrlrange[2 * i + 1]);
  }
}

Env::~Env() {
  mj_deleteData(data_);
}

std::span<const float> Env::reset(uint64_t seed) {
  Rng rng(seed);
  return reset(rng);
}

std::span<const float> Env::reset(Rng& rng) {
  sample_initial_state(*model_, data_, rng, protocol_);
  rewards_.fill(0.0);
  steps_ = 0;
  started_ = true;
  write_observation();
  return obs_;
}

std::span<const float> Env::step(std::span<const float> action) {
  const RobotSpec& s = spec();
  if (!started_) throw EnvError(std::string(s.name) + ": step() before reset()");
  if (done()) throw EnvError(std::string(s.name) + ": step() after the episode ended; reset()");
  if (action.size() != static_cast<size_t>(s.action_dim)) {
    throw EnvError(std::string(s.name) + ": action has " + std::to_string(action.size()) +
                   " values, expected " + std::to_string(s.action_dim));
  }
  const mjModel* m = model_->mj();
  for (int i = 0; i < m->nu; ++i) {
    float a = action[static_cast<size_t>(i)];
    if (!std::isfinite(a)) {
      throw EnvError(std::string(s.name) + ": action[" + std::to_string(i) + "] is not finite");
    }
    data_->ctrl[i] =
        ctrl_from_action(a, ctrl_lo_[static_cast<size_t>(i)], ctrl_hi_[static_cast<size_t>(i)]);
  }
  rewards_.fill(0.0);
  for (int r = 0; r < action_repeat_; ++r) {
    // dm_control legacy step: mj_step1 has already run for the current state (reset ends in
    // mj_forward), so each physics step is mj_step2 (forces, integration) then mj_step1.
    for (int k = 0; k < s.control_substeps; ++k) {
      mj_step2(m, data_);
      mj_step1(m, data_);
    }
    for (size_t t = 0; t < s.tasks.size(); ++t) {
      rewards_[t] += task_reward(s.tasks[t], *model_, data_);
    }
  }
  ++steps_;
  write_observation();
  return obs_;
}

Position Env::position() const {
  const mjtNum* p = data_->geom_xpos + 3 * model_->index().torso_geom;
  return Position{p[0], p[1]};
}

double Env::reward(Task task) const {
  for (size_t t = 0; t < spec().tasks.size(); ++t) {
    if (spec().tasks[t] == task) return rewards_[t];
  }
  throw EnvError(std::string("task '") + task_name(task) + "' is not a task of the " + spec().name);
}

int Env::simulation_warnings() const {
  int n = 0;
  for (const mjWarningStat& w : data_->warning) n += w.number;
  return n;
}

void Env::refresh_observation() {
  mj_forward(model_->mj(), data_);
  write_observation();
}

void Env::write_observation() {
  if (dropped_entries_ == 0) {
    envs::write_observation(*model_, data_, obs_);
    return;
  }
  envs::write_observation(*model_, data_, metra_obs_);
  std::copy(metra_obs_.begin() + dropped_entries_, metra_obs_.end(), obs_.begin());
}

}  // namespace dodont::envs
