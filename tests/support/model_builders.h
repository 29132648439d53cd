// Seeded builders of small quantised models for tests, golden files, fuzz seeds and benchmarks.
// The parameters are random but well scaled (outputs use their range without saturating).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dodont/model_writer.h"
#include "dodont/splitmix64.h"

namespace dodont::testing {

// The tests' generator (dodont/splitmix64.h): seeds give the same models on every platform.
using Rng = SplitMix64;

// A 16x8 MLP policy: obs (s16) and skill (s16) concatenated, hidden layers with relu, tanh output.
struct MlpSpec {
  uint32_t obs = 24, skill = 4;
  std::vector<uint32_t> hidden = {64, 64};
  uint32_t out = 6;
  uint32_t selftest_vectors = 8;
  std::string graph = "policy";
  std::vector<uint32_t> layers16;  // fully connected layers (0 = first) with int16 weights (16x16)
  bool blocked = false;            // the 16x8 layers' weights s8_blocked (format 1.2)
};
void add_mlp_policy(ModelWriter& w, const MlpSpec& spec, uint64_t seed);

// An 8x8 CNN scorer: HWC s8 image, conv layers with relu, fully connected head, sigmoid output.
struct CnnSpec {
  uint32_t height = 16, width = 16, channels = 6;
  std::vector<uint32_t> conv_channels = {8, 16};
  uint32_t kernel = 4, stride = 2, pad = 1;
  std::vector<uint32_t> fc = {32};
  uint32_t selftest_vectors = 4;
  std::string graph = "instruction";
};
void add_cnn_scorer(ModelWriter& w, const CnnSpec& spec, uint64_t seed);

// One graph ("safety") that uses every op of FORMAT.md §7 with both activation dtypes.
void add_every_op(ModelWriter& w, uint64_t seed);

// Finished files of the golden models (tests/golden/).
std::vector<uint8_t> golden_policy_mlp();
std::vector<uint8_t> golden_cnn_scorer();
std::vector<uint8_t> golden_every_op();
std::vector<uint8_t> golden_policy_mixed();  // format 1.1: 16x16 first and last layers
// format 1.2: golden_policy_mlp's weights, s8_blocked, so its per-layer hashes are policy_mlp's
std::vector<uint8_t> golden_policy_blocked();

}  // namespace dodont::testing
