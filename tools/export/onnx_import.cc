// ONNX models and .npy calibration arrays in (see onnx_import.h).
#include "export/onnx_import.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "dodont/model_writer.h"
#include "export/onnx_checker.h"

namespace dodont::exporter {

using namespace format;

namespace {

// A constant: an initializer or a Constant node's value, as floats (shapes: int64 as floats is
// exact for the sizes that occur).
struct Const {
  std::vector<int64_t> dims;
  std::vector<float> data;
  uint64_t count() const {
    uint64_t n = 1;
    for (int64_t d : dims) n *= static_cast<uint64_t>(d);
    return n;
  }
};

// A graph value: its dodont index and dims (1 x 1 x N, or H x W x C for an image), the rank it has
// in ONNX (for Concat's axis) and, after a Flatten of an image, the C x H x W it was flattened
// from: ONNX orders those elements c, h, w, dodont h, w, c, so the next dense layer permutes.
struct Value {
  uint32_t id = 0;
  std::array<uint32_t, 3> dims{};
  bool image = false;
  int onnx_rank = 2;
  bool chw_flat = false;
  uint32_t fc = 0, fh = 0, fw = 0;
  // A pending elementwise affine y = scale * x + shift of value `id` (Add / Sub / Mul / Div by
  // constants, an observation normaliser): emitted as one diagonal fully connected layer when a
  // node reads it, which the exporter quantises with one scale per element.
  std::vector<float> scale, shift;
  uint32_t elements() const { return dims[0] * dims[1] * dims[2]; }
};

bool read_const(const onnx::TensorProto& t, Const* out, std::string* why) {
  out->dims.assign(t.dims().begin(), t.dims().end());
  for (int64_t d : out->dims) {
    if (d < 0 || d > (int64_t{1} << 30)) {
      *why = "a dimension of " + std::to_string(d);
      return false;
    }
  }
  const uint64_t n = out->count();
  if (n > (uint64_t{1} << 30)) {
    *why = std::to_string(n) + " elements";
    return false;
  }
  out->data.resize(n);
  if (t.data_location() == onnx::TensorProto::EXTERNAL) {
    *why = "external data (export with the weights inside the file)";
    return false;
  }
  const std::string& raw = t.raw_data();
  switch (t.data_type()) {
    case onnx::TensorProto::FLOAT:
      if (!raw.empty()) {
        if (raw.size() != 4 * n) break;
        std::memcpy(out->data.data(), raw.data(), raw.size());
      } else if (static_cast<uint64_t>(t.float_data_size()) == n) {
        std::copy(t.float_data().begin(), t.float_data().end(), out->data.begin());
      } else {
        break;
      }
      return true;
    case onnx::TensorProto::INT64:
      if (!raw.empty()) {
        if (raw.size() != 8 * n) break;
        for (uint64_t i = 0; i < n; ++i) {
          int64_t v;
          std::memcpy(&v, raw.data() + 8 * i, 8);
          out->data[i] = static_cast<float>(v);
        }
      } else if (static_cast<uint64_t>(t.int64_data_size()) == n) {
        for (int i = 0; i < t.int64_data_size(); ++i)
          out->data[i] = static_cast<float>(t.int64_data(i));
      } else {
        break;
      }
      return true;
    default:
      *why = "data type " + std::to_string(t.data_type()) + " (only float32 and int64)";
      return false;
  }
  *why = "data of the wrong size for its dims";
  return false;
}

std::string dims_text(const std::vector<int64_t>& d) {
  std::string s = "[";
  for (size_t i = 0; i < d.size(); ++i) s += (i ? ", " : "") + std::to_string(d[i]);
  return s + "]";
}

const onnx::AttributeProto* find_attr(const onnx::NodeProto& n, const char* name) {
  for (const auto& a : n.attribute()) {
    if (a.name() == name) return &a;
  }
  return nullptr;
}

int64_t attr_int(const onnx::NodeProto& n, const char* name, int64_t fallback) {
  const onnx::AttributeProto* a = find_attr(n, name);
  return a ? a->i() : fallback;
}

float attr_float(const onnx::NodeProto& n, const char* name, float fallback) {
  const onnx::AttributeProto* a = find_attr(n, name);
  return a ? a->f() : fallback;
}

std::vector<int64_t> attr_ints(const onnx::NodeProto& n, const char* name) {
  const onnx::AttributeProto* a = find_attr(n, name);
  return a ? std::vector<int64_t>(a->ints().begin(), a->ints().end()) : std::vector<int64_t>{};
}

class Importer {
 public:
  Importer(const onnx::GraphProto& graph, std::string name) : gp_(graph), name_(std::move(name)) {}

  bool run(ModelWriter* w, OnnxInputs* inputs, std::string* error);

 private:
  bool fail(const std::string& what) {
    *error_ = what;
    return false;
  }
  std::string node_name(int i) const {
    const onnx::NodeProto& n = gp_.node(i);
    return "node '" + (n.name().empty() ? n.op_type() + "#" + std::to_string(i) : n.name()) +
           "' (" + n.op_type() + ")";
  }
  bool add_input(const onnx::ValueInfoProto& in, OnnxInputs* inputs);
  // The value a node reads as input k; fails naming the node when it is a constant or unknown.
  bool value_in(int node, int k, Value* v);
  bool materialize(Value& v);
  bool elementwise(int node);
  const Const* const_in(int node, int k) const;
  uint32_t new_value(std::array<uint32_t, 3> dims) { return w_->add_value(g_, DType::kF32, dims); }
  void set_output(int node, const Value& v) { values_[gp_.node(node).output(0)] = v; }
  // y = W x + b with W [out, in] row-major; permutes W's columns when x is a flattened image.
  bool add_dense(int node, const Value& x, uint32_t out, std::vector<float> weight,
                 std::vector<float> bias, const std::string& output_name);
  bool gemm(int node);
  bool matmul(int node);
  bool conv(int node);
  bool flatten(int node, const Value& x, const std::vector<int64_t>* shape);
  bool activation(int node, OpType type);
  bool concat(int node);

  const onnx::GraphProto& gp_;
  std::string name_;
  ModelWriter* w_ = nullptr;
  std::string* error_ = nullptr;
  uint32_t g_ = 0;
  std::map<std::string, Const> consts_;
  std::map<std::string, Value> values_;
  std::map<std::string, int> uses_;  // node inputs and graph outputs reading each name
  std::vector<bool> fused_;          // Add nodes folded into the MatMul before them
  uint32_t dense_ = 0, convs_ = 0;
};

bool Importer::add_input(const onnx::ValueInfoProto& in, OnnxInputs* inputs) {
  const std::string what = "input '" + in.name() + "'";
  if (!in.type().has_tensor_type() ||
      in.type().tensor_type().elem_type() != onnx::TensorProto::FLOAT) {
    return fail(what + ": not a float32 tensor");
  }
  const auto& shape = in.type().tensor_type().shape();
  std::vector<int64_t> d;
  for (int k = 0; k < shape.dim_size(); ++k) {
    const auto& dim = shape.dim(k);
    const bool batch = k == 0 && shape.dim_size() != 1;
    if (dim.has_dim_value() && dim.dim_value() > 0) {
      if (batch && dim.dim_value() != 1) {
        return fail(what + ": batch size " + std::to_string(dim.dim_value()) +
                    " (export with batch 1 or a symbolic batch)");
      }
      d.push_back(dim.dim_value());
    } else if (batch) {
      d.push_back(1);  // a symbolic batch: the robot runs batch 1
    } else {
      return fail(what + ": dimension " + std::to_string(k) + " is symbolic ('" + dim.dim_param() +
                  "'); export with fixed sizes");
    }
  }
  Value v;
  v.onnx_rank = static_cast<int>(d.size());
  if (d.size() == 1 || d.size() == 2) {
    v.dims = {1, 1, static_cast<uint32_t>(d.back())};
  } else if (d.size() == 4) {
    v.dims = {static_cast<uint32_t>(d[2]), static_cast<uint32_t>(d[3]),
              static_cast<uint32_t>(d[1])};
    v.image = true;
  } else {
    return fail(what + ": shape " + dims_text(d) + " (want [N], [1, N] or [1, C, H, W])");
  }
  v.id = new_value(v.dims);
  values_[in.name()] = v;
  inputs->dims.push_back(v.dims);
  inputs->image.push_back(v.image);
  return true;
}

bool Importer::value_in(int node, int k, Value* v) {
  const onnx::NodeProto& n = gp_.node(node);
  if (k >= n.input_size() || n.input(k).empty()) {
    return fail(node_name(node) + ": input " + std::to_string(k) + " is missing");
  }
  const auto it = values_.find(n.input(k));
  if (it == values_.end()) {
    return fail(node_name(node) + ": input '" + n.input(k) +
                (consts_.count(n.input(k)) ? "' is a constant where a computed value is expected"
                                           : "' is not computed by an earlier node"));
  }
  if (!it->second.scale.empty() && !materialize(it->second)) return false;
  *v = it->second;
  return true;
}

bool Importer::materialize(Value& v) {
  const uint32_t n = v.elements();
  std::vector<float> weight(uint64_t{n} * n, 0.0f);
  for (uint32_t i = 0; i < n; ++i) weight[uint64_t{i} * n + i] = v.scale[i];
  const std::string prefix = name_ + "/fc" + std::to_string(dense_++);
  const uint32_t y = new_value(v.dims);
  OpSpec op{OpType::kFullyConnected, {v.id}, y};
  op.tensors[kSlotWeights] = w_->add_tensor(prefix + ".weight", DType::kF32, {n, n}, weight.data());
  op.tensors[kSlotBias] = w_->add_tensor(prefix + ".bias", DType::kF32, {n}, v.shift.data());
  w_->add_op(g_, op);
  v.id = y;
  v.scale.clear();
  v.shift.clear();
  return true;
}

// Add, Sub, Mul or Div of a vector by a constant (one value or one per element): folded into the
// value's pending affine map.
bool Importer::elementwise(int node) {
  const onnx::NodeProto& n = gp_.node(node);
  const std::string& op = n.op_type();
  if (n.input_size() != 2) return fail(node_name(node) + ": needs two operands");
  const bool const_first = consts_.count(n.input(0)) != 0;
  const auto it = values_.find(n.input(const_first ? 1 : 0));
  const Const* c = const_in(node, const_first ? 0 : 1);
  if (it == values_.end() || c == nullptr) {
    return fail(node_name(node) +
                ": only a computed value with a constant (an elementwise "
                "scale or offset) is supported");
  }
  Value v = it->second;
  const uint32_t count = v.elements();
  if (v.image || v.chw_flat || (c->count() != 1 && c->count() != count)) {
    return fail(node_name(node) + ": a constant of " + std::to_string(c->count()) +
                " elements on " +
                (v.image || v.chw_flat ? "an image" : "a vector of " + std::to_string(count)) +
                " (only vectors, by one value or one per element)");
  }
  if (v.scale.empty()) {
    v.scale.assign(count, 1.0f);
    v.shift.assign(count, 0.0f);
  }
  for (uint32_t i = 0; i < count; ++i) {
    const float k = c->data[c->count() == 1 ? 0 : i];
    if (op == "Add") {
      v.shift[i] += k;
    } else if (op == "Sub" && !const_first) {
      v.shift[i] -= k;
    } else if (op == "Sub") {  // k - x
      v.scale[i] = -v.scale[i];
      v.shift[i] = k - v.shift[i];
    } else if (op == "Mul") {
      v.scale[i] *= k;
      v.shift[i] *= k;
    } else if (op == "Div" && !const_first && k != 0.0f) {
      v.scale[i] /= k;
      v.shift[i] /= k;
    } else {
      return fail(
          node_name(node) + ": " +
          (op == "Div" && !const_first ? "division by zero" : "a constant divided by a value"));
    }
  }
  set_output(node, v);
  return true;
}

const Const* Importer::const_in(int node, int k) const {
  const onnx::NodeProto& n = gp_.node(node);
  if (k >= n.input_size()) return nullptr;
  const auto it = consts_.find(n.input(k));
  return it == consts_.end() ? nullptr : &it->second;
}

bool Importer::add_dense(int node, const Value& x, uint32_t out, std::vector<float> weight,
                         std::vector<float> bias, const std::string& output_name) {
  if (x.image) {
    return fail(node_name(node) + ": reads an image; put a Flatten (axis 1) before it");
  }
  const uint32_t in = x.elements();
  if (weight.size() != uint64_t{out} * in) {
    return fail(node_name(node) + ": weights of " + std::to_string(weight.size()) +
                " elements for " + std::to_string(in) + " inputs and " + std::to_string(out) +
                " outputs");
  }
  if (x.chw_flat) {  // column c*H*W + h*W + w of ONNX is column (h*W + w)*C + c here
    std::vector<float> p(weight.size());
    for (uint32_t r = 0; r < out; ++r) {
      for (uint32_t c = 0; c < x.fc; ++c) {
        for (uint32_t hw = 0; hw < x.fh * x.fw; ++hw) {
          p[uint64_t{r} * in + uint64_t{hw} * x.fc + c] =
              weight[uint64_t{r} * in + uint64_t{c} * x.fh * x.fw + hw];
        }
      }
    }
    weight = std::move(p);
  }
  const std::string prefix = name_ + "/fc" + std::to_string(dense_++);
  Value y;
  y.dims = {1, 1, out};
  y.id = new_value(y.dims);
  OpSpec op{OpType::kFullyConnected, {x.id}, y.id};
  op.tensors[kSlotWeights] =
      w_->add_tensor(prefix + ".weight", DType::kF32, {out, in}, weight.data());
  op.tensors[kSlotBias] = w_->add_tensor(prefix + ".bias", DType::kF32, {out}, bias.data());
  w_->add_op(g_, op);
  values_[output_name] = y;
  return true;
}

bool Importer::gemm(int node) {
  const onnx::NodeProto& n = gp_.node(node);
  Value x;
  if (!value_in(node, 0, &x)) return false;
  const Const* b = const_in(node, 1);
  if (b == nullptr || b->dims.size() != 2) {
    return fail(node_name(node) + ": B must be a 2-D initializer (the weights)");
  }
  if (attr_int(n, "transA", 0) != 0) return fail(node_name(node) + ": transA = 1 is not supported");
  const bool trans_b = attr_int(n, "transB", 0) != 0;
  const float alpha = attr_float(n, "alpha", 1.0f), beta = attr_float(n, "beta", 1.0f);
  const uint32_t out = static_cast<uint32_t>(trans_b ? b->dims[0] : b->dims[1]);
  const uint32_t in = static_cast<uint32_t>(trans_b ? b->dims[1] : b->dims[0]);
  std::vector<float> weight(uint64_t{out} * in);
  for (uint32_t r = 0; r < out; ++r) {
    for (uint32_t k = 0; k < in; ++k) {
      weight[uint64_t{r} * in + k] =
          alpha * (trans_b ? b->data[uint64_t{r} * in + k] : b->data[uint64_t{k} * out + r]);
    }
  }
  std::vector<float> bias(out, 0.0f);
  if (n.input_size() > 2 && !n.input(2).empty()) {
    const Const* c = const_in(node, 2);
    if (c == nullptr || (c->count() != out && c->count() != 1)) {
      return fail(node_name(node) + ": C must be an initializer of " + std::to_string(out) +
                  " elements (the bias)");
    }
    for (uint32_t r = 0; r < out; ++r) bias[r] = beta * c->data[c->count() == 1 ? 0 : r];
  }
  return add_dense(node, x, out, std::move(weight), std::move(bias), n.output(0));
}

bool Importer::matmul(int node) {
  const onnx::NodeProto& n = gp_.node(node);
  Value x;
  if (!value_in(node, 0, &x)) return false;
  const Const* b = const_in(node, 1);
  if (b == nullptr || b->dims.size() != 2) {
    return fail(node_name(node) + ": the second operand must be a 2-D initializer [in, out]");
  }
  const uint32_t in = static_cast<uint32_t>(b->dims[0]), out = static_cast<uint32_t>(b->dims[1]);
  std::vector<float> weight(uint64_t{out} * in);
  for (uint32_t r = 0; r < out; ++r) {
    for (uint32_t k = 0; k < in; ++k) weight[uint64_t{r} * in + k] = b->data[uint64_t{k} * out + r];
  }
  // torch writes a Linear on 1-D input as MatMul then Add(bias, product): fold that Add in.
  std::vector<float> bias(out, 0.0f);
  std::string output = n.output(0);
  if (uses_[output] == 1) {
    for (int j = node + 1; j < gp_.node_size(); ++j) {
      const onnx::NodeProto& a = gp_.node(j);
      if (std::find(a.input().begin(), a.input().end(), output) == a.input().end()) continue;
      if (a.op_type() != "Add" || a.input_size() != 2) break;
      const int other = a.input(0) == output ? 1 : 0;
      const Const* c = const_in(j, other);
      if (c == nullptr || c->count() != out) break;
      bias = c->data;
      fused_[j] = true;
      output = a.output(0);
      break;
    }
  }
  return add_dense(node, x, out, std::move(weight), std::move(bias), output);
}

bool Importer::conv(int node) {
  const onnx::NodeProto& n = gp_.node(node);
  Value x;
  if (!value_in(node, 0, &x)) return false;
  const Const* wt = const_in(node, 1);
  if (!x.image)
    return fail(node_name(node) + ": reads a vector; a Conv needs a [1, C, H, W] image");
  if (wt == nullptr || wt->dims.size() != 4) {
    return fail(node_name(node) + ": the weights must be a 4-D initializer [Cout, Cin, KH, KW]");
  }
  const uint32_t co = static_cast<uint32_t>(wt->dims[0]), ci = static_cast<uint32_t>(wt->dims[1]);
  const uint32_t kh = static_cast<uint32_t>(wt->dims[2]), kw = static_cast<uint32_t>(wt->dims[3]);
  if (attr_int(n, "group", 1) != 1) return fail(node_name(node) + ": group != 1 is not supported");
  for (int64_t d : attr_ints(n, "dilations")) {
    if (d != 1) return fail(node_name(node) + ": dilation != 1 is not supported");
  }
  if (const onnx::AttributeProto* a = find_attr(n, "auto_pad"); a && a->s() != "NOTSET") {
    return fail(node_name(node) + ": auto_pad " + a->s() + " (export with explicit pads)");
  }
  std::vector<int64_t> strides = attr_ints(n, "strides"), pads = attr_ints(n, "pads");
  if (strides.empty()) strides = {1, 1};
  if (pads.empty()) pads = {0, 0, 0, 0};
  if (strides.size() != 2 || pads.size() != 4 || pads[0] != pads[2] || pads[1] != pads[3] ||
      strides[0] < 1 || strides[1] < 1 || strides[0] > 255 || strides[1] > 255 || pads[0] < 0 ||
      pads[1] < 0 || pads[0] > 255 || pads[1] > 255) {
    return fail(node_name(node) + ": strides " + dims_text(strides) + ", pads " + dims_text(pads) +
                " (2-D, at most 255, the same padding before and after)");
  }
  if (ci != x.dims[2]) {
    return fail(node_name(node) + ": weights for " + std::to_string(ci) +
                " input channels, the image has " + std::to_string(x.dims[2]));
  }
  const int64_t ho = (x.dims[0] + 2 * pads[0] - kh) / strides[0] + 1;
  const int64_t wo = (x.dims[1] + 2 * pads[1] - kw) / strides[1] + 1;
  if (ho < 1 || wo < 1 || x.dims[0] + 2 * pads[0] < kh || x.dims[1] + 2 * pads[1] < kw) {
    return fail(node_name(node) + ": the kernel is larger than the padded image");
  }
  std::vector<float> weight(wt->data.size());  // OIHW -> O, KH, KW, I
  for (uint32_t o = 0; o < co; ++o) {
    for (uint32_t i = 0; i < ci; ++i) {
      for (uint32_t y = 0; y < kh; ++y) {
        for (uint32_t xx = 0; xx < kw; ++xx) {
          weight[((uint64_t{o} * kh + y) * kw + xx) * ci + i] =
              wt->data[((uint64_t{o} * ci + i) * kh + y) * kw + xx];
        }
      }
    }
  }
  std::vector<float> bias(co, 0.0f);
  if (n.input_size() > 2 && !n.input(2).empty()) {
    const Const* c = const_in(node, 2);
    if (c == nullptr || c->count() != co) {
      return fail(node_name(node) + ": the bias must be an initializer of " + std::to_string(co) +
                  " elements");
    }
    bias = c->data;
  }
  const std::string prefix = name_ + "/conv" + std::to_string(convs_++);
  Value y;
  y.dims = {static_cast<uint32_t>(ho), static_cast<uint32_t>(wo), co};
  y.image = true;
  y.onnx_rank = 4;
  y.id = new_value(y.dims);
  OpSpec op{OpType::kConv2d, {x.id}, y.id};
  op.tensors[kSlotWeights] =
      w_->add_tensor(prefix + ".weight", DType::kF32, {co, kh, kw, ci}, weight.data());
  op.tensors[kSlotBias] = w_->add_tensor(prefix + ".bias", DType::kF32, {co}, bias.data());
  op.stride_h = static_cast<uint8_t>(strides[0]);
  op.stride_w = static_cast<uint8_t>(strides[1]);
  op.pad_h = static_cast<uint8_t>(pads[0]);
  op.pad_w = static_cast<uint8_t>(pads[1]);
  w_->add_op(g_, op);
  set_output(node, y);
  return true;
}

// Flatten (axis 1), or a Reshape to [1, -1] / [-1, N] / [1, N]: an image becomes a vector whose
// elements keep dodont's HWC order (the next dense layer's columns are permuted to match).
bool Importer::flatten(int node, const Value& x, const std::vector<int64_t>* shape) {
  if (shape != nullptr) {
    const bool two_d = shape->size() == 2;
    const int64_t total = x.elements();
    if (!two_d || !((*shape)[0] == 1 || (*shape)[0] == -1) ||
        !((*shape)[1] == -1 || (*shape)[1] == total)) {
      return fail(node_name(node) + ": reshape to " + dims_text(*shape) +
                  " (only a flatten to [1, -1] or [1, " + std::to_string(total) + "])");
    }
  } else if (attr_int(gp_.node(node), "axis", 1) != 1) {
    return fail(node_name(node) + ": axis " + std::to_string(attr_int(gp_.node(node), "axis", 1)) +
                " (only axis 1, after the batch)");
  }
  Value y = x;
  if (x.image) {
    y.dims = {1, 1, x.elements()};
    y.image = false;
    y.chw_flat = true;
    y.fc = x.dims[2];
    y.fh = x.dims[0];
    y.fw = x.dims[1];
  }
  y.onnx_rank = 2;
  set_output(node, y);  // no op: HWC order is already the flat order
  return true;
}

bool Importer::activation(int node, OpType type) {
  Value x;
  if (!value_in(node, 0, &x)) return false;
  Value y = x;
  y.id = new_value(x.dims);
  w_->add_op(g_, OpSpec{type, {x.id}, y.id});
  set_output(node, y);
  return true;
}

bool Importer::concat(int node) {
  const onnx::NodeProto& n = gp_.node(node);
  std::vector<uint32_t> ids;
  uint32_t total = 0;
  int rank = 0;
  for (int k = 0; k < n.input_size(); ++k) {
    Value v;
    if (!value_in(node, k, &v)) return false;
    if (v.image || v.chw_flat) {
      return fail(node_name(node) + ": joins images or flattened images (only vectors)");
    }
    rank = v.onnx_rank;
    ids.push_back(v.id);
    total += v.elements();
  }
  int64_t axis = attr_int(n, "axis", 0);
  if (axis < 0) axis += rank;
  if (axis != rank - 1) {
    return fail(node_name(node) + ": axis " + std::to_string(attr_int(n, "axis", 0)) +
                " (only the last axis)");
  }
  Value y;
  y.dims = {1, 1, total};
  y.onnx_rank = rank;
  y.id = new_value(y.dims);
  w_->add_op(g_, OpSpec{OpType::kConcat, ids, y.id});
  set_output(node, y);
  return true;
}

bool Importer::run(ModelWriter* w, OnnxInputs* inputs, std::string* error) {
  w_ = w;
  error_ = error;
  g_ = w->add_graph(name_, true);
  std::string why;
  for (const onnx::TensorProto& t : gp_.initializer()) {
    if (!read_const(t, &consts_[t.name()], &why))
      return fail("initializer '" + t.name() + "': " + why);
  }
  for (const onnx::NodeProto& n : gp_.node()) {
    for (const std::string& in : n.input()) ++uses_[in];
  }
  for (const onnx::ValueInfoProto& o : gp_.output()) ++uses_[o.name()];
  for (const onnx::ValueInfoProto& in : gp_.input()) {
    if (consts_.count(in.name()) == 0 && !add_input(in, inputs)) return false;
  }
  if (inputs->dims.empty()) return fail("the graph has no inputs");
  fused_.assign(gp_.node_size(), false);
  for (int i = 0; i < gp_.node_size(); ++i) {
    const onnx::NodeProto& n = gp_.node(i);
    const std::string& op = n.op_type();
    if (fused_[i]) continue;
    if (!n.domain().empty() && n.domain() != "ai.onnx") {
      return fail(node_name(i) + ": domain '" + n.domain() + "' is not supported");
    }
    if (n.output_size() < 1) return fail(node_name(i) + ": no output");
    bool ok = true;
    if (op == "Constant") {
      const onnx::AttributeProto* v = find_attr(n, "value");
      if (v == nullptr || !v->has_t())
        return fail(node_name(i) + ": only a tensor 'value' is supported");
      if (!read_const(v->t(), &consts_[n.output(0)], &why)) return fail(node_name(i) + ": " + why);
    } else if (op == "Gemm") {
      ok = gemm(i);
    } else if (op == "MatMul") {
      ok = matmul(i);
    } else if (op == "Conv") {
      ok = conv(i);
    } else if (op == "Relu") {
      ok = activation(i, OpType::kRelu);
    } else if (op == "Tanh") {
      ok = activation(i, OpType::kTanh);
    } else if (op == "Sigmoid") {
      ok = activation(i, OpType::kSigmoid);
    } else if (op == "Elu") {
      if (attr_float(n, "alpha", 1.0f) != 1.0f) {
        return fail(node_name(i) + ": alpha " + std::to_string(attr_float(n, "alpha", 1.0f)) +
                    " (dodont's elu has alpha 1)");
      }
      ok = activation(i, OpType::kElu);
    } else if (op == "Concat") {
      ok = concat(i);
    } else if (op == "Add" || op == "Sub" || op == "Mul" || op == "Div") {
      ok = elementwise(i);
    } else if (op == "Flatten" || op == "Reshape") {
      Value x;
      if (!value_in(i, 0, &x)) return false;
      std::vector<int64_t> shape;
      if (op == "Reshape") {
        const Const* s = const_in(i, 1);
        if (s == nullptr) return fail(node_name(i) + ": the shape must be a constant");
        for (float f : s->data) shape.push_back(static_cast<int64_t>(f));
      }
      ok = flatten(i, x, op == "Reshape" ? &shape : nullptr);
    } else if (op == "Identity" || op == "Dropout") {
      Value x;
      if (!value_in(i, 0, &x)) return false;
      set_output(i, x);
    } else {
      return fail(
          node_name(i) +
          ": unsupported op (supported: Gemm, MatMul + Add, Conv, Relu, Tanh, Sigmoid, Elu, "
          "Concat, Flatten, Reshape, Identity, Dropout)");
    }
    if (!ok) return false;
  }
  std::vector<uint32_t> outs;
  for (const onnx::ValueInfoProto& o : gp_.output()) {
    const auto it = values_.find(o.name());
    if (it == values_.end()) return fail("output '" + o.name() + "' is not computed by any node");
    if (!it->second.scale.empty() && !materialize(it->second)) return false;
    if (it->second.image || it->second.chw_flat) {
      return fail("output '" + o.name() + "' is an image; a dodont graph ends in a vector");
    }
    outs.push_back(it->second.id);
  }
  std::vector<uint32_t> ins;
  for (const onnx::ValueInfoProto& in : gp_.input()) {
    if (consts_.count(in.name()) == 0) ins.push_back(values_[in.name()].id);
  }
  w->set_graph_io(g_, ins, outs);
  return true;
}

// Reads the whole file; false when it cannot be read.
bool read_bytes(const std::string& path, std::string* out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  std::ostringstream s;
  s << f.rdbuf();
  *out = s.str();
  return static_cast<bool>(f) || f.eof();
}

}  // namespace

bool import_onnx(const std::string& path, const std::string& graph,
                 std::vector<uint8_t>* checkpoint, OnnxInputs* inputs, std::string* error,
                 const Model* metadata_from) {
  static const char* kGraphs[] = {"policy", "phi", "safety", "instruction", "controller"};
  if (std::none_of(std::begin(kGraphs), std::end(kGraphs),
                   [&](const char* g) { return graph == g; })) {
    *error =
        "--graph must be one of policy, phi, safety, instruction, controller (got '" + graph + "')";
    return false;
  }
  std::string bytes;
  if (std::filesystem::is_directory(path) || !read_bytes(path, &bytes)) {
    *error = path + ": cannot read the file";
    return false;
  }
  onnx::ModelProto model;
  if (!model.ParseFromString(bytes)) {
    *error = path + ": not an ONNX model (the protobuf does not parse)";
    return false;
  }
  if (const std::string what = onnx_checker_complaint(model); !what.empty()) {
    *error = path + ": the ONNX checker refuses it: " + what;
    return false;
  }
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  w.set_string("dodont.producer", "dodont-export (ONNX import)");
  w.set_string("onnx.source", std::filesystem::path(path).filename().string());
  w.set_string("onnx.producer", model.producer_name() + " " + model.producer_version());
  for (const auto& o : model.opset_import()) {
    if (o.domain().empty() || o.domain() == "ai.onnx")
      w.set_u32("onnx.opset", static_cast<uint32_t>(o.version()));
  }
  if (metadata_from != nullptr) {
    for (uint32_t i = 0; i < metadata_from->metadata_count; ++i) {
      const MetaView v = model_meta(*metadata_from, i);
      const std::string key(reinterpret_cast<const char*>(v.key), v.key_bytes);
      if (key != "dodont.kind" && key != "dodont.producer")
        w.set_raw(key, v.type, v.raw, v.raw_bytes);
    }
  }
  *inputs = OnnxInputs{};
  Importer importer(model.graph(), graph);
  std::string why;
  if (!importer.run(&w, inputs, &why)) {
    *error = path + ": " + why;
    return false;
  }
  if (!w.finish(checkpoint, &why)) {
    *error = path + ": " + why;
    return false;
  }
  return true;
}

bool read_npy_rows(const std::string& path, const std::string& graph, uint32_t input,
                   const OnnxInputs& inputs, CalibrationSet* set, std::string* error) {
  const auto bad = [&](const std::string& what) {
    *error = path + ": " + what;
    return false;
  };
  if (input >= inputs.dims.size()) {
    return bad("one --calib .npy per graph input: the graph has " +
               std::to_string(inputs.dims.size()) + " input(s)");
  }
  std::string bytes;
  if (std::filesystem::is_directory(path) || !read_bytes(path, &bytes))
    return bad("cannot read the file");
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0) return bad("not a .npy file");
  const uint8_t major = static_cast<uint8_t>(bytes[6]);
  size_t header_len = 0, at = 0;
  if (major == 1) {
    header_len =
        static_cast<uint8_t>(bytes[8]) | static_cast<size_t>(static_cast<uint8_t>(bytes[9])) << 8;
    at = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) return bad("not a .npy file");
    for (int k = 0; k < 4; ++k)
      header_len |= static_cast<size_t>(static_cast<uint8_t>(bytes[8 + k])) << (8 * k);
    at = 12;
  } else {
    return bad(".npy version " + std::to_string(major) + " (1, 2 or 3)");
  }
  if (at + header_len > bytes.size()) return bad("the header is cut off");
  const std::string header = bytes.substr(at, header_len);
  const auto field = [&](const std::string& key) -> std::string {
    const size_t k = header.find("'" + key + "'");
    if (k == std::string::npos) return "";
    const size_t colon = header.find(':', k);
    return colon == std::string::npos ? "" : header.substr(colon + 1);
  };
  const std::string descr = field("descr"), order = field("fortran_order"),
                    shape_text = field("shape");
  size_t item = 0;
  if (descr.find("'<f4'") == 0 || descr.find(" '<f4'") == 0) item = 4;
  if (descr.find("'<f8'") == 0 || descr.find(" '<f8'") == 0) item = 8;
  if (item == 0)
    return bad("dtype " + descr.substr(0, descr.find(',')) + " (float32 '<f4' or float64 '<f8')");
  if (order.find("False") == std::string::npos || order.find("False") > 2) {
    return bad("Fortran order (save a C-ordered array: numpy.ascontiguousarray)");
  }
  const size_t open = shape_text.find('('), close = shape_text.find(')');
  if (open == std::string::npos || close == std::string::npos || close < open)
    return bad("no shape in the header");
  std::vector<uint64_t> shape;
  std::stringstream in(shape_text.substr(open + 1, close - open - 1));
  std::string part;
  while (std::getline(in, part, ',')) {
    const size_t b = part.find_first_not_of(' ');
    if (b == std::string::npos) continue;
    part = part.substr(b, part.find_last_not_of(' ') - b + 1);
    if (part.empty() || part.size() > 12 ||
        part.find_first_not_of("0123456789") != std::string::npos) {
      return bad("shape " + shape_text.substr(open, close - open + 1));
    }
    shape.push_back(std::stoull(part));
  }
  if (shape.size() < 2 || shape[0] == 0)
    return bad("want an array of shape (rows, ...) with at least one row");
  uint64_t per_row = 1;
  for (size_t k = 1; k < shape.size(); ++k) per_row *= shape[k];
  const std::array<uint32_t, 3>& d = inputs.dims[input];
  const uint64_t want = uint64_t{d[0]} * d[1] * d[2];
  if (per_row != want) {
    return bad(std::to_string(per_row) + " values per row, graph input " + std::to_string(input) +
               " takes " + std::to_string(want));
  }
  const uint64_t rows = shape[0];
  if (rows > (uint64_t{1} << 24) || bytes.size() - at - header_len != rows * per_row * item) {
    return bad("the data is " + std::to_string(bytes.size() - at - header_len) +
               " bytes, the shape needs " + std::to_string(rows * per_row * item));
  }
  InputRows& out = set->graphs[graph];
  if (input == 0 && !out.empty()) return bad("graph '" + graph + "' has calibration rows already");
  if (input > 0 && out.size() != rows) {
    return bad(std::to_string(rows) + " rows, the .npy of input 0 has " +
               std::to_string(out.size()));
  }
  if (input == 0) out.resize(rows);
  const char* data = bytes.data() + at + header_len;
  for (uint64_t r = 0; r < rows; ++r) {
    std::vector<double> row(per_row);
    for (uint64_t e = 0; e < per_row; ++e) {
      // an NCHW image row: element (c, h, w) goes to dodont's (h, w, c)
      const uint64_t dst = inputs.image[input]
                               ? (e % (uint64_t{d[0]} * d[1])) * d[2] + e / (uint64_t{d[0]} * d[1])
                               : e;
      const char* p = data + (r * per_row + e) * item;
      if (item == 4) {
        float f;
        std::memcpy(&f, p, 4);
        row[dst] = f;
      } else {
        std::memcpy(&row[dst], p, 8);
      }
    }
    if (out[r].size() != input) return bad("calibration inputs out of order");
    out[r].push_back(std::move(row));
  }
  return true;
}

}  // namespace dodont::exporter
