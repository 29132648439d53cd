// The runner's view of one integer graph's inputs and outputs: their quantisation records
// (<graph>.<io><i>.scale / .zero_point, read at configure time) and the s16/s8 reads and codes
// the stages share at step time.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "dodont/runtime.h"

namespace dodont::runner {

// One graph input's or output's quantisation, one entry per element: real = (code - zp) * scale.
struct Quant {
  std::vector<double> scale, zero_point;
};

// <graph>.<io><i>.scale / .zero_point with one entry per element of a value of `elements`;
// refuses non-positive or non-finite scales and zero points outside +-65536. On failure *error
// is one line naming the key.
bool get_quant(const Model& m, const char* graph, const char* io, uint32_t i, uint64_t elements,
               Quant* q, std::string* error);

// Element e of output 0 of `graph` (s16 or s8) as an integer.
int32_t read_output(const Model& m, const State& s, uint32_t graph, uint32_t e);

// Input i of `graph` as s16 codes (the runner's graphs take s16 inputs only).
inline int16_t* input_s16(const Model& m, State& s, uint32_t graph, uint32_t i) {
  return static_cast<int16_t*>(graph_input(m, s, graph, i));
}

inline int16_t sat16(int64_t v) {
  return static_cast<int16_t>(std::clamp<int64_t>(v, INT16_MIN, INT16_MAX));
}

// A real value (finite) as the code of an s16 input element: round(v / scale) + zp, saturated.
inline int16_t quantize_s16(double v, double scale, double zero_point) {
  return sat16(
      static_cast<int64_t>(std::clamp(std::round(v / scale) + zero_point, -40000.0, 40000.0)));
}

}  // namespace dodont::runner
