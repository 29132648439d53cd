// Calibration rows for exporting the instruction network (`dodont-train instruction --calib-out`):
// frame pairs in the graph's input layout with their Do (1) / Don't (0) labels, stored as
// `calib/instruction/in0` [rows, H*W*6] and `calib/instruction/label` [rows, 1] (models/FORMAT.md
// §11). The exporter fixes ranges on four rows of five and reports on every fifth (rows 4, 9, ...),
// so those rows are drawn from the held-out videos, unshifted, as the robot's camera sees them;
// the others from the training videos, shifted as in training.
#pragma once

#include <cstdint>
#include <vector>

#include "dodont/model_writer.h"
#include "instruction/distill.h"
#include "instruction/instruction_net.h"
#include "video/pair_dataset.h"

namespace dodont::instruction {

struct CalibrationPairs {
  uint32_t rows = 0, elements = 0;
  std::vector<float> inputs;  // rows x elements, row-major
  std::vector<float> labels;  // rows
  // false when the split has no held-out videos of both classes: the report rows then come from
  // the training videos too (unshifted), and measure less than they should.
  bool report_rows_held_out = false;
};

// Class-balanced pairs (Do and Don't alternate), drawn with the seed c.seed + 1. Throws
// std::invalid_argument when the training videos lack a class.
CalibrationPairs draw_calibration_pairs(const video::PairDataset& data,
                                        const video::VideoSplit& split, const InstructionConfig& c,
                                        uint32_t rows);

// The same for the distilled state scorer (`dodont-train distill --calib-out`, graph `safety`,
// rows [s, s']): labels are the targets at 0.5, report rows from the held-out trajectories
// (held_out_trajectories), the others from the training ones. Throws std::invalid_argument when
// the training transitions lack a class.
CalibrationPairs draw_calibration_transitions(const TransitionSet& data,
                                              const std::vector<bool>& held_out, uint64_t seed,
                                              uint32_t rows);

// Writes the rows of `graph` as a calibration file (dodont.kind = "calibration"), atomically.
bool write_calibration_pairs(const std::string& path, const std::string& graph,
                             const CalibrationPairs& pairs, const std::string& producer,
                             std::string* error);

}  // namespace dodont::instruction
