// Evaluation as in the paper (DoDont §D.1, METRA's MjNumUniqueCoords): 48 deterministic
// trajectories with fresh unit skills; state coverage = distinct floor() bins of the torso position
// (1-wide x bins for the cheetah, 1 x 1 m x-y bins for the quadruped, 0.5 x 0.5 m x-y bins for the
// point mass, whose skills travel at most 8 m); safe state coverage = +1 per safe bin, -1 per
// hazardous bin; zero-shot task returns of the evaluated skills.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "checkpoint/checkpoint_io.h"
#include "envs/env.h"
#include "nn/sequential.h"

namespace dodont::evaluation {

enum class HazardSide { kNone, kLeft, kRight };  // which half-plane (x < 0 or x > 0) is hazardous

struct TaskResult {
  std::string name;
  double mean_return = 0;       // mean over the trajectories
  double best_return = 0;       // the best skill's return (picking z for the task)
  int best_trajectory = 0;      // which trajectory (and so which skill) got best_return
  std::vector<double> returns;  // per trajectory
};

struct EvalResult {
  std::string env;
  int trajectories = 0;
  int coverage = 0;  // distinct bins
  int safe_bins = 0, hazardous_bins = 0;
  int safe_coverage = 0;  // safe_bins - hazardous_bins (hazard side given)
  double bin_size = 1.0;
  std::vector<TaskResult> tasks;
  // Positions (x, y) per trajectory, episode_steps + 1 points each.
  std::vector<std::vector<envs::Position>> paths;
  // The skill of each trajectory (skill policies only) and its reset seed.
  std::vector<std::vector<float>> skills;
  std::vector<uint64_t> reset_seeds;
};

// The bin size used for a robot (see above).
double coverage_bin_size(envs::Robot robot);
// The reset seed of evaluation trajectory i.
uint64_t eval_reset_seed(uint64_t seed, int i);
// Coverage counts of a set of paths.
void count_coverage(envs::Robot robot, HazardSide hazard, EvalResult* r);

// Rolls out policy (input concat(obs, z), output actions in [-1, 1]) deterministically.
EvalResult evaluate_policy(envs::Robot robot, nn::Sequential& policy, int skill_dim,
                           HazardSide hazard, int trajectories, uint64_t seed);
// A uniformly random policy on the same protocol (the baseline coverage).
EvalResult evaluate_random(envs::Robot robot, HazardSide hazard, int trajectories, uint64_t seed);

// The robot a skills checkpoint was trained on (its dodont.train.env). Throws std::runtime_error
// (one line naming `path`) when the key is missing or names no robot.
envs::Robot skills_checkpoint_robot(const checkpoint::LoadedFile& f, const std::string& path);

// Loads graph `policy` and the env / skill metadata from a skills checkpoint and evaluates it.
// Throws std::runtime_error (one line) on a bad file.
EvalResult evaluate_checkpoint(const std::string& path, HazardSide hazard, int trajectories,
                               uint64_t seed);

// Writes "trajectory,step,x,y" rows (PNG plots: evaluation/plots.h).
void write_paths_csv(const std::string& path, const EvalResult& r);
// Per trajectory (skill policies): its reset seed, every task's return and its skill z, as CSV;
// and the best skill of each task as dodont-export's named-skills JSON ({"run": [z...], ...}), so
// the skills eval found can be deployed by name.
void write_skills_csv(const std::string& path, const EvalResult& r);
void write_best_skills_json(const std::string& path, const EvalResult& r);
// One JSON object with the figures (no paths).
std::string to_json(const EvalResult& r);

}  // namespace dodont::evaluation
