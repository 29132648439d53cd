// Float checkpoints of networks in the model file (models/FORMAT.md): a Sequential becomes one
// float graph of fully_connected / conv2d / relu / tanh / elu / sigmoid ops, and back.
#pragma once

#include <string>

#include "dodont/model_writer.h"
#include "dodont/runtime.h"
#include "nn/sequential.h"

namespace dodont::nn {

// Adds `net` to `w` as float graph `graph` with tensors "<graph>/fc0.weight" [N, K] (row-major),
// "<graph>/fc0.bias" [N], "<graph>/conv0.weight" [Cout, KH, KW, Cin], ... The graph input is
// 1 x 1 x K for an MLP and H x W x C when the first layer is a Conv2d. Returns false with a
// one-line message for a layer kind the format has no op for (or an empty network).
bool write_sequential(ModelWriter& w, const std::string& graph, const Sequential& net,
                      std::string* error);

// Rebuilds the network stored as float graph `graph` of a loaded model (which model_load() has
// validated): shapes and weights come from the file. Returns false with a one-line message when the
// graph is absent, integer, not a single chain, or uses an op or geometry Sequential cannot
// represent (rectangular kernels or strides, concat).
bool read_sequential(const Model& m, const std::string& graph, Sequential* out, std::string* error);

}  // namespace dodont::nn
