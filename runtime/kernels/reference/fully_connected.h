// Reference fully connected kernels, 16x8, 16x16 and 8x8: the specification every optimised kernel
// equals.
// Float model: y = act(W x + b); integer: y[n] = clamp(requantize(b[n] + sum_k w[n,k] x[k]) + zp).
#pragma once

#include <cstdint>

#include "dodont/model_file.h"
#include "kernels/kernel_params.h"
#include "kernels/reference/requantize.h"

namespace dodont::ref {

// int16 activations (zero point 0), int64 accumulator, weight [n, k] = weight(n, k): every 16x8
// and 16x16 layer is this sum, whatever its weights' dtype and layout.
template <typename Weight>
inline void fully_connected_16(const FullyConnectedParams& p, Weight weight, const int16_t* input,
                               int16_t* output) {
  const int64_t* bias = static_cast<const int64_t*>(p.bias);
  for (uint32_t n = 0; n < p.output_elements; ++n) {
    int64_t acc = bias[n];
    for (uint32_t k = 0; k < p.input_elements; ++k) acc += int64_t{weight(n, k)} * input[k];
    output[n] = static_cast<int16_t>(requantize_clamp(acc, p.multiplier[n], p.shift[n],
                                                      p.output_zero_point, p.act_min, p.act_max));
  }
}

// int16 activations (zero point 0), int8 weights (row-major), int64 accumulator.
inline void fully_connected_16x8(const FullyConnectedParams& p, const int16_t* input,
                                 int16_t* output) {
  const auto weight = [&](uint64_t n, uint64_t k) { return p.weights[n * p.input_elements + k]; };
  fully_connected_16(p, weight, input, output);
}

// The 16x8 kernel on s8_blocked weights: the same sum in the same order, only the weights'
// addresses differ, so a blocked file gives a row-major one's bytes.
inline void fully_connected_16x8_blocked(const FullyConnectedParams& p, const int16_t* input,
                                         int16_t* output) {
  const auto weight = [&](uint64_t n, uint64_t k) {
    return p.weights_blocked[format::blocked_index(n, k, p.input_elements)];
  };
  fully_connected_16(p, weight, input, output);
}

// int16 activations (zero point 0), int16 weights in [-32767, 32767], int64 accumulator. The
// float model is the 16x8 one, y = act(W x + b), with W's per-output-channel scale w_scale[n] =
// max_k |W[n,k]| / 32767 instead of / 127: w[n,k] = round(W[n,k] / w_scale[n]), bias[n] =
// round(b[n] / (x_scale * w_scale[n])), and the real multiplier x_scale * w_scale[n] / y_scale.
// |acc| <= |bias| + 32768 * sum_k |w[n,k]| < 2^47 (loader bound), so the int64 sum is exact.
inline void fully_connected_16x16(const FullyConnectedParams& p, const int16_t* input,
                                  int16_t* output) {
  const auto weight = [&](uint64_t n, uint64_t k) { return p.weights16[n * p.input_elements + k]; };
  fully_connected_16(p, weight, input, output);
}

// int8 activations (input zero point folded into the bias), int8 weights, int32 accumulator.
inline void fully_connected_8x8(const FullyConnectedParams& p, const int8_t* input,
                                int8_t* output) {
  const int32_t* bias = static_cast<const int32_t*>(p.bias);
  for (uint32_t n = 0; n < p.output_elements; ++n) {
    const int8_t* w = p.weights + static_cast<uint64_t>(n) * p.input_elements;
    int32_t acc = bias[n];
    for (uint32_t k = 0; k < p.input_elements; ++k) acc += int32_t{w[k]} * input[k];
    output[n] = static_cast<int8_t>(requantize_clamp(acc, p.multiplier[n], p.shift[n],
                                                     p.output_zero_point, p.act_min, p.act_max));
  }
}

}  // namespace dodont::ref
