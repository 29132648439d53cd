// ONNX out: one float graph of a dodont checkpoint as an ONNX model (opset 14, IR 7, what
// torch 1.13 writes), so users can open our networks in their own tools and run them elsewhere.
// fully_connected -> Gemm (transB 1), conv2d -> Conv (OIHW weights, explicit pads and strides),
// relu / tanh / sigmoid / elu -> Relu / Tanh / Sigmoid / Elu, concat -> Concat (axis 1). Images
// are NCHW in ONNX: an image input is [1, C, H, W], and a dense layer reading an image gets a
// Flatten (axis 1) with its weight columns permuted from dodont's HWC order to CHW, the inverse of
// onnx_import.h. Vectors are [1, N].
#pragma once

#include <string>

#include "dodont/runtime.h"

namespace dodont::exporter {

// Writes graph `graph` of the loaded checkpoint `m` to `path` (atomically), checked with
// onnx::checker first. Fails with one line (an integer graph, a graph ending in an image).
bool export_onnx(const Model& m, const std::string& graph, const std::string& path,
                 std::string* error);

}  // namespace dodont::exporter
