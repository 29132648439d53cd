// Post-training quantisation of one float graph into an integer graph (models/FORMAT.md §7 and
// docs/ARCHITECTURE.md §4): MLPs to 16x8, graphs with convolutions to 8x8.
//
//   16x8: int16 symmetric activations, one scale per value. (Per-element input scales folded into
//         the next layer's weights look free but are not: with per-row weight scales, the columns of
//         small-scale inputs get few weight levels while their integers use the full range, so the
//         rounding of those weights dominates the error. 16 bits give small inputs enough levels.)
//         Concat inputs share one scale: graph inputs take it directly, others are requantized.
//   8x8:  int8 asymmetric activations, one (scale, zero point) per value; the input zero point is folded
//         into the bias; concat inputs are requantized to the output's quantisation.
// Weights: int8 symmetric per output channel. Scales come from calibration ranges: |x| max (or a
// percentile of |x|) for 16x8, [min, max] with 0 included for 8x8.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dodont/model_writer.h"
#include "dodont/runtime.h"
#include "export/calibration.h"
#include "export/float_graph.h"

namespace dodont::exporter {

struct QuantizeOptions {
  double percentile = 100.0;  // of |x| (16x8) or of x at both ends (8x8); 100 = min/max
  // 16x8: scales cover this multiple of the calibrated magnitude, so states a little beyond the
  // calibration rollouts do not clip; 16 bits leave resolution to spare (8x8 uses the range as is)
  double headroom = 1.5;
  uint32_t selftest_vectors = 16;
};

// The quantisation of one value: real = (q - zero_point[e]) * scale[e] per element e.
struct ValueQuant {
  std::vector<double> scale;
  std::vector<int32_t> zero_point;
};

// What the exporter decided for one graph, kept for the accuracy report and the metadata.
struct QuantizedGraph {
  std::string name;
  bool is16 = true;
  uint32_t int_graph = 0;                 // graph index in the writer
  std::vector<ValueQuant> quant;          // per float value (graph-local)
  std::vector<uint32_t> int_value;        // float value -> integer graph-local value
  std::vector<std::string> layer_name;    // per float value: "op3 fully_connected"
  std::vector<uint32_t> compare_to;       // per float value: the float value its integer twin
                                          // equals (a relu's output when the relu is fused)
};

// Quantises float graph `fg` into `w` using `calib` rows to fix the ranges. The first rows
// (calibration) set the ranges; `selftest_rows` become the file's self-test vectors.
bool quantize_graph(FloatGraph& fg, const InputRows& calib, const InputRows& selftest_rows,
                    const QuantizeOptions& options, ModelWriter& w, QuantizedGraph* out,
                    std::string* error);

// Quantises real inputs for integer graph input `i` (clamped to the dtype's range).
std::vector<uint8_t> quantize_inputs(const QuantizedGraph& q, const FloatGraph& fg, uint32_t i,
                                     const std::vector<double>& x);

}  // namespace dodont::exporter
