// Parameters of the kernels, decoded once from a validated op record. Plain structs; pointers
// point into the model file.
#pragma once

#include <cstdint>

namespace dodont {

struct FullyConnectedParams {
  uint32_t input_elements;   // K
  uint32_t output_elements;  // N
  const int8_t* weights;     // row-major weights (N x K), in [-127, 127] (16x8, 8x8)
  const int16_t* weights16;  // row-major weights (N x K), in [-32767, 32767] (16x16)
  // s8_blocked weights (16x8, format 1.2): [N/16][K/4][16][4] rounded up, zero padded, in
  // [-127, 127]; element [n, k] at format::blocked_index(n, k, K)
  const int8_t* weights_blocked;
  const void* bias;           // int64_t (16x8, 16x16) or int32_t (8x8) (N x 1), input zp folded in
  const int32_t* multiplier;  // per-channel multiplier m in [2^30, 2^31) (N x 1)
  const int32_t* shift;       // per-channel right shift s in [30, 62] (N x 1)
  int32_t output_zero_point;
  int32_t act_min, act_max;  // output clamp
};

struct Conv2dParams {
  uint32_t in_h, in_w, in_c;     // input HWC
  uint32_t out_h, out_w, out_c;  // output HWC
  uint32_t kernel_h, kernel_w;
  uint32_t stride_h, stride_w;
  uint32_t pad_h, pad_w;  // symmetric padding: taps outside read the input zero point
  int32_t input_zero_point;
  const int8_t* weights;      // OHWI weights (out_c x kernel_h x kernel_w x in_c)
  const int32_t* bias;        // (out_c x 1), input zero point folded in
  const int32_t* multiplier;  // (out_c x 1)
  const int32_t* shift;       // (out_c x 1)
  int32_t output_zero_point;
  int32_t act_min, act_max;
};

}  // namespace dodont
