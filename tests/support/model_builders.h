// Seeded builders of small quantised models for tests, golden files, fuzz seeds and benchmarks.
// The parameters are random but well scaled (outputs use their range without saturating).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dodont/model_writer.h"

namespace dodont::testing {

// splitmix64: a tiny portable PRNG, so seeds give the same models on every platform.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // uniform integer in [lo, hi]
  int64_t uniform(int64_t lo, int64_t hi) {
    return lo + static_cast<int64_t>(next() % static_cast<uint64_t>(hi - lo + 1));
  }

 private:
  uint64_t state_;
};

// A 16x8 MLP policy: obs (s16) and skill (s16) concatenated, hidden layers with relu, tanh output.
struct MlpSpec {
  uint32_t obs = 24, skill = 4;
  std::vector<uint32_t> hidden = {64, 64};
  uint32_t out = 6;
  uint32_t selftest_vectors = 8;
  std::string graph = "policy";
  std::vector<uint32_t> layers16;  // fully connected layers (0 = first) with int16 weights (16x16)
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

}  // namespace dodont::testing
