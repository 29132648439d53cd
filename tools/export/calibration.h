// Calibration data: recorded graph inputs (observations, skills, frame pairs), stored in the model
// container as f32 tensors `calib/<graph>/in<i>` of shape [rows, elements] with
// `dodont.kind = "calibration"` (models/FORMAT.md §11), and for a decision graph optionally its
// labels `calib/<graph>/label` [rows, 1] (1 = Do, 0 = Don't), from which the report's AUC comes.
// The trainer and `dodont-export synth` write it.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace dodont::exporter {

// rows[r][i] = elements of graph input i in row r
using InputRows = std::vector<std::vector<std::vector<double>>>;

struct CalibrationSet {
  std::map<std::string, InputRows> graphs;            // graph name -> rows
  std::map<std::string, std::vector<double>> labels;  // graph name -> one label per row
};

// Writes `set` (each graph's rows must all have the same input sizes) atomically to `path`.
bool write_calibration(const std::string& path, const CalibrationSet& set, std::string* error);
// Reads a calibration file; false with a one-line message on any defect.
bool read_calibration(const std::string& path, CalibrationSet* set, std::string* error);

}  // namespace dodont::exporter
