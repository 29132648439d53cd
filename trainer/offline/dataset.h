// Offline RL datasets: transitions recorded once from a robot's env, without any task reward,
// for offline skill learning (HILP, Park et al. 2024, on ExORL-style data). One model-file
// container (models/FORMAT.md) of kind "dataset"; the tensors and keys are in DESIGN.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "envs/robot.h"

namespace dodont::offline {

// N transitions (s, a, s') in whole episodes of episode_length env steps, episode after episode,
// each with the MuJoCo state of s, so that frames can be rendered later. Matrices are row-major
// [N, dim]; the final_* ones hold the state of each episode's last s' ([episodes, dim]).
struct Dataset {
  std::string env;  // robot name (envs::robot_spec(...).name)
  // collection policy: "random" (uniform actions in [-1, 1]) or "skills" (a trained skill
  // policy, one skill z per episode)
  std::string policy;
  uint64_t seed = 0;
  // the env's protocol (envs/robot.h): "metra" (METRA's observation and action repeat 2) or "dmc"
  // (stock dm_control as HILP reads ExORL: no global position, action repeat 1)
  std::string protocol = "metra";
  int obs_dim = 0, action_dim = 0;
  int episode_length = 0;  // env steps per episode (ExORL / HILP: 1000)
  int action_repeat = 0;   // control steps per env step
  int nq = 0, nv = 0, na = 0;
  int skill_dim = 0;  // "skills": the policy's skill size; 0 for "random"

  std::vector<float> obs, action, next_obs;
  std::vector<int32_t> episode;  // episode index of each transition, 0, 1, ...
  std::vector<float> done;       // 1 on an episode's last transition (time limit, never a terminal)
  std::vector<float> qpos, qvel, act;
  std::vector<float> final_qpos, final_qvel, final_act;
  std::vector<float> skill;  // [episodes, skill_dim]: the z each episode ran ("skills" only)

  int64_t transitions() const { return static_cast<int64_t>(done.size()); }
  int64_t episodes() const { return episode_length > 0 ? transitions() / episode_length : 0; }
};

struct CollectConfig {
  envs::Robot robot = envs::Robot::kPointMass;
  int episodes = 0;
  int episode_length = 1000;
  envs::Protocol protocol = envs::Protocol::kMetra;
  uint64_t seed = 0;
  std::string policy = "random";  // or "skills"
  std::string checkpoint;         // "skills": a dodont-train skills checkpoint of this robot
  // Polled between episodes; when it becomes non-zero, collect() throws (no partial dataset).
  const volatile int* stop_flag = nullptr;
};

// Throws std::runtime_error with one line naming the option at fault (--episodes, ...).
void validate(const CollectConfig& config);

// Task-agnostic data: every episode starts from the robot's reset distribution. "random" draws
// every action uniformly in [-1, 1] per dimension from one stream seeded with config.seed (which
// also draws the resets); "skills" runs the checkpoint's policy deterministically on one skill z
// per episode, drawn from METRA's skill prior (uniform on the unit sphere) on a second stream of
// the same seed. Throws as validate(config) does on a bad config, and with one line naming the
// checkpoint when it is unreadable, of another robot or has no policy.
Dataset collect(const CollectConfig& config);

// Checks the dataset's invariants (sizes, episode layout, the robot's dims); throws
// std::runtime_error naming the first one broken.
void validate(const Dataset& d);

// Writes the file atomically (an existing file is replaced whole or not at all). Throws
// std::runtime_error "path: reason".
void write_dataset(const std::string& path, const Dataset& d, const std::string& producer);

// Loads and validates a dataset file; throws std::runtime_error "path: reason" for a missing,
// damaged or truncated file, a file of another kind, or one whose tensors and keys disagree.
Dataset read_dataset(const std::string& path);

}  // namespace dodont::offline
