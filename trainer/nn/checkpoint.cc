// Writes a Sequential as a float graph of the model file and reads it back.
#include "nn/checkpoint.h"

#include <array>
#include <cstring>
#include <vector>

#include "nn/conv2d.h"
#include "nn/linear.h"

namespace dodont::nn {
namespace {

using format::DType;
using format::OpType;

uint32_t u32(Index v) {
  return static_cast<uint32_t>(v);
}

bool activation_op(const std::string& kind, OpType* op) {
  if (kind == "relu")
    *op = OpType::kRelu;
  else if (kind == "tanh")
    *op = OpType::kTanh;
  else if (kind == "elu")
    *op = OpType::kElu;
  else if (kind == "sigmoid")
    *op = OpType::kSigmoid;
  else
    return false;
  return true;
}

}  // namespace

bool write_sequential(ModelWriter& w, const std::string& graph, const Sequential& net,
                      std::string* error) {
  if (net.size() == 0) {
    *error = "write_sequential: network '" + graph + "' has no layers";
    return false;
  }
  const uint32_t g = w.add_graph(graph, /*is_float=*/true);
  // The graph input's dims: an image for a CNN, a vector otherwise.
  std::array<uint32_t, 3> dims;
  if (std::string(net.layer(0).kind()) == "conv2d") {
    const Conv2dSpec& s = static_cast<const Conv2d&>(net.layer(0)).spec();
    dims = {u32(s.height), u32(s.width), u32(s.in_channels)};
  } else if (net.in_features() > 0) {
    dims = {1, 1, u32(net.in_features())};
  } else {
    *error = "write_sequential: network '" + graph + "' has no layer with a fixed input size";
    return false;
  }
  const uint32_t input = w.add_value(g, DType::kF32, dims);
  uint32_t x = input;
  int fc = 0, conv = 0;
  for (size_t i = 0; i < net.size(); ++i) {
    const Layer& l = net.layer(i);
    const std::string kind = l.kind();
    OpSpec op{};
    op.inputs = {x};
    if (kind == "linear") {
      const Linear& lin = static_cast<const Linear&>(l);
      const std::string name = graph + "/fc" + std::to_string(fc++);
      op.op = OpType::kFullyConnected;
      op.tensors[format::kSlotWeights] =
          w.add_tensor(name + ".weight", DType::kF32,
                       {u32(lin.out_features()), u32(lin.in_features())}, lin.weight.data());
      op.tensors[format::kSlotBias] =
          w.add_tensor(name + ".bias", DType::kF32, {u32(lin.out_features())}, lin.bias.data());
      dims = {1, 1, u32(lin.out_features())};
    } else if (kind == "conv2d") {
      const Conv2d& c = static_cast<const Conv2d&>(l);
      const Conv2dSpec& s = c.spec();
      const std::string name = graph + "/conv" + std::to_string(conv++);
      if (s.stride > 255 || s.padding > 255) {
        *error = "write_sequential: " + name + " stride or padding above 255";
        return false;
      }
      op.op = OpType::kConv2d;
      op.tensors[format::kSlotWeights] = w.add_tensor(
          name + ".weight", DType::kF32,
          {u32(s.out_channels), u32(s.kernel), u32(s.kernel), u32(s.in_channels)}, c.weight.data());
      op.tensors[format::kSlotBias] =
          w.add_tensor(name + ".bias", DType::kF32, {u32(s.out_channels)}, c.bias.data());
      op.stride_h = op.stride_w = static_cast<uint8_t>(s.stride);
      op.pad_h = op.pad_w = static_cast<uint8_t>(s.padding);
      dims = {u32(c.out_height()), u32(c.out_width()), u32(s.out_channels)};
    } else if (!activation_op(kind, &op.op)) {
      *error = "write_sequential: layer " + std::to_string(i) + " of '" + graph + "' is a " + kind +
               ", which the model file has no op for";
      return false;
    }
    op.output = w.add_value(g, DType::kF32, dims);
    w.add_op(g, op);
    x = op.output;
  }
  w.set_graph_io(g, {input}, {x});
  return true;
}

bool read_sequential(const Model& m, const std::string& graph, Sequential* out,
                     std::string* error) {
  const uint32_t gi = model_find_graph(m, graph.c_str());
  if (gi == format::kNone) {
    *error = "read_sequential: the model has no graph '" + graph + "'";
    return false;
  }
  const GraphView g = model_graph(m, gi);
  if (!(g.flags & format::kGraphFlagFloat)) {
    *error = "read_sequential: graph '" + graph + "' is an integer graph, not a float checkpoint";
    return false;
  }
  if (g.input_count != 1 || g.output_count != 1) {
    *error = "read_sequential: graph '" + graph + "' has " + std::to_string(g.input_count) +
             " inputs and " + std::to_string(g.output_count) + " outputs; a network has one each";
    return false;
  }
  Sequential net;
  uint32_t x = g.inputs[0];
  for (uint32_t k = 0; k < g.op_count; ++k) {
    const OpView o = model_op(m, g.first_op + k);
    const std::string where = "read_sequential: graph '" + graph + "' op " + std::to_string(k);
    if (o.input_count != 1 || o.inputs[0] != x) {
      *error = where + " does not read the previous op's output (not a chain)";
      return false;
    }
    const ValueView in = model_value(m, x);
    switch (static_cast<OpType>(o.op)) {
      case OpType::kFullyConnected: {
        const TensorView wt = model_tensor(m, o.tensors[format::kSlotWeights]);
        const TensorView bt = model_tensor(m, o.tensors[format::kSlotBias]);
        Linear& l =
            net.emplace<Linear>(static_cast<Index>(wt.dims[1]), static_cast<Index>(wt.dims[0]));
        std::memcpy(l.weight.data(), wt.data, wt.bytes);
        std::memcpy(l.bias.data(), bt.data, bt.bytes);
        break;
      }
      case OpType::kConv2d: {
        const TensorView wt = model_tensor(m, o.tensors[format::kSlotWeights]);
        const TensorView bt = model_tensor(m, o.tensors[format::kSlotBias]);
        if (wt.dims[1] != wt.dims[2] || o.stride_h != o.stride_w || o.pad_h != o.pad_w) {
          *error = where + ": conv2d with a rectangular kernel, stride or padding";
          return false;
        }
        Conv2dSpec s;
        s.height = in.dims[0];
        s.width = in.dims[1];
        s.in_channels = in.dims[2];
        s.out_channels = wt.dims[0];
        s.kernel = wt.dims[1];
        s.stride = o.stride_h;
        s.padding = o.pad_h;
        Conv2d& c = net.emplace<Conv2d>(s);
        std::memcpy(c.weight.data(), wt.data, wt.bytes);
        std::memcpy(c.bias.data(), bt.data, bt.bytes);
        break;
      }
      case OpType::kRelu:
        net.emplace<Relu>();
        break;
      case OpType::kTanh:
        net.emplace<Tanh>();
        break;
      case OpType::kElu:
        net.emplace<Elu>();
        break;
      case OpType::kSigmoid:
        net.emplace<Sigmoid>();
        break;
      default:
        *error = where + " is " + format::op_name(o.op) + ", which Sequential cannot represent";
        return false;
    }
    x = o.output;
  }
  if (x != g.outputs[0]) {
    *error = "read_sequential: graph '" + graph + "' output is not the last op's output";
    return false;
  }
  *out = std::move(net);
  return true;
}

}  // namespace dodont::nn
