// ONNX in: an MLP or CNN exported from PyTorch (`torch.onnx.export`) becomes one float graph of a
// dodont checkpoint, which `dodont-export quantize` then treats like the trainer's; and NumPy .npy
// arrays as calibration rows. What is accepted (the ops torch 1.13 emits for these layers):
//   Gemm (transA 0, any transB, alpha, beta), MatMul with an initializer [in, out] (+ Add of a
//   1-D initializer, either operand order), Add / Sub / Mul / Div of a vector by constants (an
//   observation normaliser: one diagonal layer), Relu, Tanh, Sigmoid, Elu (alpha 1), Concat (last
//   axis), Conv (2-D, group 1, dilation 1, symmetric padding), Flatten (axis 1) and Reshape to
//   [1, -1] / [-1, N] in front of a dense layer, Identity and Dropout (eval: pass-through).
// Layouts: ONNX images are NCHW with OIHW weights, dodont's are HWC with [Cout, KH, KW, Cin]; the
// importer permutes the conv weights, and the columns of the dense layer after a Flatten, so the
// graph computes the same numbers on HWC input. A batch dimension (fixed 1 or symbolic) is dropped.
// Anything else is one error line naming the node (or the input) and what it has.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dodont/runtime.h"
#include "export/calibration.h"

namespace dodont::exporter {

// What the import found: the graph's inputs in order, as dodont dims (1 x 1 x N or H x W x C),
// and whether each came from an NCHW image (its calibration rows need the same permutation).
struct OnnxInputs {
  std::vector<std::array<uint32_t, 3>> dims;
  std::vector<bool> image;
};

// Reads `path` (checked with onnx::checker first) and writes a float checkpoint holding graph
// `graph` (one of policy, phi, safety, instruction, controller). Fails with one line.
// metadata_from, when given, is a loaded checkpoint whose metadata (e.g. the runner.* keys of
// `dodont-train layout`) is copied in, all but dodont.kind and dodont.producer.
bool import_onnx(const std::string& path, const std::string& graph,
                 std::vector<uint8_t>* checkpoint, OnnxInputs* inputs, std::string* error,
                 const Model* metadata_from = nullptr);

// A .npy array (little-endian f4 or f8, C order) of shape (rows, ...): one row per calibration
// sample of graph input `input`. Rows of an image input, (rows, C, H, W) or (rows, C*H*W) in
// NCHW order, are permuted to HWC. Appends to set->graphs[graph]; fails with one line.
bool read_npy_rows(const std::string& path, const std::string& graph, uint32_t input,
                   const OnnxInputs& inputs, CalibrationSet* set, std::string* error);

}  // namespace dodont::exporter
