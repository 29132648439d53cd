// Float evaluation of checkpoint graphs, in double (see float_graph.h).
#include "export/float_graph.h"

#include <cmath>
#include <cstring>

namespace dodont::exporter {

using namespace format;

std::vector<double> tensor_as_double(const Model& m, uint32_t tensor) {
  const TensorView t = model_tensor(m, tensor);
  std::vector<double> out(t.elements);
  for (uint64_t i = 0; i < t.elements; ++i) {
    switch (static_cast<DType>(t.dtype)) {
      case DType::kF32:
        out[i] = static_cast<const float*>(t.data)[i];
        break;
      case DType::kS8:
        out[i] = static_cast<const int8_t*>(t.data)[i];
        break;
      case DType::kS8Blocked:  // the [N, K] matrix in row-major order
        out[i] = static_cast<const int8_t*>(
            t.data)[blocked_index(i / t.dims[1], i % t.dims[1], t.dims[1])];
        break;
      case DType::kS16:
        out[i] = static_cast<const int16_t*>(t.data)[i];
        break;
      case DType::kS32:
        out[i] = static_cast<const int32_t*>(t.data)[i];
        break;
      case DType::kS64:
        out[i] = static_cast<double>(static_cast<const int64_t*>(t.data)[i]);
        break;
    }
  }
  return out;
}

bool FloatGraph::init(const Model& m, uint32_t graph, std::string* error) {
  m_ = &m;
  index_ = graph;
  g_ = model_graph(m, graph);
  if (!(g_.flags & kGraphFlagFloat)) {
    *error = std::string("graph '") + g_.name + "' is already an integer graph";
    return false;
  }
  values_.assign(g_.value_count, {});
  for (uint32_t v = 0; v < g_.value_count; ++v)
    values_[v].assign(model_value(m, g_.first_value + v).elements, 0.0);
  return true;
}

void FloatGraph::run(const std::vector<std::vector<double>>& inputs) {
  const Model& m = *m_;
  for (uint32_t i = 0; i < g_.input_count; ++i) values_[g_.inputs[i] - g_.first_value] = inputs[i];
  for (uint32_t k = 0; k < g_.op_count; ++k) {
    const OpView o = model_op(m, g_.first_op + k);
    const std::vector<double>& x = values_[o.inputs[0] - g_.first_value];
    std::vector<double>& y = values_[o.output - g_.first_value];
    switch (static_cast<OpType>(o.op)) {
      case OpType::kFullyConnected: {
        const TensorView w = model_tensor(m, o.tensors[kSlotWeights]);
        const float* wd = static_cast<const float*>(w.data);
        const float* b = static_cast<const float*>(model_tensor(m, o.tensors[kSlotBias]).data);
        const uint64_t n = w.dims[0], kk = w.dims[1];
        for (uint64_t r = 0; r < n; ++r) {
          double acc = b[r];
          for (uint64_t c = 0; c < kk; ++c) acc += static_cast<double>(wd[r * kk + c]) * x[c];
          y[r] = acc;
        }
        break;
      }
      case OpType::kConv2d: {
        const ValueView in = model_value(m, o.inputs[0]);
        const ValueView out = model_value(m, o.output);
        const TensorView w = model_tensor(m, o.tensors[kSlotWeights]);
        const float* wd = static_cast<const float*>(w.data);
        const float* b = static_cast<const float*>(model_tensor(m, o.tensors[kSlotBias]).data);
        const int64_t kh = w.dims[1], kw = w.dims[2], ci = w.dims[3];
        for (int64_t oy = 0; oy < out.dims[0]; ++oy) {
          for (int64_t ox = 0; ox < out.dims[1]; ++ox) {
            for (int64_t oc = 0; oc < out.dims[2]; ++oc) {
              double acc = b[oc];
              for (int64_t ky = 0; ky < kh; ++ky) {
                const int64_t iy = oy * o.stride_h + ky - o.pad_h;
                if (iy < 0 || iy >= in.dims[0]) continue;  // zero padding
                for (int64_t kx = 0; kx < kw; ++kx) {
                  const int64_t ix = ox * o.stride_w + kx - o.pad_w;
                  if (ix < 0 || ix >= in.dims[1]) continue;
                  const double* xp = x.data() + (iy * in.dims[1] + ix) * ci;
                  const float* wp = wd + ((oc * kh + ky) * kw + kx) * ci;
                  for (int64_t c = 0; c < ci; ++c) acc += static_cast<double>(wp[c]) * xp[c];
                }
              }
              y[(oy * out.dims[1] + ox) * out.dims[2] + oc] = acc;
            }
          }
        }
        break;
      }
      case OpType::kRelu:
        for (size_t i = 0; i < y.size(); ++i) y[i] = x[i] > 0 ? x[i] : 0;
        break;
      case OpType::kTanh:
        for (size_t i = 0; i < y.size(); ++i) y[i] = std::tanh(x[i]);
        break;
      case OpType::kSigmoid:
        for (size_t i = 0; i < y.size(); ++i) y[i] = 1.0 / (1.0 + std::exp(-x[i]));
        break;
      case OpType::kElu:
        for (size_t i = 0; i < y.size(); ++i) y[i] = x[i] > 0 ? x[i] : std::expm1(x[i]);
        break;
      case OpType::kConcat: {
        size_t at = 0;
        for (uint32_t i = 0; i < o.input_count; ++i) {
          const std::vector<double>& part = values_[o.inputs[i] - g_.first_value];
          std::copy(part.begin(), part.end(), y.begin() + static_cast<std::ptrdiff_t>(at));
          at += part.size();
        }
        break;
      }
      case OpType::kRequantize:
        break;  // the loader rejects requantize in float graphs
    }
  }
}

}  // namespace dodont::exporter
