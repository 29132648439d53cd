// The skill-discovery job behind `dodont-train skills`: collect episodes, METRA / DoDont gradient
// steps, metrics, atomic checkpoints that resume, and calibration data for the exporter.
//
// Files in the output directory:
//   checkpoint.dodont   graphs `policy` (tanh of the mean) and `phi`, plus every network,
//                       optimiser moment and scalar needed to resume as `train/...` tensors;
//   replay.dodont       the replay buffer (tensors `train/replay/...`), written with it;
//   calibration.dodont  `calib/policy/in0` rows concat(obs, z), `calib/phi/in0` rows obs,
//                       `calib/safety/in0` rows concat(s, s'): replay rows, then rows from
//                       rollouts of the checkpoint's policy (dodont/calibration_rollouts.h);
//   metrics.jsonl       one JSON object per epoch; every eval_every epochs it also holds
//                       eval_coverage and eval_best_TASK (best zero-shot return) of 48
//                       deterministic trajectories (evaluation::evaluate_policy).
#pragma once

#include <cstdint>
#include <string>

#include "dodont/dodont.h"
#include "envs/robot.h"
#include "metra/metra_config.h"

namespace dodont::dodont {

struct SkillsConfig {
  envs::Robot robot = envs::Robot::kCheetah;
  int64_t epochs = 1000;
  uint64_t seed = 0;
  int threads = 1;
  int checkpoint_every = 50;    // epochs between checkpoints (and one at the end)
  int calibration_rows = 2000;  // transitions kept for the exporter's calibration file
  // rollouts of the policy at each checkpoint whose states (calibration_rows of them) follow the
  // replay rows in the calibration file; 0 = replay rows only
  int calibration_rollouts = 96;
  int eval_every = 50;      // epochs between the 48-trajectory evaluations in the metrics
  std::string instruction;  // scorer checkpoint ("" = none: p_hat = 1)
  metra::MetraConfig metra;
  DodontConfig dodont;
};

// Applies `key = value` lines (# comments) from a file; throws std::runtime_error
// "file:line: ..." for an unknown key or a bad value. Keys: see config_keys().
void apply_config_file(const std::string& path, SkillsConfig* config);
void apply_config_value(const std::string& key, const std::string& value, SkillsConfig* config);
// "key = value" lines describing every setting (printed at start, stored in checkpoints).
std::string describe(const SkillsConfig& config);

// Runs (or resumes) training into out_dir. Throws std::runtime_error with one line on failure.
// stop_flag (nullable) is polled after each epoch: when it becomes true a checkpoint is written
// and run() returns.
struct RunOptions {
  std::string out_dir;
  bool resume = false;
  bool quiet = false;
  const volatile int* stop_flag = nullptr;
  // Tried first for --instruction (the pixel scorer of trainer/instruction); when unset or it
  // returns nullptr, the checkpoint is loaded as a state scorer.
  ScorerFactory scorer_factory = nullptr;
};
void run_skills(const SkillsConfig& config, const RunOptions& options);

}  // namespace dodont::dodont
