// The task expert behind `dodont-train expert`: plain SAC on one task reward of a robot (cheetah
// run / run_backward / flip, quadruped walk / run / upright / run_backward, point-mass reach /
// move_right), to record Do videos with `dodont-render --task-expert`.
//
// Files in the output directory:
//   checkpoint.dodont   graph `policy` (observation -> tanh of the mean action) and metadata
//                       dodont.train.{env, task, obs_dim, action_dim, steps, seed, config};
//   metrics.jsonl       one JSON object per episode (return, SAC losses) and per evaluation
//                       ("eval": true, mean deterministic return).
#pragma once

#include <string>

#include "envs/env.h"
#include "tasks/sac_task.h"

namespace dodont::tasks {

// Env actions for one env step each; the reward is the task's. The 200-step time limit is not a
// terminal state: targets bootstrap through it (the state carries no clock).
class TaskProblem : public SacProblem {
 public:
  TaskProblem(envs::Robot robot, envs::Task task);
  int obs_dim() const override { return env_.obs_dim(); }
  int action_dim() const override { return env_.action_dim(); }
  std::span<const float> reset(uint64_t seed) override { return env_.reset(seed); }
  std::span<const float> step(std::span<const float> action, double* reward, bool* terminal,
                              bool* last) override;
  std::vector<std::pair<std::string, double>> episode_figures() const override;

 private:
  envs::Env env_;
  envs::Task task_;
};

struct ExpertConfig {
  envs::Robot robot = envs::Robot::kCheetah;
  envs::Task task = envs::Task::kCheetahRun;
  SacTaskConfig sac = default_expert_sac();
  static SacTaskConfig default_expert_sac();
};

struct ExpertRun {
  std::string out_dir;
  bool quiet = false;
  bool resume = false;  // continue from DIR/checkpoint.dodont
  const volatile int* stop_flag = nullptr;
};

// Trains and writes DIR/checkpoint.dodont; returns the last evaluation's mean return.
double run_expert(const ExpertConfig& c, const ExpertRun& run);

}  // namespace dodont::tasks
