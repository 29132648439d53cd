// Random f32 checkpoints of a given architecture, with matching calibration data, so users can size
// and benchmark the runtime on their target before training and tests can run without a trained
// model.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "export/calibration.h"

namespace dodont::exporter {

// Architectures:
//   mlp:IN-H1-...-OUT               fully connected, hidden relu (tanh for policy), output by
//   graph:
//                                   policy/controller tanh, safety/instruction sigmoid, phi none
//   cnn:HxWxC:C1-...-Ck:F1-...-OUT  conv 4x4 stride 2 valid + relu per Ci, then fully connected
struct SynthSpec {
  std::string graph = "policy";
  std::string arch;
  uint32_t skill_dim = 0;  // mlp: the last skill_dim inputs are a second input (the skill z)
  uint64_t seed = 1;
  uint32_t calib_rows = 512;
};

// Builds the checkpoint bytes and, when `calib` is given, calibration rows for the graph.
bool synth_checkpoint(const SynthSpec& spec, std::vector<uint8_t>* checkpoint,
                      CalibrationSet* calib, std::string* error);

}  // namespace dodont::exporter
