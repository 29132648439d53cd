// Calibration rows from rollouts of the final policy: the states the trained skills actually reach,
// which the replay buffer (mostly older policies) covers only in part. The exporter takes its
// activation ranges and its held-out accuracy rows from these (models/FORMAT.md §10, calibration).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "envs/robot.h"
#include "nn/sequential.h"

namespace dodont::dodont {

// Rows in the layout of calibration.dodont: concat(obs, z) for `policy`, obs for `phi`,
// concat(s, s') for a state `safety` scorer; row-major, `rows` rows each.
struct CalibrationRows {
  int obs_dim = 0, skill_dim = 0;
  int64_t rows = 0;
  std::vector<float> policy, phi, safety;
  // Appends `other` (same dimensions) after the rows held so far.
  void append(const CalibrationRows& other);
};

// Rolls `policy` (input concat(obs, z), actions in [-1, 1]) out deterministically for
// `trajectories` episodes: the first 48 are the evaluation's (evaluation::evaluate_policy with the
// same seed: its reset seeds and unit skills), later ones continue the same stream of reset seeds
// and random unit skills. Keeps at most `max_rows` steps, spread evenly over all of them.
CalibrationRows rollout_calibration(envs::Robot robot, nn::Sequential& policy, int skill_dim,
                                    int trajectories, uint64_t seed, int64_t max_rows);

// Writes rows as a calibration file (dodont.kind = "calibration"); throws std::runtime_error.
void write_calibration_file(const std::string& path, const CalibrationRows& rows,
                            const std::string& producer);
// Reads the rows of a calibration file written by write_calibration_file (or the trainer before
// it); throws std::runtime_error naming the file.
CalibrationRows read_calibration_file(const std::string& path);

}  // namespace dodont::dodont
