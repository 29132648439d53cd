// A checkpoint's float graph as an ONNX model (see onnx_export.h).
#include "export/onnx_export.h"

#include <algorithm>
#include <vector>

#include "dodont/model_writer.h"
#include "export/onnx_checker.h"

namespace dodont::exporter {

using namespace format;

namespace {

std::string name_of(uint32_t value) {
  std::string s = "v";
  return s.append(std::to_string(value));
}

void add_initializer(onnx::GraphProto* g, const std::string& name, const std::vector<int64_t>& dims,
                     const std::vector<float>& data) {
  onnx::TensorProto* t = g->add_initializer();
  t->set_name(name);
  t->set_data_type(onnx::TensorProto::FLOAT);
  for (int64_t d : dims) t->add_dims(d);
  t->set_raw_data(std::string(reinterpret_cast<const char*>(data.data()), data.size() * 4));
}

void set_shape(onnx::ValueInfoProto* v, const std::string& name, const std::vector<int64_t>& dims) {
  v->set_name(name);
  onnx::TypeProto_Tensor* t = v->mutable_type()->mutable_tensor_type();
  t->set_elem_type(onnx::TensorProto::FLOAT);
  for (int64_t d : dims) t->mutable_shape()->add_dim()->set_dim_value(d);
}

onnx::NodeProto* add_node(onnx::GraphProto* g, const std::string& op,
                          const std::vector<std::string>& in, const std::string& out) {
  onnx::NodeProto* n = g->add_node();
  n->set_op_type(op);
  std::string name = "/";  // appended piece by piece: GCC 12's -Wrestrict misfires on "/" + op
  name.append(op).append("_").append(std::to_string(g->node_size()));
  n->set_name(name);
  for (const std::string& s : in) n->add_input(s);
  n->add_output(out);
  return n;
}

void add_ints(onnx::NodeProto* n, const char* name, const std::vector<int64_t>& v) {
  onnx::AttributeProto* a = n->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INTS);
  for (int64_t x : v) a->add_ints(x);
}

void add_int(onnx::NodeProto* n, const char* name, int64_t v) {
  onnx::AttributeProto* a = n->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INT);
  a->set_i(v);
}

std::vector<float> floats(const Model& m, uint32_t tensor) {
  const TensorView t = model_tensor(m, tensor);
  const float* p = static_cast<const float*>(t.data);
  uint64_t n = 1;
  for (uint32_t k = 0; k < t.rank; ++k) n *= t.dims[k];
  return std::vector<float>(p, p + n);
}

}  // namespace

bool export_onnx(const Model& m, const std::string& graph, const std::string& path,
                 std::string* error) {
  const uint32_t gi = model_find_graph(m, graph.c_str());
  if (gi == kNone) {
    *error = "the checkpoint has no graph '" + graph + "'";
    return false;
  }
  const GraphView gv = model_graph(m, gi);
  if ((gv.flags & kGraphFlagFloat) == 0) {
    *error = "graph '" + graph + "' is an integer graph (export a float checkpoint)";
    return false;
  }
  onnx::ModelProto model;
  model.set_ir_version(7);
  model.set_producer_name("dodont-export");
  model.add_opset_import()->set_version(14);
  onnx::GraphProto* g = model.mutable_graph();
  g->set_name(graph);
  // Which values are images (H x W x C with H*W > 1, or a convolution's output, and what
  // elementwise ops make of them): ONNX holds those NCHW.
  std::vector<bool> image(gv.value_count, false);
  const auto local = [&](uint32_t v) { return v - gv.first_value; };
  for (uint32_t k = 0; k < gv.input_count; ++k) {
    const ValueView v = model_value(m, gv.inputs[k]);
    image[local(gv.inputs[k])] = uint64_t{v.dims[0]} * v.dims[1] > 1;
    const std::string name = "input" + std::to_string(k);
    if (image[local(gv.inputs[k])]) {
      set_shape(g->add_input(), name, {1, v.dims[2], v.dims[0], v.dims[1]});
    } else {
      set_shape(g->add_input(), name, {1, static_cast<int64_t>(v.elements)});
    }
    add_node(g, "Identity", {name}, name_of(gv.inputs[k]));
  }
  for (uint32_t k = 0; k < gv.op_count; ++k) {
    const OpView o = model_op(m, gv.first_op + k);
    const std::string out = name_of(o.output), prefix = graph + "/op" + std::to_string(k);
    const ValueView in = model_value(m, o.inputs[0]);
    switch (static_cast<OpType>(o.op)) {
      case OpType::kFullyConnected: {
        std::vector<float> w = floats(m, o.tensors[kSlotWeights]);
        const std::vector<float> b = floats(m, o.tensors[kSlotBias]);
        const int64_t rows = static_cast<int64_t>(b.size()),
                      cols = static_cast<int64_t>(in.elements);
        std::string x = name_of(o.inputs[0]);
        if (image[local(o.inputs[0])]) {  // HWC columns -> the CHW order of ONNX's Flatten
          const uint64_t hw = uint64_t{in.dims[0]} * in.dims[1], c = in.dims[2];
          std::vector<float> p(w.size());
          for (int64_t r = 0; r < rows; ++r) {
            for (uint64_t e = 0; e < hw * c; ++e) {
              p[r * cols + (e % c) * hw + e / c] = w[r * cols + e];
            }
          }
          w = std::move(p);
          const std::string flat = std::string(x).append("_flat");
          add_int(add_node(g, "Flatten", {x}, flat), "axis", 1);
          x = flat;
        }
        add_initializer(g, prefix + ".weight", {rows, cols}, w);
        add_initializer(g, prefix + ".bias", {rows}, b);
        add_int(add_node(g, "Gemm", {x, prefix + ".weight", prefix + ".bias"}, out), "transB", 1);
        break;
      }
      case OpType::kConv2d: {
        const TensorView wt = model_tensor(m, o.tensors[kSlotWeights]);
        const std::vector<float> w = floats(m, o.tensors[kSlotWeights]);
        const uint32_t co = wt.dims[0], kh = wt.dims[1], kw = wt.dims[2], ci = wt.dims[3];
        std::vector<float> oihw(w.size());
        for (uint32_t oc = 0; oc < co; ++oc) {
          for (uint32_t y = 0; y < kh; ++y) {
            for (uint32_t xx = 0; xx < kw; ++xx) {
              for (uint32_t c = 0; c < ci; ++c) {
                oihw[((uint64_t{oc} * ci + c) * kh + y) * kw + xx] =
                    w[((uint64_t{oc} * kh + y) * kw + xx) * ci + c];
              }
            }
          }
        }
        add_initializer(g, prefix + ".weight", {co, ci, kh, kw}, oihw);
        add_initializer(g, prefix + ".bias", {co}, floats(m, o.tensors[kSlotBias]));
        onnx::NodeProto* n =
            add_node(g, "Conv", {name_of(o.inputs[0]), prefix + ".weight", prefix + ".bias"}, out);
        add_ints(n, "kernel_shape", {kh, kw});
        add_ints(n, "strides", {o.stride_h, o.stride_w});
        add_ints(n, "pads", {o.pad_h, o.pad_w, o.pad_h, o.pad_w});
        image[local(o.output)] = true;
        break;
      }
      case OpType::kRelu:
      case OpType::kTanh:
      case OpType::kSigmoid:
      case OpType::kElu: {
        static const char* kNames[] = {"", "", "", "Relu", "Tanh", "Sigmoid", "Elu"};
        add_node(g, kNames[o.op], {name_of(o.inputs[0])}, out);
        image[local(o.output)] = image[local(o.inputs[0])];
        break;
      }
      case OpType::kConcat: {
        std::vector<std::string> ins;
        for (uint32_t i = 0; i < o.input_count; ++i) {
          if (image[local(o.inputs[i])]) {
            *error = "graph '" + graph + "' op " + std::to_string(k) + ": a concat of images";
            return false;
          }
          ins.push_back(name_of(o.inputs[i]));
        }
        add_int(add_node(g, "Concat", ins, out), "axis", 1);
        break;
      }
      case OpType::kRequantize:
        *error = "graph '" + graph + "' op " + std::to_string(k) + ": requantize in a float graph";
        return false;
    }
  }
  for (uint32_t k = 0; k < gv.output_count; ++k) {
    const ValueView v = model_value(m, gv.outputs[k]);
    if (image[local(gv.outputs[k])]) {
      *error = "graph '" + graph + "' ends in an image";
      return false;
    }
    const std::string name = "output" + std::to_string(k);
    add_node(g, "Identity", {name_of(gv.outputs[k])}, name);
    set_shape(g->add_output(), name, {1, static_cast<int64_t>(v.elements)});
  }
  if (const std::string what = onnx_checker_complaint(model); !what.empty()) {
    *error = "the ONNX checker refuses the exported model: " + what;
    return false;
  }
  std::string bytes;
  if (!model.SerializeToString(&bytes)) {
    *error = "the ONNX model does not serialise";
    return false;
  }
  return write_file_atomic(path, std::vector<uint8_t>(bytes.begin(), bytes.end()), error);
}

}  // namespace dodont::exporter
