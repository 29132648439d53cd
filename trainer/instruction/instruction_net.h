// DoDont's instruction network p̂ψ(s, s'): 4 conv + 3 fully connected layers on two stacked 64 x 64
// RGB frames, output bounded by tanh and mapped to [0, 1] (Kim et al. 2024, §4 and App. D;
// docs/facts/metra-dmc.md §5), and its float checkpoint as graph `instruction`.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "dodont/model_writer.h"
#include "instruction/camera_record.h"
#include "nn/rng.h"
#include "nn/sequential.h"

namespace dodont::instruction {

// Every hyperparameter in one place (CleanRL style); the defaults are the paper's where it gives
// them.
struct InstructionConfig {
  int height = 64, width = 64;                     // frame size: DoDont renders 64 x 64
  std::vector<int> channels = {32, 64, 128, 256};  // 4 conv layers (PEBBLE / DrQ-style encoder)
  int kernel = 4, stride = 2;                      // 4x4 stride 2, valid: 64 -> 31 -> 14 -> 6 -> 2
  std::vector<int> hidden = {256, 256};            // 2 hidden FC + the output FC = 3 FC layers
  double lr = 1e-4;                                // Adam 1e-4 (paper)
  int batch = 1024;                                // paper: 1024
  // The paper gives no step count. A pass over 8 videos of 200 frames (1,592 pairs) is only 2
  // steps at batch 1024, far too few for Adam at 1e-4, so an epoch is max(train pairs,
  // epoch_pairs) drawn pairs (ours: 16 steps of 1024 at least).
  int epoch_pairs = 16384;
  int epochs = 20;             // ours: 320 steps of 1024 on a small set
  int shift_pad = 4;           // random shift of +-4 pixels (DrQ)
  double val_fraction = 0.25;  // share of each class's videos held out
  uint64_t seed = 1;
  int threads = 1;  // 1 or 2 (nn::set_num_threads)
};

// The training form: conv/relu x 4, fc/relu, fc/relu, fc, tanh. p̂ = (tanh + 1) / 2.
// PyTorch default init (what a plain nn.Conv2d / nn.Linear gets). Input: H x W x 6 per column.
nn::Sequential make_instruction_net(const InstructionConfig& c, nn::Rng& rng);

// The deploy form of a training-form network: the final tanh and its mapping are folded into one
// sigmoid, using (tanh(x) + 1) / 2 = sigmoid(2x): the last fc's weights and bias are doubled and
// the tanh becomes a sigmoid. The graph output is then p̂ itself, as the exporter's decision check
// and the runtime's safety scorer expect (a value in [0, 1] compared with a threshold).
nn::Sequential to_deploy_form(const nn::Sequential& training_net);

// Adds `deploy_net` as float graph `instruction` plus its metadata (frame size, input scaling,
// channel order) to w, and the training videos' camera as `instruction.camera` (JSON) when known
// (camera non-null).
bool add_instruction_graph(ModelWriter& w, const nn::Sequential& deploy_net, int height, int width,
                           const CameraRecord* camera, std::string* error);

// Loads graph `instruction` of a checkpoint file into a deploy-form network (output p̂ in
// [0, 1]); checks that its input is H x W x 6. camera (nullable) gets the recorded camera, or
// nullopt when the checkpoint records none. Returns false with one line in error.
bool load_instruction_net(const std::string& path, nn::Sequential* deploy_net, int* height,
                          int* width, std::optional<CameraRecord>* camera, std::string* error);

// Loads any float graph of a checkpoint file (policy, safety, ...) as a Sequential.
bool load_float_graph(const std::string& path, const std::string& graph, nn::Sequential* net,
                      std::string* error);

}  // namespace dodont::instruction
