// Prototype of a pre-packed 16x8 weight layout (a proposed model-format change), timed in the
// bench.
#pragma once

#include <cstdint>
#include <functional>

namespace dodont::bench {

using TimeFn = std::function<double(const std::function<void()>&)>;

struct PackedFcResult {
  double row_major_us;  // the runtime's fastest kernel set on today's row-major weights
  double packed_us;     // the prototype on channel-in-lane packed weights
  bool equal;           // the prototype's outputs equal the reference's
};

// One K x N 16x8 layer (K % 4 == 0, N % 128 == 0, K <= 8192) with random weights; false when the
// shape or the CPU (AVX-512 VNNI) does not suit the prototype.
bool packed_fc_prototype(uint32_t k, uint32_t n, const TimeFn& time_us, PackedFcResult* out);

}  // namespace dodont::bench
