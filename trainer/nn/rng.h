// The NN library's own PRNG (splitmix64): the same seed gives the same bits on every platform and
// standard library, unlike std::normal_distribution.
#pragma once

#include <cmath>
#include <cstdint>

namespace dodont::nn {

class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}

  uint64_t next_u64() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1) with 53 random bits.
  double uniform01() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi).
  float uniform(float lo, float hi) {
    return static_cast<float>(lo + (static_cast<double>(hi) - lo) * uniform01());
  }
  // Standard normal (Box-Muller in double; the second variate is discarded to keep no state).
  float normal() {
    const double u1 = 1.0 - uniform01();  // (0, 1]: log stays finite
    const double u2 = uniform01();
    return static_cast<float>(std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2));
  }
  // Uniform integer in [0, n), n >= 1 (modulo bias below 2^-40 for n < 2^24).
  uint64_t below(uint64_t n) { return next_u64() % n; }
  // The whole state: Rng(state()) continues this stream (checkpoints).
  uint64_t state() const { return state_; }

 private:
  uint64_t state_;
};

}  // namespace dodont::nn
