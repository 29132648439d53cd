// Post-training quantisation of one float graph into an integer graph (models/FORMAT.md §7 and
// docs/ARCHITECTURE.md §4): MLPs to 16x8, graphs with convolutions to 8x8.
//
//   16x8: int16 symmetric activations, one scale per value. (Per-element input scales folded into
//         the next layer's weights look free but are not: with per-row weight scales, the columns
//         of small-scale inputs get few weight levels while their integers use the full range, so
//         the rounding of those weights dominates the error. 16 bits give small inputs enough
//         levels.) Concat inputs share one scale: graph inputs take it directly, others are
//         requantized.
//   8x8:  int8 asymmetric activations, one (scale, zero point) per value; the input zero point is
//   folded
//         into the bias; concat inputs are requantized to the output's quantisation.
//   16x16: a fully connected layer of a 16x8 graph may take int16 weights instead (symmetric per
//         output channel, [-32767, 32767]), with the same activations and int64 accumulator:
//         258 times finer weights for twice the weight bytes (export.h chooses which layers).
//   Ranges (16x8): a graph input read only by a diagonal layer (the observation normaliser) has one
//         scale per element; a value read only by a tanh / sigmoid stops at its saturation.
// Weights: int8 symmetric per output channel. Scales come from calibration ranges: |x| max (or a
// percentile of |x|) for 16x8, [min, max] with 0 included for 8x8.
#pragma once

#include <cstdint>
#include <set>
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
  // Fully connected layers of 16x8 graphs that take int16 weights (16x16), by layer name: the
  // weight tensor's name without ".weight", e.g. "policy/fc0".
  std::set<std::string> weights16;
  // > 0 (8x8 graphs): the graph inputs take the range [0, input_hi] instead of the calibrated
  // one. The instruction network's pixels (byte / 255): input_hi = 1 gives every byte its own
  // code (scale 1/255, zero point -128), so bright pixels never saturate and nothing rounds.
  double input_hi = 0;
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
  uint32_t int_graph = 0;               // graph index in the writer
  std::vector<ValueQuant> quant;        // per float value (graph-local)
  std::vector<uint32_t> int_value;      // float value -> integer graph-local value
  std::vector<std::string> layer_name;  // per float value: "op3 fully_connected"
  std::vector<uint32_t> compare_to;     // per float value: the float value its integer twin
                                        // equals (a relu's output when the relu is fused)
  // Per float value written by a weighted op: its layer name ("policy/fc0"), its precision
  // ("16x8", "16x16" or "8x8") and its weight count; empty / 0 for other values.
  std::vector<std::string> weighted_layer, precision;
  std::vector<uint64_t> weight_count;
  // Per float value: > 0 when its range stops at a tanh / sigmoid reader's saturation (its integer
  // twin then equals the float value clamped to [-clip, clip]); 0 otherwise.
  std::vector<double> clip;
};

// The weighted layers of float graph `fg` that could take 16x16 (fully connected layers of a
// graph without convolutions), in op order, as the names QuantizeOptions::weights16 takes.
std::vector<std::string> fc_layer_names(const FloatGraph& fg);

// Quantises float graph `fg` into `w` using `calib` rows to fix the ranges. The first rows
// (calibration) set the ranges; `selftest_rows` become the file's self-test vectors.
bool quantize_graph(FloatGraph& fg, const InputRows& calib, const InputRows& selftest_rows,
                    const QuantizeOptions& options, ModelWriter& w, QuantizedGraph* out,
                    std::string* error);

// Quantises real inputs for integer graph input `i` (clamped to the dtype's range).
std::vector<uint8_t> quantize_inputs(const QuantizedGraph& q, const FloatGraph& fg, uint32_t i,
                                     const std::vector<double>& x);

}  // namespace dodont::exporter
