// Post-training quantisation of one float graph (see quantize.h for the scheme).
#include "export/quantize.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "dodont/quantization.h"

namespace dodont::exporter {

using namespace format;

namespace {

constexpr double kS16Max = 32767.0;
// 1 - tanh(6) = 1.2e-5 and 1 - sigmoid(12) = 6.1e-6: below half of the s16 tables' output step
// (2^-15 for tanh's [-1, 1], 2^-16 for sigmoid's [0, 1] at scale 1/32768)
constexpr double kTanhSaturation = 6.0;
constexpr double kSigmoidSaturation = 12.0;
constexpr size_t kMaxSamplesPerValue = 1 << 18;  // values kept for percentiles

// Calibration statistics of one value.
struct Stats {
  std::vector<double> abs_max;  // per element
  double lo = 0, hi = 0;        // over all elements, 0 included
  std::vector<double> samples;  // for percentiles
};

Activation table_activation(uint32_t op) {
  if (op == static_cast<uint32_t>(OpType::kTanh)) return Activation::kTanh;
  if (op == static_cast<uint32_t>(OpType::kSigmoid)) return Activation::kSigmoid;
  return Activation::kElu;
}

double percentile_of(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = p / 100.0 * static_cast<double>(v.size() - 1);
  return v[static_cast<size_t>(std::llround(pos))];
}

bool uniform(const ValueQuant& q) {
  return std::all_of(q.scale.begin(), q.scale.end(), [&](double s) { return s == q.scale[0]; }) &&
         std::all_of(q.zero_point.begin(), q.zero_point.end(),
                     [&](int32_t z) { return z == q.zero_point[0]; });
}

ValueQuant uniform_quant(size_t n, double scale, int32_t zp) {
  return ValueQuant{std::vector<double>(n, scale), std::vector<int32_t>(n, zp)};
}

// Symmetric int16 scale of a magnitude (never 0).
double s16_scale(double abs_max) {
  return (abs_max > 0 ? abs_max : 1.0) / kS16Max;
}

// Asymmetric int8 quantisation of [lo, hi] with 0 exactly representable.
ValueQuant s8_quant(size_t n, double lo, double hi) {
  lo = std::min(lo, 0.0);
  hi = std::max(hi, 0.0);
  if (hi - lo <= 0) hi = lo + 1.0;
  const double scale = (hi - lo) / 255.0;
  const int64_t zp = std::clamp<int64_t>(round_half_away(-128.0 - lo / scale), -128, 127);
  return uniform_quant(n, scale, static_cast<int32_t>(zp));
}

std::string prefix_of(const Model& m, const GraphView& g, const OpView& o, uint32_t k) {
  if (o.tensors[kSlotWeights] != kNone) {
    const std::string name = model_tensor(m, o.tensors[kSlotWeights]).name;
    const std::string suffix = ".weight";
    if (name.size() > suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      return name.substr(0, name.size() - suffix.size());
    }
  }
  return std::string(g.name) + "/op" + std::to_string(k);
}

// Emits the per-channel multiplier and shift tensors for real multipliers `M`.
bool add_requant_tensors(ModelWriter& w, const std::string& prefix, const std::vector<double>& M,
                         OpSpec& op, std::string* error) {
  std::vector<int32_t> mult(M.size()), shift(M.size());
  for (size_t c = 0; c < M.size(); ++c) {
    if (!quantize_multiplier(M[c], &mult[c], &shift[c])) {
      *error = prefix + ": channel " + std::to_string(c) + " needs multiplier " +
               std::to_string(M[c]) + ", outside [2^-32, 2)";
      return false;
    }
  }
  const uint32_t n = static_cast<uint32_t>(M.size());
  op.tensors[kSlotMultiplier] = w.add_tensor(prefix + ".multiplier", DType::kS32, {n}, mult.data());
  op.tensors[kSlotShift] = w.add_tensor(prefix + ".shift", DType::kS32, {n}, shift.data());
  return true;
}

}  // namespace

std::vector<std::string> fc_layer_names(const FloatGraph& fg) {
  const Model& m = fg.model();
  const GraphView& g = fg.graph();
  std::vector<std::string> names;
  for (uint32_t k = 0; k < g.op_count; ++k) {
    const OpView o = model_op(m, g.first_op + k);
    if (o.op == static_cast<uint32_t>(OpType::kConv2d)) return {};
    if (o.op == static_cast<uint32_t>(OpType::kFullyConnected)) {
      names.push_back(prefix_of(m, g, o, k));
    }
  }
  return names;
}

std::vector<uint8_t> quantize_inputs(const QuantizedGraph& q, const FloatGraph& fg, uint32_t i,
                                     const std::vector<double>& x) {
  const uint32_t v = fg.graph().inputs[i] - fg.graph().first_value;
  const ValueQuant& vq = q.quant[v];
  std::vector<uint8_t> bytes(x.size() * (q.is16 ? 2 : 1));
  for (size_t e = 0; e < x.size(); ++e) {
    const int64_t r = round_half_away(x[e] / vq.scale[e]) + vq.zero_point[e];
    if (q.is16) {
      const int16_t s = static_cast<int16_t>(std::clamp<int64_t>(r, -32768, 32767));
      std::memcpy(bytes.data() + 2 * e, &s, 2);
    } else {
      bytes[e] = static_cast<uint8_t>(static_cast<int8_t>(std::clamp<int64_t>(r, -128, 127)));
    }
  }
  return bytes;
}

bool quantize_graph(FloatGraph& fg, const InputRows& calib, const InputRows& selftest_rows,
                    const QuantizeOptions& options, ModelWriter& w, QuantizedGraph* out,
                    std::string* error) {
  const Model& m = fg.model();
  const GraphView& g = fg.graph();
  const uint32_t nv = g.value_count;
  const auto local = [&](uint32_t v) { return v - g.first_value; };
  QuantizedGraph q;
  q.name = g.name;
  std::vector<OpView> ops(g.op_count);
  std::vector<std::vector<uint32_t>> consumers(nv);  // op indices reading each value
  std::vector<int> producer(nv, -1);
  for (uint32_t k = 0; k < g.op_count; ++k) {
    ops[k] = model_op(m, g.first_op + k);
    producer[local(ops[k].output)] = static_cast<int>(k);
    for (uint32_t i = 0; i < ops[k].input_count; ++i)
      consumers[local(ops[k].inputs[i])].push_back(k);
    if (ops[k].op == static_cast<uint32_t>(OpType::kConv2d)) q.is16 = false;
  }
  std::vector<bool> is_output(nv, false);
  for (uint32_t i = 0; i < g.output_count; ++i) is_output[local(g.outputs[i])] = true;

  // 1. calibration statistics
  if (calib.empty()) {
    *error = std::string("graph '") + g.name + "': no calibration rows";
    return false;
  }
  std::vector<Stats> stats(nv);
  for (uint32_t v = 0; v < nv; ++v) stats[v].abs_max.assign(fg.value(v).size(), 0.0);
  for (const auto& row : calib) {
    if (row.size() != g.input_count) {
      *error = std::string("graph '") + g.name + "': calibration rows have " +
               std::to_string(row.size()) + " inputs, the graph " + std::to_string(g.input_count);
      return false;
    }
    for (uint32_t i = 0; i < g.input_count; ++i) {
      if (row[i].size() != fg.value(local(g.inputs[i])).size()) {
        *error = std::string("graph '") + g.name + "': calibration input " + std::to_string(i) +
                 " has " + std::to_string(row[i].size()) + " elements, the graph wants " +
                 std::to_string(fg.value(local(g.inputs[i])).size());
        return false;
      }
    }
    fg.run(row);
    for (uint32_t v = 0; v < nv; ++v) {
      const std::vector<double>& x = fg.value(v);
      Stats& s = stats[v];
      for (size_t e = 0; e < x.size(); ++e) {
        if (!std::isfinite(x[e])) {
          *error = std::string("graph '") + g.name + "': value " + std::to_string(v) +
                   " is not finite on the calibration data (NaN or Inf in the checkpoint or data)";
          return false;
        }
        s.abs_max[e] = std::max(s.abs_max[e], std::fabs(x[e]));
        s.lo = std::min(s.lo, x[e]);
        s.hi = std::max(s.hi, x[e]);
      }
      if (options.percentile < 100.0 && s.samples.size() + x.size() <= kMaxSamplesPerValue) {
        s.samples.insert(s.samples.end(), x.begin(), x.end());
      }
    }
  }
  // the range a value's quantisation must cover
  const auto magnitude = [&](uint32_t v) {
    if (options.percentile >= 100.0)
      return *std::max_element(stats[v].abs_max.begin(), stats[v].abs_max.end());
    std::vector<double> a = stats[v].samples;
    for (double& x : a) x = std::fabs(x);
    return percentile_of(a, options.percentile);
  };
  const auto range = [&](uint32_t v, double* lo, double* hi) {
    *lo = stats[v].lo;
    *hi = stats[v].hi;
    if (options.percentile < 100.0) {
      *lo = std::min(0.0, percentile_of(stats[v].samples, 100.0 - options.percentile));
      *hi = std::max(0.0, percentile_of(stats[v].samples, options.percentile));
    }
  };

  // 2. a quantisation for every value, in op order
  q.quant.resize(nv);
  // A graph input read only by a diagonal fully connected layer (the observation normaliser)
  // takes one scale per element: the layer's per-row weight scales absorb them exactly, and raw
  // observations span orders of magnitude (a position of metres next to joint angles), so one
  // common scale would leave the small elements a few levels before the normaliser magnifies them.
  // a fully connected op with a square, diagonal weight matrix (the trainer's normaliser)
  const auto is_diagonal = [&](const OpView& o) {
    if (o.op != static_cast<uint32_t>(OpType::kFullyConnected)) return false;
    const TensorView wt = model_tensor(m, o.tensors[kSlotWeights]);
    const uint32_t n = wt.dims[0];
    if (wt.rank != 2 || wt.dims[1] != n) return false;
    const std::vector<double> W = tensor_as_double(m, o.tensors[kSlotWeights]);
    for (uint32_t r = 0; r < n; ++r) {
      for (uint32_t c = 0; c < n; ++c) {
        if (r != c && W[uint64_t{r} * n + c] != 0.0) return false;
      }
    }
    return true;
  };
  const auto read_by_diagonal = [&](uint32_t v) {
    return consumers[v].size() == 1 && !is_output[v] && is_diagonal(ops[consumers[v][0]]);
  };
  for (uint32_t i = 0; i < g.input_count; ++i) {
    const uint32_t v = local(g.inputs[i]);
    if (q.is16 && options.percentile >= 100.0 && read_by_diagonal(v)) {
      q.quant[v] = uniform_quant(stats[v].abs_max.size(), 0, 0);
      for (size_t e = 0; e < q.quant[v].scale.size(); ++e) {
        q.quant[v].scale[e] = s16_scale(options.headroom * stats[v].abs_max[e]);
      }
    } else if (q.is16) {
      q.quant[v] =
          uniform_quant(stats[v].abs_max.size(), s16_scale(options.headroom * magnitude(v)), 0);
    } else if (options.input_hi > 0) {
      q.quant[v] = s8_quant(stats[v].abs_max.size(), 0.0, options.input_hi);
    } else {
      double lo, hi;
      range(v, &lo, &hi);
      q.quant[v] = s8_quant(stats[v].abs_max.size(), lo, hi);
    }
  }
  // 16x8: the input magnitude beyond which the sole reader of v (a tanh or sigmoid) is within half
  // an output step of its limit; 0 when v has other readers or is a graph output
  const auto saturation_of_sole_reader = [&](uint32_t v) {
    if (is_output[v] || consumers[v].size() != 1) return 0.0;
    const uint32_t op = ops[consumers[v][0]].op;
    if (op == static_cast<uint32_t>(OpType::kTanh)) return kTanhSaturation;
    if (op == static_cast<uint32_t>(OpType::kSigmoid)) return kSigmoidSaturation;
    return 0.0;
  };
  q.clip.assign(nv, 0.0);
  // 8x8: a weighted op whose only reader is a relu takes the relu's range (and clamps at its zero)
  const auto fused_relu = [&](uint32_t k) -> int {
    const uint32_t v = local(ops[k].output);
    if (q.is16 || is_output[v] || consumers[v].size() != 1) return -1;
    const uint32_t c = consumers[v][0];
    return ops[c].op == static_cast<uint32_t>(OpType::kRelu)
               ? static_cast<int>(local(ops[c].output))
               : -1;
  };
  // A diagonal fully connected op (the trainer's observation normaliser) whose output only a
  // 16x16 fully connected layer reads.
  const auto diagonal_into_16x16 = [&](uint32_t k) {
    const uint32_t v = local(ops[k].output);
    if (!is_diagonal(ops[k]) || is_output[v] || consumers[v].size() != 1) return false;
    const OpView& c = ops[consumers[v][0]];
    return c.op == static_cast<uint32_t>(OpType::kFullyConnected) &&
           options.weights16.count(prefix_of(m, g, c, consumers[v][0])) != 0;
  };
  for (uint32_t k = 0; k < g.op_count; ++k) {
    const OpView& o = ops[k];
    const uint32_t v = local(o.output), x = local(o.inputs[0]);
    const size_t n = stats[v].abs_max.size();
    double lo, hi;
    switch (static_cast<OpType>(o.op)) {
      case OpType::kFullyConnected:
      case OpType::kConv2d: {
        const int relu = fused_relu(k);
        if (q.is16) {
          // feeding only a tanh or sigmoid: beyond its saturation the table's output moves by less
          // than half a step, so the range stops there and the table's 512 segments are spent
          // where the curve bends (its interpolation error grows with the segment width squared)
          double top = options.headroom * magnitude(v);
          const double cap = saturation_of_sole_reader(v);
          if (cap > 0 && top > cap) {
            top = cap;
            q.clip[v] = cap;
          }
          q.quant[v] = uniform_quant(n, s16_scale(top), 0);
          if (cap == 0 && diagonal_into_16x16(k)) {
            // the observation normaliser feeding a 16x16 layer: one scale per element, which that
            // layer folds into its weight columns with 16-bit precision to spare (one common scale
            // gave the small elements steps of 0.005 next to a position normalised to 80)
            for (size_t e = 0; e < n; ++e) {
              q.quant[v].scale[e] = s16_scale(options.headroom * stats[v].abs_max[e]);
            }
          }
        } else {
          range(relu >= 0 ? static_cast<uint32_t>(relu) : v, &lo, &hi);
          q.quant[v] = s8_quant(n, lo, hi);
        }
        break;
      }
      case OpType::kRelu:
        q.quant[v] = q.quant[x];
        break;
      case OpType::kTanh:
        q.quant[v] = q.is16 ? uniform_quant(n, 1.0 / 32768, 0) : uniform_quant(n, 1.0 / 128, 0);
        break;
      case OpType::kSigmoid:
        q.quant[v] = q.is16 ? uniform_quant(n, 1.0 / 32768, 0) : uniform_quant(n, 1.0 / 256, -128);
        break;
      case OpType::kElu:
        if (q.is16) {
          q.quant[v] = uniform_quant(n, s16_scale(options.headroom * magnitude(v)), 0);
        } else {
          range(v, &lo, &hi);
          q.quant[v] = s8_quant(n, lo, hi);
        }
        break;
      case OpType::kConcat:
        if (q.is16) {
          // one scale for the whole vector (the largest): separate scales folded into the next
          // layer's weights would quantise the small-scale columns (e.g. the skill z) coarsely.
          // Graph inputs read only here simply take it; other inputs are requantized to it.
          double common = 0;
          for (uint32_t i = 0; i < o.input_count; ++i) {
            const ValueQuant& part = q.quant[local(o.inputs[i])];
            common = std::max(common, *std::max_element(part.scale.begin(), part.scale.end()));
          }
          for (uint32_t i = 0; i < o.input_count; ++i) {
            const uint32_t in = local(o.inputs[i]);
            const bool graph_input = producer[in] < 0 && consumers[in].size() == 1;
            if (graph_input) q.quant[in] = uniform_quant(q.quant[in].scale.size(), common, 0);
          }
          q.quant[v] = uniform_quant(n, common, 0);
        } else {
          range(v, &lo, &hi);
          q.quant[v] = s8_quant(n, lo, hi);
        }
        break;
      case OpType::kRequantize:
        *error = "float graphs have no requantize op";
        return false;
    }
  }

  // 3. the integer graph
  const DType act = q.is16 ? DType::kS16 : DType::kS8;
  const int32_t act_lo = q.is16 ? -32768 : -128, act_hi = q.is16 ? 32767 : 127;
  q.int_graph = w.add_graph(g.name, false);
  q.int_value.resize(nv);
  q.layer_name.assign(nv, "input");
  q.compare_to.resize(nv);
  for (uint32_t v = 0; v < nv; ++v) q.compare_to[v] = v;
  q.weighted_layer.assign(nv, "");
  q.precision.assign(nv, "");
  q.weight_count.assign(nv, 0);
  // 8x8: a relu after a weighted op whose clamp already does its work is left out of the
  // integer graph; its output is the weighted op's (the relu would copy it, at ~10 % of a CNN)
  std::vector<bool> elided(nv, false);
  std::vector<uint32_t> alias_of(nv, 0);
  for (uint32_t k = 0; k < g.op_count; ++k) {
    const bool weighted = ops[k].op == static_cast<uint32_t>(OpType::kFullyConnected) ||
                          ops[k].op == static_cast<uint32_t>(OpType::kConv2d);
    const int relu = weighted ? fused_relu(k) : -1;
    if (relu < 0) continue;
    elided[static_cast<uint32_t>(relu)] = true;
    alias_of[static_cast<uint32_t>(relu)] = local(ops[k].output);
  }
  for (uint32_t v = 0; v < nv; ++v) {
    if (elided[v]) continue;
    const ValueView val = model_value(m, g.first_value + v);
    q.int_value[v] = w.add_value(q.int_graph, act, {val.dims[0], val.dims[1], val.dims[2]},
                                 q.quant[v].zero_point[0]);
  }
  for (uint32_t v = 0; v < nv; ++v) {
    if (elided[v]) q.int_value[v] = q.int_value[alias_of[v]];
  }
  // requantize `x` (int value of float value xf) to quantisation `to`; returns the new int value
  const auto add_requantize = [&](uint32_t xf, const ValueQuant& to, const std::string& prefix,
                                  uint32_t* result) -> bool {
    const ValueView val = model_value(m, g.first_value + xf);
    const uint32_t y =
        w.add_value(q.int_graph, act, {val.dims[0], val.dims[1], val.dims[2]}, to.zero_point[0]);
    OpSpec op{OpType::kRequantize, {q.int_value[xf]}, y};
    const ValueQuant& from = q.quant[xf];
    std::vector<double> M(from.scale.size());
    std::vector<int32_t> offset(from.scale.size());
    for (size_t e = 0; e < M.size(); ++e) {
      M[e] = std::min(from.scale[e] / to.scale[e], 1.999999);
      offset[e] = from.zero_point[e];
    }
    if (!add_requant_tensors(w, prefix, M, op, error)) return false;
    op.tensors[kSlotInputOffset] = w.add_tensor(prefix + ".offset", DType::kS32,
                                                {static_cast<uint32_t>(M.size())}, offset.data());
    op.act_min = act_lo;
    op.act_max = act_hi;
    w.add_op(q.int_graph, op);
    *result = y;
    return true;
  };

  for (uint32_t k = 0; k < g.op_count; ++k) {
    const OpView& o = ops[k];
    const uint32_t v = local(o.output);
    const std::string prefix = prefix_of(m, g, o, k);
    if (elided[v]) {
      q.layer_name[v] = "elided";  // the report compares the weighted op with this relu's value
      continue;
    }
    q.layer_name[v] = "op" + std::to_string(k) + " " + op_name(o.op);
    OpSpec op{static_cast<OpType>(o.op), {}, q.int_value[v]};
    for (uint32_t i = 0; i < o.input_count; ++i)
      op.inputs.push_back(q.int_value[local(o.inputs[i])]);
    const ValueQuant& out_q = q.quant[v];
    switch (static_cast<OpType>(o.op)) {
      case OpType::kFullyConnected:
      case OpType::kConv2d: {
        const uint32_t x = local(o.inputs[0]);
        const ValueQuant& in_q = q.quant[x];
        const bool conv = o.op == static_cast<uint32_t>(OpType::kConv2d);
        const TensorView wt = model_tensor(m, o.tensors[kSlotWeights]);
        const std::vector<double> W = tensor_as_double(m, o.tensors[kSlotWeights]);
        const std::vector<double> b = tensor_as_double(m, o.tensors[kSlotBias]);
        const uint32_t n = wt.dims[0];
        const uint64_t taps = wt.elements / n;
        if (conv && !uniform(in_q)) {
          *error = prefix + ": conv2d input needs one quantisation";
          return false;
        }
        const bool w16 = q.is16 && !conv && options.weights16.count(prefix) != 0;
        const double w_levels = w16 ? kS16Max : 127.0;
        q.weighted_layer[v] = prefix;
        q.precision[v] = w16 ? "16x16" : q.is16 ? "16x8" : "8x8";
        q.weight_count[v] = wt.elements;
        std::vector<int8_t> wq(w16 ? 0 : wt.elements);
        std::vector<int16_t> wq16(w16 ? wt.elements : 0);
        std::vector<double> M(n);
        std::vector<int64_t> bias64(n);
        std::vector<int32_t> bias32(n);
        for (uint32_t r = 0; r < n; ++r) {
          // one output scale, or one per row (a normaliser feeding a 16x16 layer)
          const double s_out = uniform(out_q) ? out_q.scale[0] : out_q.scale[r];
          // W'[r,k] = W[r,k] * input scale of element k (conv: one scale)
          double wmax = 0;
          for (uint64_t t = 0; t < taps; ++t) {
            const double e = in_q.scale[conv ? 0 : t];
            wmax = std::max(wmax, std::fabs(W[r * taps + t] * e));
          }
          double s_w = wmax > 0 ? wmax / w_levels : s_out;
          s_w = std::clamp(s_w, s_out * std::ldexp(1.0, -31), s_out * 1.999);  // M in domain
          M[r] = s_w / s_out;
          int64_t wsum = 0, wabs = 0;
          for (uint64_t t = 0; t < taps; ++t) {
            const double e = in_q.scale[conv ? 0 : t];
            const int64_t limit = w16 ? kWeightMax16x16 : 127;
            const int64_t wv =
                std::clamp<int64_t>(round_half_away(W[r * taps + t] * e / s_w), -limit, limit);
            if (w16) {
              wq16[r * taps + t] = static_cast<int16_t>(wv);
            } else {
              wq[r * taps + t] = static_cast<int8_t>(wv);
            }
            wsum += wv * (q.is16 ? 0 : in_q.zero_point[conv ? 0 : t]);
            wabs += wv < 0 ? -wv : wv;
          }
          const int64_t bq = round_half_away(b[r] / s_w) - wsum;  // 8x8: input zero point folded
          if (q.is16) {
            if (std::llabs(bq) + 32768 * wabs >= kAccBound16x8) {
              *error = prefix + ": channel " + std::to_string(r) +
                       " needs a bias beyond the 2^47 accumulator bound (bias too large for its "
                       "scale)";
              return false;
            }
            bias64[r] = bq;
          } else {
            if (std::llabs(bq) + 128 * wabs >= (int64_t{1} << 31)) {
              *error = prefix + ": channel " + std::to_string(r) +
                       " needs a bias beyond the int32 accumulator (bias too large for its scale)";
              return false;
            }
            bias32[r] = static_cast<int32_t>(bq);
          }
        }
        std::vector<uint32_t> wdims(wt.dims, wt.dims + wt.rank);
        op.tensors[kSlotWeights] =
            w16 ? w.add_tensor(prefix + ".weight", DType::kS16, wdims, wq16.data())
                : w.add_tensor(prefix + ".weight", DType::kS8, wdims, wq.data());
        op.tensors[kSlotBias] =
            q.is16 ? w.add_tensor(prefix + ".bias", DType::kS64, {n}, bias64.data())
                   : w.add_tensor(prefix + ".bias", DType::kS32, {n}, bias32.data());
        if (!add_requant_tensors(w, prefix, M, op, error)) return false;
        const int relu = fused_relu(k);
        op.act_min = relu >= 0 ? out_q.zero_point[0] : act_lo;
        if (relu >= 0) q.compare_to[v] = static_cast<uint32_t>(relu);
        op.act_max = act_hi;
        if (conv) {
          op.stride_h = o.stride_h;
          op.stride_w = o.stride_w;
          op.pad_h = o.pad_h;
          op.pad_w = o.pad_w;
        }
        break;
      }
      case OpType::kRelu:
        break;
      case OpType::kTanh:
      case OpType::kSigmoid:
      case OpType::kElu: {
        const uint32_t x = local(o.inputs[0]);
        ValueQuant in_q = q.quant[x];
        if (!uniform(in_q)) {  // tables need one input scale
          const double s = *std::max_element(in_q.scale.begin(), in_q.scale.end());
          in_q = uniform_quant(in_q.scale.size(), s, 0);
          uint32_t y;
          if (!add_requantize(x, in_q, prefix + ".in", &y)) return false;
          op.inputs[0] = y;
        }
        const Activation a = table_activation(o.op);
        if (q.is16) {
          const std::vector<int16_t> t = make_table_s16(a, in_q.scale[0], out_q.scale[0]);
          op.tensors[kSlotTable] =
              w.add_tensor(prefix + ".table", DType::kS16, {kTableEntriesS16}, t.data());
        } else {
          const std::vector<int8_t> t = make_table_s8(a, in_q.scale[0], in_q.zero_point[0],
                                                      out_q.scale[0], out_q.zero_point[0]);
          op.tensors[kSlotTable] =
              w.add_tensor(prefix + ".table", DType::kS8, {kTableEntriesS8}, t.data());
        }
        break;
      }
      case OpType::kConcat: {
        for (uint32_t i = 0; i < o.input_count; ++i) {
          const uint32_t x = local(o.inputs[i]);
          if (uniform(q.quant[x]) && q.quant[x].scale[0] == out_q.scale[0] &&
              q.quant[x].zero_point[0] == out_q.zero_point[0]) {
            continue;
          }
          if (!add_requantize(
                  x, uniform_quant(q.quant[x].scale.size(), out_q.scale[0], out_q.zero_point[0]),
                  prefix + ".in" + std::to_string(i), &op.inputs[i])) {
            return false;
          }
        }
      } break;
      case OpType::kRequantize:
        break;
    }
    w.add_op(q.int_graph, op);
  }
  std::vector<uint32_t> ins, outs;
  for (uint32_t i = 0; i < g.input_count; ++i) ins.push_back(q.int_value[local(g.inputs[i])]);
  for (uint32_t i = 0; i < g.output_count; ++i) outs.push_back(q.int_value[local(g.outputs[i])]);
  w.set_graph_io(q.int_graph, ins, outs);

  // 4. self-test vectors: the held-out rows, quantised
  const uint32_t vectors =
      static_cast<uint32_t>(std::min<size_t>(selftest_rows.size(), options.selftest_vectors));
  if (vectors) {
    std::vector<std::vector<uint8_t>> inputs(g.input_count);
    for (uint32_t r = 0; r < vectors; ++r) {
      for (uint32_t i = 0; i < g.input_count; ++i) {
        const std::vector<uint8_t> b = quantize_inputs(q, fg, i, selftest_rows[r][i]);
        inputs[i].insert(inputs[i].end(), b.begin(), b.end());
      }
    }
    w.add_selftest(q.int_graph, vectors, inputs);
  }
  *out = std::move(q);
  return true;
}

}  // namespace dodont::exporter
