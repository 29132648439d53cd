// splitmix64 (Steele, Lea and Flood, 2014): the one seeded generator of the trainer's networks,
// the exporter's synthetic models, the test models and the kernel-equivalence cases. Its own
// integer and Box-Muller transforms (not std:: distributions, which the standard leaves open) make
// a seed give the same bits on every compiler, standard library and target, so checkpoints, golden
// files and testdata stay reproducible. Header-only and host-side: in runtime/ because every
// folder may depend on it (tests/golden/check builds for ARM with the runtime alone), while the
// runtime library itself never includes it.
#pragma once

#include <cmath>
#include <cstdint>

namespace dodont {

class SplitMix64 {
 public:
  explicit constexpr SplitMix64(uint64_t seed) : state_(seed) {}

  constexpr uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Integer in [0, n), n >= 1 (modulo bias below 2^-40 for n < 2^24).
  constexpr uint64_t below(uint64_t n) { return next() % n; }
  // Integer in [lo, hi].
  constexpr int64_t uniform(int64_t lo, int64_t hi) {
    return lo + static_cast<int64_t>(below(static_cast<uint64_t>(hi - lo + 1)));
  }
  // Uniform in [0, 1) with 53 random bits.
  double uniform01() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  // Standard normal, Box-Muller in double; the second variate is discarded to keep no state.
  double normal() {
    const double u1 = 1.0 - uniform01();  // (0, 1]: log stays finite
    const double u2 = uniform01();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  // The whole state: SplitMix64(state()) continues this stream (checkpoints).
  constexpr uint64_t state() const { return state_; }

 private:
  uint64_t state_;
};

}  // namespace dodont
