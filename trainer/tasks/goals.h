// Goal use of skills (METRA §5, DoDont §D.1; docs/facts/metra-dmc.md §1.8).
//
// Goal tasks: CheetahGoal x_g ~ U[-10, 10], QuadrupedGoal (x, y)_g ~ U[-7.5, 7.5]^2, reached
// within radius 3 of the torso (reward 10); the point mass (ours): (x, y)_g ~ U[-4, 4]^2, radius
// 0.5. A goal is given to phi as an observation: the current one with the position entries
// (obs indices goal_indices, dodont-run's runner.goal_indices) replaced by the goal.
//
// - Zero-shot: z = normalise(phi(g) - phi(s)), re-chosen every step (HILP's rule), deterministic
//   skill actions.
// - Hierarchical controller: SAC over z, one choice every K = 50 env steps, input
//   concat(observation, goal), output z = tanh(mean) (graph `controller`, used as z directly, so
//   a consumer needs no normalisation); reward 10 and episode end when the goal is reached.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "envs/env.h"
#include "nn/rng.h"
#include "nn/sequential.h"
#include "tasks/sac_task.h"

namespace dodont::tasks {

struct GoalTask {
  int dims = 2;                    // 1 (cheetah: x) or 2 (x, y)
  std::array<int, 2> obs_index{};  // where the goal coordinates sit in the observation
  double range = 1;                // goals uniform in [-range, range]^dims
  double radius = 1;               // reached within this distance of the torso
};
GoalTask goal_task(envs::Robot robot);
std::array<double, 2> sample_goal(const GoalTask& t, nn::Rng& rng);
// Distance from the torso to the goal over the goal's dims.
double goal_distance(const GoalTask& t, const envs::Position& p, const std::array<double, 2>& g);

struct GoalResult {
  int goals = 0;
  double success_rate = 0;         // reached at some step of the episode
  double mean_final_distance = 0;  // at the end of the episode
  double mean_min_distance = 0;    // closest approach
};

// Zero-shot goal reaching with a skill policy ([obs, z] -> action) and phi (obs -> D).
GoalResult evaluate_zero_shot_goals(envs::Robot robot, nn::Sequential& policy, nn::Sequential& phi,
                                    int goals, uint64_t seed);
// The controller ([obs, goal] -> z every interval steps) over the same skill policy.
GoalResult evaluate_controller(envs::Robot robot, nn::Sequential& policy,
                               nn::Sequential& controller, int interval, int goals, uint64_t seed);

// The high-level problem the controller's SAC solves: action = z for the next `interval` env
// steps of the frozen skill policy.
class GoalControllerProblem : public SacProblem {
 public:
  // policy is used, not owned (several problems may share it; one thread).
  GoalControllerProblem(envs::Robot robot, nn::Sequential& policy, int skill_dim, int interval);
  int obs_dim() const override { return env_.obs_dim() + task_.dims; }
  int action_dim() const override { return skill_dim_; }
  std::span<const float> reset(uint64_t seed) override;
  std::span<const float> step(std::span<const float> z, double* reward, bool* terminal,
                              bool* last) override;
  std::vector<std::pair<std::string, double>> episode_figures() const override;

 private:
  void write_obs();
  envs::Env env_;
  GoalTask task_;
  nn::Sequential& policy_;
  int skill_dim_, interval_;
  std::array<double, 2> goal_{};
  bool reached_ = false;
  double min_distance_ = 0;
  std::vector<float> obs_;
  nn::Matrix in_;
  std::vector<float> action_;
};

// The job behind `dodont-train controller`: trains on a skills checkpoint and writes
// DIR/checkpoint.dodont with graphs `policy` and `phi` (copied) and `controller`, metadata
// dodont.train.{env, skill_dim, obs_dim, goal_indices, ...} and runner.controller_interval,
// and DIR/calibration.dodont with rows calib/controller/in0 = concat(obs, goal).
struct ControllerConfig {
  std::string skills;  // skills checkpoint
  int interval = 50;   // K
  SacTaskConfig sac = default_controller_sac();
  static SacTaskConfig default_controller_sac();
};
double run_controller(const ControllerConfig& c, const SacTaskRun& run);

}  // namespace dodont::tasks

namespace dodont::tasks {
// {"goals":N,"success_rate":...,"mean_final_distance":...,"mean_min_distance":...}
std::string to_json(const GoalResult& r);
}  // namespace dodont::tasks
