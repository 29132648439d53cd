// The NN library's random numbers: dodont::SplitMix64 (dodont/splitmix64.h), so the same seed
// gives the same bits on every platform and standard library, unlike std::normal_distribution,
// with the float transforms the layers, initialisers and samplers have always drawn.
#pragma once

#include <cstdint>

#include "dodont/splitmix64.h"

namespace dodont::nn {

class Rng {
 public:
  explicit Rng(uint64_t seed) : gen_(seed) {}

  uint64_t next_u64() { return gen_.next(); }
  // Uniform in [0, 1) with 53 random bits.
  double uniform01() { return gen_.uniform01(); }
  // Uniform in [lo, hi).
  float uniform(float lo, float hi) {
    return static_cast<float>(lo + (static_cast<double>(hi) - lo) * uniform01());
  }
  // Standard normal: the generator's Box-Muller in double, rounded to float.
  float normal() { return static_cast<float>(gen_.normal()); }
  // Uniform integer in [0, n), n >= 1 (modulo bias below 2^-40 for n < 2^24).
  uint64_t below(uint64_t n) { return gen_.below(n); }
  // The whole state: Rng(state()) continues this stream (checkpoints).
  uint64_t state() const { return gen_.state(); }

 private:
  SplitMix64 gen_;
};

}  // namespace dodont::nn
