// Random f32 checkpoints and calibration data (see synth.h).
#include "export/synth.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "dodont/model_writer.h"
#include "dodont/splitmix64.h"

namespace dodont::exporter {

using namespace format;

namespace {

// Deterministic for a seed: the checkpoints and calibration data feed golden logs and testdata.
using Rng = SplitMix64;

bool parse_list(const std::string& text, char sep, std::vector<uint32_t>* out) {
  out->clear();
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, sep)) {
    if (item.empty() || item.find_first_not_of("0123456789") != std::string::npos) return false;
    const unsigned long v = std::stoul(item);
    if (v == 0 || v > 65536) return false;
    out->push_back(static_cast<uint32_t>(v));
  }
  return !out->empty();
}

// Xavier (Glorot) uniform weights [n, k] and small uniform biases.
void add_layer(ModelWriter& w, const std::string& prefix, std::vector<uint32_t> wdims,
               uint64_t fan_in, uint64_t fan_out, Rng& rng, OpSpec& op) {
  uint64_t count = 1;
  for (uint32_t d : wdims) count *= d;
  const double limit = std::sqrt(6.0 / static_cast<double>(fan_in + fan_out));
  std::vector<float> weights(count), bias(wdims[0]);
  for (float& x : weights) x = static_cast<float>((2 * rng.uniform01() - 1) * limit);
  for (float& x : bias) x = static_cast<float>((2 * rng.uniform01() - 1) * 0.1);
  op.tensors[kSlotWeights] = w.add_tensor(prefix + ".weight", DType::kF32, wdims, weights.data());
  op.tensors[kSlotBias] = w.add_tensor(prefix + ".bias", DType::kF32, {wdims[0]}, bias.data());
}

OpType output_activation(const std::string& graph, bool* has) {
  *has = graph != "phi";
  return graph == "safety" || graph == "instruction" ? OpType::kSigmoid : OpType::kTanh;
}

}  // namespace

namespace {

// One graph being written: the MLP and CNN builders below fill it and its calibration rows.
struct SynthGraph {
  const SynthSpec& spec;
  ModelWriter& w;
  uint32_t g;
  Rng& rng;
  bool has_out_act;
  OpType out_act;
  InputRows rows;

  uint32_t add_activation(OpType type, uint32_t x, std::array<uint32_t, 3> dims) {
    const uint32_t y = w.add_value(g, DType::kF32, dims);
    w.add_op(g, OpSpec{type, {x}, y});
    return y;
  }
  bool mlp(std::string* error);
  bool cnn(std::string* error);
};

// mlp:IN-H1-...-OUT, its inputs split into observation and skill; calibration rows of mixed units.
bool SynthGraph::mlp(std::string* error) {
  std::vector<uint32_t> dims;
  if (!parse_list(spec.arch.substr(4), '-', &dims) || dims.size() < 2) {
    *error = "--arch mlp:IN-H1-...-OUT needs at least two positive sizes (got '" + spec.arch + "')";
    return false;
  }
  if (spec.skill_dim >= dims[0]) {
    *error = "--skill-dim " + std::to_string(spec.skill_dim) + " must be below the input size " +
             std::to_string(dims[0]);
    return false;
  }
  const uint32_t obs_dim = dims[0] - spec.skill_dim;
  const uint32_t obs = w.add_value(g, DType::kF32, {1, 1, obs_dim});
  std::vector<uint32_t> inputs = {obs};
  uint32_t x = obs;
  if (spec.skill_dim) {
    const uint32_t z = w.add_value(g, DType::kF32, {1, 1, spec.skill_dim});
    inputs.push_back(z);
    x = w.add_value(g, DType::kF32, {1, 1, dims[0]});
    w.add_op(g, OpSpec{OpType::kConcat, {obs, z}, x});
  }
  const OpType hidden = spec.graph == "policy" ? OpType::kTanh : OpType::kRelu;
  for (size_t l = 1; l < dims.size(); ++l) {
    const uint32_t y = w.add_value(g, DType::kF32, {1, 1, dims[l]});
    OpSpec op{OpType::kFullyConnected, {x}, y};
    add_layer(w, spec.graph + "/fc" + std::to_string(l - 1), {dims[l], dims[l - 1]}, dims[l - 1],
              dims[l], rng, op);
    w.add_op(g, op);
    x = y;
    const bool last = l + 1 == dims.size();
    if (!last) x = add_activation(hidden, x, {1, 1, dims[l]});
    if (last && has_out_act) x = add_activation(out_act, x, {1, 1, dims[l]});
  }
  w.set_graph_io(g, inputs, {x});
  // observations of mixed units: per-element spreads from 0.1 to 10; skills on the unit sphere
  std::vector<double> spread(obs_dim);
  for (double& s : spread) s = std::pow(10.0, 2 * rng.uniform01() - 1);
  for (uint32_t r = 0; r < spec.calib_rows; ++r) {
    std::vector<std::vector<double>> row(inputs.size());
    for (uint32_t e = 0; e < obs_dim; ++e) row[0].push_back(spread[e] * rng.normal());
    if (spec.skill_dim) {
      double norm = 0;
      for (uint32_t e = 0; e < spec.skill_dim; ++e) {
        row[1].push_back(rng.normal());
        norm += row[1].back() * row[1].back();
      }
      for (double& v : row[1]) v /= std::sqrt(norm);
    }
    rows.push_back(std::move(row));
  }
  return true;
}

// cnn:HxWxC:C1-...-Ck:F1-...-OUT (4x4 stride-2 convolutions, then dense layers); smooth random
// frames in [0, 1] as calibration rows.
bool SynthGraph::cnn(std::string* error) {
  const std::string body = spec.arch.substr(4);
  const size_t a = body.find(':'), b = body.find(':', a == std::string::npos ? 0 : a + 1);
  std::vector<uint32_t> hwc, convs, fcs;
  if (a == std::string::npos || b == std::string::npos ||
      !parse_list(body.substr(0, a), 'x', &hwc) || hwc.size() != 3 ||
      !parse_list(body.substr(a + 1, b - a - 1), '-', &convs) ||
      !parse_list(body.substr(b + 1), '-', &fcs)) {
    *error = "--arch cnn:HxWxC:C1-...-Ck:F1-...-OUT (got '" + spec.arch + "')";
    return false;
  }
  uint32_t h = hwc[0], wd = hwc[1], c = hwc[2];
  const uint32_t image = w.add_value(g, DType::kF32, {h, wd, c});
  uint32_t x = image;
  for (size_t l = 0; l < convs.size(); ++l) {
    if (h < 4 || wd < 4) {
      *error = "--arch: conv layer " + std::to_string(l) + " has a " + std::to_string(h) + "x" +
               std::to_string(wd) + " input, smaller than the 4x4 kernel";
      return false;
    }
    const uint32_t ho = (h - 4) / 2 + 1, wo = (wd - 4) / 2 + 1;
    const uint32_t y = w.add_value(g, DType::kF32, {ho, wo, convs[l]});
    OpSpec op{OpType::kConv2d, {x}, y};
    add_layer(w, spec.graph + "/conv" + std::to_string(l), {convs[l], 4, 4, c}, 16ull * c,
              16ull * convs[l], rng, op);
    op.stride_h = op.stride_w = 2;
    w.add_op(g, op);
    x = add_activation(OpType::kRelu, y, {ho, wo, convs[l]});
    h = ho;
    wd = wo;
    c = convs[l];
  }
  uint32_t k = h * wd * c;
  for (size_t l = 0; l < fcs.size(); ++l) {
    const uint32_t y = w.add_value(g, DType::kF32, {1, 1, fcs[l]});
    OpSpec op{OpType::kFullyConnected, {x}, y};
    add_layer(w, spec.graph + "/fc" + std::to_string(l), {fcs[l], k}, k, fcs[l], rng, op);
    w.add_op(g, op);
    x = y;
    const bool last = l + 1 == fcs.size();
    if (!last) x = add_activation(OpType::kRelu, x, {1, 1, fcs[l]});
    if (last && has_out_act) x = add_activation(out_act, x, {1, 1, fcs[l]});
    k = fcs[l];
  }
  w.set_graph_io(g, {image}, {x});
  if (spec.graph == "instruction" && hwc[2] == 6) {  // two RGB frames, as dodont-train writes
    w.set_u32("instruction.frame_height", hwc[0]);
    w.set_u32("instruction.frame_width", hwc[1]);
    w.set_f32("instruction.input_scale", 1.0f / 255.0f);
    w.set_string("instruction.input_layout", "HxWx6: RGB of s then RGB of s', top row first");
  }
  // frames: smooth random images in [0, 1] (a low-frequency pattern plus pixel noise)
  for (uint32_t r = 0; r < spec.calib_rows; ++r) {
    std::vector<double> img(uint64_t{hwc[0]} * hwc[1] * hwc[2]);
    const double fx = 0.05 + 0.3 * rng.uniform01(), fy = 0.05 + 0.3 * rng.uniform01(),
                 ph = 6.28 * rng.uniform01();
    for (uint32_t y = 0; y < hwc[0]; ++y) {
      for (uint32_t xx = 0; xx < hwc[1]; ++xx) {
        for (uint32_t ch = 0; ch < hwc[2]; ++ch) {
          const double v =
              0.5 + 0.4 * std::sin(fx * xx + fy * y + ph + ch) + 0.1 * (rng.uniform01() - 0.5);
          img[(uint64_t{y} * hwc[1] + xx) * hwc[2] + ch] = std::clamp(v, 0.0, 1.0);
        }
      }
    }
    rows.push_back({std::move(img)});
  }
  return true;
}

}  // namespace

bool synth_checkpoint(const SynthSpec& spec, std::vector<uint8_t>* checkpoint,
                      CalibrationSet* calib, std::string* error) {
  static const char* kGraphs[] = {"policy", "phi", "instruction", "safety", "controller"};
  bool known = false;
  for (const char* g : kGraphs) known = known || spec.graph == g;
  if (!known) {
    *error = "--graph must be one of policy, phi, instruction, safety, controller (got '" +
             spec.graph + "')";
    return false;
  }
  Rng rng(spec.seed);
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  w.set_string("dodont.producer", "dodont-export synth");
  w.set_string("dodont.synth_arch", spec.arch);
  w.set_u64("dodont.synth_seed", spec.seed);
  const uint32_t g = w.add_graph(spec.graph, true);
  bool has_out_act = false;
  const OpType out_act = output_activation(spec.graph, &has_out_act);
  SynthGraph sg{spec, w, g, rng, has_out_act, out_act, {}};
  if (spec.arch.rfind("mlp:", 0) == 0) {
    if (!sg.mlp(error)) return false;
  } else if (spec.arch.rfind("cnn:", 0) == 0) {
    if (!sg.cnn(error)) return false;
  } else {
    *error = "--arch must start with mlp: or cnn: (got '" + spec.arch + "')";
    return false;
  }
  if (!w.finish(checkpoint, error)) return false;
  if (calib) calib->graphs[spec.graph] = std::move(sg.rows);
  return true;
}

}  // namespace dodont::exporter
