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

// One weighted op (fully connected or conv2d) on its way to integers: the float weights and the
// quantisations around them in, the integer tensors out.
struct WeightedLayer {
  std::string prefix;
  const ValueQuant* in_q = nullptr;
  const ValueQuant* out_q = nullptr;
  std::vector<double> W, b;
  uint32_t n = 0;     // output channels (rows)
  uint64_t taps = 0;  // weights per row
  bool conv = false, w16 = false;
  std::vector<int8_t> wq;
  std::vector<int16_t> wq16;
  std::vector<double> M;  // per row: weight scale / output scale
  std::vector<int64_t> bias64;
  std::vector<int32_t> bias32;
};

// Row r of `l`: weights W'[r,t] = W[r,t] * (input scale of t) in the row's scale, the bias in the
// accumulator's units (8x8: the input zero point folded in) and the row's multiplier; false when
// the bias would overflow the accumulator.
bool quantize_weight_row(WeightedLayer& l, uint32_t r, bool is16, std::string* error) {
  const ValueQuant& in_q = *l.in_q;
  const ValueQuant& out_q = *l.out_q;
  const double w_levels = l.w16 ? kS16Max : 127.0;
  // one output scale, or one per row (a normaliser feeding a 16x16 layer)
  const double s_out = uniform(out_q) ? out_q.scale[0] : out_q.scale[r];
  // W'[r,k] = W[r,k] * input scale of element k (conv: one scale)
  double wmax = 0;
  for (uint64_t t = 0; t < l.taps; ++t) {
    const double e = in_q.scale[l.conv ? 0 : t];
    wmax = std::max(wmax, std::fabs(l.W[r * l.taps + t] * e));
  }
  double s_w = wmax > 0 ? wmax / w_levels : s_out;
  s_w = std::clamp(s_w, s_out * std::ldexp(1.0, -31), s_out * 1.999);  // M in domain
  l.M[r] = s_w / s_out;
  int64_t wsum = 0, wabs = 0;
  for (uint64_t t = 0; t < l.taps; ++t) {
    const double e = in_q.scale[l.conv ? 0 : t];
    const int64_t limit = l.w16 ? kWeightMax16x16 : 127;
    const int64_t wv =
        std::clamp<int64_t>(round_half_away(l.W[r * l.taps + t] * e / s_w), -limit, limit);
    if (l.w16) {
      l.wq16[r * l.taps + t] = static_cast<int16_t>(wv);
    } else {
      l.wq[r * l.taps + t] = static_cast<int8_t>(wv);
    }
    wsum += wv * (is16 ? 0 : in_q.zero_point[l.conv ? 0 : t]);
    wabs += wv < 0 ? -wv : wv;
  }
  const int64_t bq = round_half_away(l.b[r] / s_w) - wsum;  // 8x8: input zero point folded
  if (is16) {
    if (std::llabs(bq) + 32768 * wabs >= kAccBound16x8) {
      *error = l.prefix + ": channel " + std::to_string(r) +
               " needs a bias beyond the 2^47 accumulator bound (bias too large for its scale)";
      return false;
    }
    l.bias64[r] = bq;
  } else {
    if (std::llabs(bq) + 128 * wabs >= (int64_t{1} << 31)) {
      *error = l.prefix + ": channel " + std::to_string(r) +
               " needs a bias beyond the int32 accumulator (bias too large for its scale)";
      return false;
    }
    l.bias32[r] = static_cast<int32_t>(bq);
  }
  return true;
}

// The shared state of one graph's quantisation, step by step (quantize_graph): the float graph's
// structure (who writes and who reads each value), the calibration statistics, and the
// QuantizedGraph the steps fill in. Values are graph-local indices.
class GraphQuantizer {
 public:
  GraphQuantizer(FloatGraph& fg, const QuantizeOptions& options, ModelWriter& w)
      : fg_(fg),
        m_(fg.model()),
        g_(fg.graph()),
        options_(options),
        w_(w),
        nv_(g_.value_count),
        ops_(g_.op_count),
        consumers_(nv_),
        producer_(nv_, -1),
        is_output_(nv_, false) {
    q_.name = g_.name;
    for (uint32_t k = 0; k < g_.op_count; ++k) {
      ops_[k] = model_op(m_, g_.first_op + k);
      producer_[local(ops_[k].output)] = static_cast<int>(k);
      for (uint32_t i = 0; i < ops_[k].input_count; ++i)
        consumers_[local(ops_[k].inputs[i])].push_back(k);
      if (ops_[k].op == static_cast<uint32_t>(OpType::kConv2d)) q_.is16 = false;
    }
    for (uint32_t i = 0; i < g_.output_count; ++i) is_output_[local(g_.outputs[i])] = true;
    act_ = q_.is16 ? DType::kS16 : DType::kS8;
    act_lo_ = q_.is16 ? -32768 : -128;
    act_hi_ = q_.is16 ? 32767 : 127;
  }

  // 1. Calibration statistics: every value's range over the float graph run on the rows.
  bool calibrate_ranges(const InputRows& calib, std::string* error) {
    if (calib.empty()) {
      *error = std::string("graph '") + g_.name + "': no calibration rows";
      return false;
    }
    stats_.resize(nv_);
    for (uint32_t v = 0; v < nv_; ++v) stats_[v].abs_max.assign(fg_.value(v).size(), 0.0);
    for (const auto& row : calib) {
      if (!check_row(row, error)) return false;
      fg_.run(row);
      for (uint32_t v = 0; v < nv_; ++v) {
        const std::vector<double>& x = fg_.value(v);
        Stats& s = stats_[v];
        for (size_t e = 0; e < x.size(); ++e) {
          if (!std::isfinite(x[e])) {
            *error =
                std::string("graph '") + g_.name + "': value " + std::to_string(v) +
                " is not finite on the calibration data (NaN or Inf in the checkpoint or data)";
            return false;
          }
          s.abs_max[e] = std::max(s.abs_max[e], std::fabs(x[e]));
          s.lo = std::min(s.lo, x[e]);
          s.hi = std::max(s.hi, x[e]);
        }
        if (options_.percentile < 100.0 && s.samples.size() + x.size() <= kMaxSamplesPerValue) {
          s.samples.insert(s.samples.end(), x.begin(), x.end());
        }
      }
    }
    return true;
  }

  // 2a. The graph inputs' quantisation.
  // A graph input read only by a diagonal fully connected layer (the observation normaliser)
  // takes one scale per element: the layer's per-row weight scales absorb them exactly, and raw
  // observations span orders of magnitude (a position of metres next to joint angles), so one
  // common scale would leave the small elements a few levels before the normaliser magnifies them.
  void choose_input_quant() {
    q_.quant.resize(nv_);
    for (uint32_t i = 0; i < g_.input_count; ++i) {
      const uint32_t v = local(g_.inputs[i]);
      const size_t n = stats_[v].abs_max.size();
      if (q_.is16 && options_.percentile >= 100.0 && read_by_diagonal(v)) {
        q_.quant[v] = uniform_quant(n, 0, 0);
        for (size_t e = 0; e < q_.quant[v].scale.size(); ++e) {
          q_.quant[v].scale[e] = s16_scale(options_.headroom * stats_[v].abs_max[e]);
        }
      } else if (q_.is16) {
        q_.quant[v] = uniform_quant(n, s16_scale(options_.headroom * magnitude(v)), 0);
      } else if (options_.input_hi > 0) {
        q_.quant[v] = s8_quant(n, 0.0, options_.input_hi);
      } else {
        q_.quant[v] = s8_range_quant(v, v);
      }
    }
  }

  // 2b. Every op's output quantisation, in op order (a concat may still set its graph inputs').
  bool choose_op_quant(std::string* error) {
    q_.clip.assign(nv_, 0.0);
    for (uint32_t k = 0; k < g_.op_count; ++k) {
      const OpView& o = ops_[k];
      const uint32_t v = local(o.output), x = local(o.inputs[0]);
      const size_t n = stats_[v].abs_max.size();
      switch (static_cast<OpType>(o.op)) {
        case OpType::kFullyConnected:
        case OpType::kConv2d:
          choose_weighted_quant(k);
          break;
        case OpType::kRelu:
          q_.quant[v] = q_.quant[x];
          break;
        case OpType::kTanh:
          q_.quant[v] = q_.is16 ? uniform_quant(n, 1.0 / 32768, 0) : uniform_quant(n, 1.0 / 128, 0);
          break;
        case OpType::kSigmoid:
          q_.quant[v] =
              q_.is16 ? uniform_quant(n, 1.0 / 32768, 0) : uniform_quant(n, 1.0 / 256, -128);
          break;
        case OpType::kElu:
          q_.quant[v] = q_.is16 ? uniform_quant(n, s16_scale(options_.headroom * magnitude(v)), 0)
                                : s8_range_quant(v, v);
          break;
        case OpType::kConcat:
          choose_concat_quant(o);
          break;
        case OpType::kRequantize:
          *error = "float graphs have no requantize op";
          return false;
      }
    }
    return true;
  }

  // 3a. The integer graph and its values. 8x8: a relu after a weighted op whose clamp already
  // does its work is left out of the integer graph; its output is the weighted op's (the relu
  // would copy it, at ~10 % of a CNN).
  void add_integer_values() {
    q_.int_graph = w_.add_graph(g_.name, false);
    q_.int_value.resize(nv_);
    q_.layer_name.assign(nv_, "input");
    q_.compare_to.resize(nv_);
    for (uint32_t v = 0; v < nv_; ++v) q_.compare_to[v] = v;
    q_.weighted_layer.assign(nv_, "");
    q_.precision.assign(nv_, "");
    q_.weight_count.assign(nv_, 0);
    elided_.assign(nv_, false);
    std::vector<uint32_t> alias_of(nv_, 0);
    for (uint32_t k = 0; k < g_.op_count; ++k) {
      const bool weighted = ops_[k].op == static_cast<uint32_t>(OpType::kFullyConnected) ||
                            ops_[k].op == static_cast<uint32_t>(OpType::kConv2d);
      const int relu = weighted ? fused_relu(k) : -1;
      if (relu < 0) continue;
      elided_[static_cast<uint32_t>(relu)] = true;
      alias_of[static_cast<uint32_t>(relu)] = local(ops_[k].output);
    }
    for (uint32_t v = 0; v < nv_; ++v) {
      if (elided_[v]) continue;
      const ValueView val = model_value(m_, g_.first_value + v);
      q_.int_value[v] = w_.add_value(q_.int_graph, act_, {val.dims[0], val.dims[1], val.dims[2]},
                                     q_.quant[v].zero_point[0]);
    }
    for (uint32_t v = 0; v < nv_; ++v) {
      if (elided_[v]) q_.int_value[v] = q_.int_value[alias_of[v]];
    }
  }

  // 3b. The integer ops in float op order (with requantize ops before tables and concats whose
  // inputs' quantisation differs), then the graph's inputs and outputs.
  bool add_integer_ops(std::string* error) {
    for (uint32_t k = 0; k < g_.op_count; ++k) {
      const OpView& o = ops_[k];
      const uint32_t v = local(o.output);
      const std::string prefix = prefix_of(m_, g_, o, k);
      if (elided_[v]) {
        q_.layer_name[v] = "elided";  // the report compares the weighted op with this relu's value
        continue;
      }
      q_.layer_name[v] = "op" + std::to_string(k) + " " + op_name(o.op);
      OpSpec op{static_cast<OpType>(o.op), {}, q_.int_value[v]};
      for (uint32_t i = 0; i < o.input_count; ++i)
        op.inputs.push_back(q_.int_value[local(o.inputs[i])]);
      bool ok = true;
      switch (static_cast<OpType>(o.op)) {
        case OpType::kFullyConnected:
        case OpType::kConv2d:
          ok = add_weighted_tensors(k, prefix, op, error);
          break;
        case OpType::kTanh:
        case OpType::kSigmoid:
        case OpType::kElu:
          ok = add_table_tensor(o, prefix, op, error);
          break;
        case OpType::kConcat:
          ok = requantize_concat_inputs(o, prefix, op, error);
          break;
        case OpType::kRelu:
        case OpType::kRequantize:
          break;
      }
      if (!ok) return false;
      w_.add_op(q_.int_graph, op);
    }
    std::vector<uint32_t> ins, outs;
    for (uint32_t i = 0; i < g_.input_count; ++i) ins.push_back(q_.int_value[local(g_.inputs[i])]);
    for (uint32_t i = 0; i < g_.output_count; ++i)
      outs.push_back(q_.int_value[local(g_.outputs[i])]);
    w_.set_graph_io(q_.int_graph, ins, outs);
    return true;
  }

  // 4. Self-test vectors: the held-out rows, quantised.
  void write_self_tests(const InputRows& selftest_rows) {
    const uint32_t vectors =
        static_cast<uint32_t>(std::min<size_t>(selftest_rows.size(), options_.selftest_vectors));
    if (!vectors) return;
    std::vector<std::vector<uint8_t>> inputs(g_.input_count);
    for (uint32_t r = 0; r < vectors; ++r) {
      for (uint32_t i = 0; i < g_.input_count; ++i) {
        const std::vector<uint8_t> b = quantize_inputs(q_, fg_, i, selftest_rows[r][i]);
        inputs[i].insert(inputs[i].end(), b.begin(), b.end());
      }
    }
    w_.add_selftest(q_.int_graph, vectors, inputs);
  }

  QuantizedGraph& result() { return q_; }

 private:
  uint32_t local(uint32_t v) const { return v - g_.first_value; }

  // A calibration row has the graph's inputs, each of its size.
  bool check_row(const std::vector<std::vector<double>>& row, std::string* error) const {
    if (row.size() != g_.input_count) {
      *error = std::string("graph '") + g_.name + "': calibration rows have " +
               std::to_string(row.size()) + " inputs, the graph " + std::to_string(g_.input_count);
      return false;
    }
    for (uint32_t i = 0; i < g_.input_count; ++i) {
      if (row[i].size() != fg_.value(local(g_.inputs[i])).size()) {
        *error = std::string("graph '") + g_.name + "': calibration input " + std::to_string(i) +
                 " has " + std::to_string(row[i].size()) + " elements, the graph wants " +
                 std::to_string(fg_.value(local(g_.inputs[i])).size());
        return false;
      }
    }
    return true;
  }

  // The magnitude a value's 16x8 quantisation must cover.
  double magnitude(uint32_t v) const {
    if (options_.percentile >= 100.0)
      return *std::max_element(stats_[v].abs_max.begin(), stats_[v].abs_max.end());
    std::vector<double> a = stats_[v].samples;
    for (double& x : a) x = std::fabs(x);
    return percentile_of(a, options_.percentile);
  }

  // 8x8: value v quantised over the range calibrated for value `from` (v itself, or the relu that
  // reads it).
  ValueQuant s8_range_quant(uint32_t v, uint32_t from) const {
    double lo = stats_[from].lo, hi = stats_[from].hi;
    if (options_.percentile < 100.0) {
      lo = std::min(0.0, percentile_of(stats_[from].samples, 100.0 - options_.percentile));
      hi = std::max(0.0, percentile_of(stats_[from].samples, options_.percentile));
    }
    return s8_quant(stats_[v].abs_max.size(), lo, hi);
  }

  // A fully connected op with a square, diagonal weight matrix (the trainer's normaliser).
  bool is_diagonal(const OpView& o) const {
    if (o.op != static_cast<uint32_t>(OpType::kFullyConnected)) return false;
    const TensorView wt = model_tensor(m_, o.tensors[kSlotWeights]);
    const uint32_t n = wt.dims[0];
    if (wt.rank != 2 || wt.dims[1] != n) return false;
    const std::vector<double> W = tensor_as_double(m_, o.tensors[kSlotWeights]);
    for (uint32_t r = 0; r < n; ++r) {
      for (uint32_t c = 0; c < n; ++c) {
        if (r != c && W[uint64_t{r} * n + c] != 0.0) return false;
      }
    }
    return true;
  }

  bool read_by_diagonal(uint32_t v) const {
    return consumers_[v].size() == 1 && !is_output_[v] && is_diagonal(ops_[consumers_[v][0]]);
  }

  // 16x8: the input magnitude beyond which the sole reader of v (a tanh or sigmoid) is within half
  // an output step of its limit; 0 when v has other readers or is a graph output.
  double saturation_of_sole_reader(uint32_t v) const {
    if (is_output_[v] || consumers_[v].size() != 1) return 0.0;
    const uint32_t op = ops_[consumers_[v][0]].op;
    if (op == static_cast<uint32_t>(OpType::kTanh)) return kTanhSaturation;
    if (op == static_cast<uint32_t>(OpType::kSigmoid)) return kSigmoidSaturation;
    return 0.0;
  }

  // 8x8: a weighted op whose only reader is a relu takes the relu's range (and clamps at its
  // zero); the relu's output value, else -1.
  int fused_relu(uint32_t k) const {
    const uint32_t v = local(ops_[k].output);
    if (q_.is16 || is_output_[v] || consumers_[v].size() != 1) return -1;
    const uint32_t c = consumers_[v][0];
    return ops_[c].op == static_cast<uint32_t>(OpType::kRelu)
               ? static_cast<int>(local(ops_[c].output))
               : -1;
  }

  // A diagonal fully connected op (the trainer's observation normaliser) whose output only a
  // 16x16 fully connected layer reads.
  bool diagonal_into_16x16(uint32_t k) const {
    const uint32_t v = local(ops_[k].output);
    if (!is_diagonal(ops_[k]) || is_output_[v] || consumers_[v].size() != 1) return false;
    const OpView& c = ops_[consumers_[v][0]];
    return c.op == static_cast<uint32_t>(OpType::kFullyConnected) &&
           options_.weights16.count(prefix_of(m_, g_, c, consumers_[v][0])) != 0;
  }

  // The output quantisation of weighted op k.
  void choose_weighted_quant(uint32_t k) {
    const uint32_t v = local(ops_[k].output);
    const size_t n = stats_[v].abs_max.size();
    if (!q_.is16) {
      const int relu = fused_relu(k);
      q_.quant[v] = s8_range_quant(v, relu >= 0 ? static_cast<uint32_t>(relu) : v);
      return;
    }
    // feeding only a tanh or sigmoid: beyond its saturation the table's output moves by less
    // than half a step, so the range stops there and the table's 512 segments are spent
    // where the curve bends (its interpolation error grows with the segment width squared)
    double top = options_.headroom * magnitude(v);
    const double cap = saturation_of_sole_reader(v);
    if (cap > 0 && top > cap) {
      top = cap;
      q_.clip[v] = cap;
    }
    q_.quant[v] = uniform_quant(n, s16_scale(top), 0);
    if (cap == 0 && diagonal_into_16x16(k)) {
      // the observation normaliser feeding a 16x16 layer: one scale per element, which that
      // layer folds into its weight columns with 16-bit precision to spare (one common scale
      // gave the small elements steps of 0.005 next to a position normalised to 80)
      for (size_t e = 0; e < n; ++e) {
        q_.quant[v].scale[e] = s16_scale(options_.headroom * stats_[v].abs_max[e]);
      }
    }
  }

  // The output quantisation of a concat.
  void choose_concat_quant(const OpView& o) {
    const uint32_t v = local(o.output);
    const size_t n = stats_[v].abs_max.size();
    if (!q_.is16) {
      q_.quant[v] = s8_range_quant(v, v);
      return;
    }
    // one scale for the whole vector (the largest): separate scales folded into the next
    // layer's weights would quantise the small-scale columns (e.g. the skill z) coarsely.
    // Graph inputs read only here simply take it; other inputs are requantized to it.
    double common = 0;
    for (uint32_t i = 0; i < o.input_count; ++i) {
      const ValueQuant& part = q_.quant[local(o.inputs[i])];
      common = std::max(common, *std::max_element(part.scale.begin(), part.scale.end()));
    }
    for (uint32_t i = 0; i < o.input_count; ++i) {
      const uint32_t in = local(o.inputs[i]);
      const bool graph_input = producer_[in] < 0 && consumers_[in].size() == 1;
      if (graph_input) q_.quant[in] = uniform_quant(q_.quant[in].scale.size(), common, 0);
    }
    q_.quant[v] = uniform_quant(n, common, 0);
  }

  // A requantize op from float value xf's integer value to quantisation `to`; *result is the new
  // integer value.
  bool add_requantize(uint32_t xf, const ValueQuant& to, const std::string& prefix,
                      uint32_t* result, std::string* error) {
    const ValueView val = model_value(m_, g_.first_value + xf);
    const uint32_t y =
        w_.add_value(q_.int_graph, act_, {val.dims[0], val.dims[1], val.dims[2]}, to.zero_point[0]);
    OpSpec op{OpType::kRequantize, {q_.int_value[xf]}, y};
    const ValueQuant& from = q_.quant[xf];
    std::vector<double> M(from.scale.size());
    std::vector<int32_t> offset(from.scale.size());
    for (size_t e = 0; e < M.size(); ++e) {
      M[e] = std::min(from.scale[e] / to.scale[e], 1.999999);
      offset[e] = from.zero_point[e];
    }
    if (!add_requant_tensors(w_, prefix, M, op, error)) return false;
    op.tensors[kSlotInputOffset] = w_.add_tensor(prefix + ".offset", DType::kS32,
                                                 {static_cast<uint32_t>(M.size())}, offset.data());
    op.act_min = act_lo_;
    op.act_max = act_hi_;
    w_.add_op(q_.int_graph, op);
    *result = y;
    return true;
  }

  // Weighted op k: its integer weights (int8, or int16 for a 16x16 layer), bias and requantisation
  // into the output's scale, folded into one op with the relu it may stand for.
  bool add_weighted_tensors(uint32_t k, const std::string& prefix, OpSpec& op, std::string* error) {
    const OpView& o = ops_[k];
    const uint32_t v = local(o.output);
    WeightedLayer l;
    l.prefix = prefix;
    l.in_q = &q_.quant[local(o.inputs[0])];
    l.out_q = &q_.quant[v];
    l.conv = o.op == static_cast<uint32_t>(OpType::kConv2d);
    const TensorView wt = model_tensor(m_, o.tensors[kSlotWeights]);
    l.W = tensor_as_double(m_, o.tensors[kSlotWeights]);
    l.b = tensor_as_double(m_, o.tensors[kSlotBias]);
    l.n = wt.dims[0];
    l.taps = wt.elements / l.n;
    if (l.conv && !uniform(*l.in_q)) {
      *error = prefix + ": conv2d input needs one quantisation";
      return false;
    }
    l.w16 = q_.is16 && !l.conv && options_.weights16.count(prefix) != 0;
    q_.weighted_layer[v] = prefix;
    q_.precision[v] = l.w16 ? "16x16" : q_.is16 ? "16x8" : "8x8";
    q_.weight_count[v] = wt.elements;
    l.wq.resize(l.w16 ? 0 : wt.elements);
    l.wq16.resize(l.w16 ? wt.elements : 0);
    l.M.resize(l.n);
    l.bias64.resize(l.n);
    l.bias32.resize(l.n);
    for (uint32_t r = 0; r < l.n; ++r) {
      if (!quantize_weight_row(l, r, q_.is16, error)) return false;
    }
    std::vector<uint32_t> wdims(wt.dims, wt.dims + wt.rank);
    if (l.w16) {
      op.tensors[kSlotWeights] =
          w_.add_tensor(prefix + ".weight", DType::kS16, wdims, l.wq16.data());
    } else if (q_.is16 && !l.conv &&
               blocked_weights_pay(l.n)) {  // channels in lanes (FORMAT.md 1.2)
      const uint32_t taps = static_cast<uint32_t>(l.taps);
      op.tensors[kSlotWeights] = w_.add_tensor(prefix + ".weight", DType::kS8Blocked, {l.n, taps},
                                               pack_blocked_s8(l.wq.data(), l.n, taps).data());
    } else {
      op.tensors[kSlotWeights] = w_.add_tensor(prefix + ".weight", DType::kS8, wdims, l.wq.data());
    }
    op.tensors[kSlotBias] =
        q_.is16 ? w_.add_tensor(prefix + ".bias", DType::kS64, {l.n}, l.bias64.data())
                : w_.add_tensor(prefix + ".bias", DType::kS32, {l.n}, l.bias32.data());
    if (!add_requant_tensors(w_, prefix, l.M, op, error)) return false;
    const int relu = fused_relu(k);
    op.act_min = relu >= 0 ? l.out_q->zero_point[0] : act_lo_;
    if (relu >= 0) q_.compare_to[v] = static_cast<uint32_t>(relu);
    op.act_max = act_hi_;
    if (l.conv) {
      op.stride_h = o.stride_h;
      op.stride_w = o.stride_w;
      op.pad_h = o.pad_h;
      op.pad_w = o.pad_w;
    }
    return true;
  }

  // A tanh, sigmoid or elu: its lookup table, after a requantize to one input scale if needed.
  bool add_table_tensor(const OpView& o, const std::string& prefix, OpSpec& op,
                        std::string* error) {
    const uint32_t x = local(o.inputs[0]);
    const ValueQuant& out_q = q_.quant[local(o.output)];
    ValueQuant in_q = q_.quant[x];
    if (!uniform(in_q)) {  // tables need one input scale
      const double s = *std::max_element(in_q.scale.begin(), in_q.scale.end());
      in_q = uniform_quant(in_q.scale.size(), s, 0);
      uint32_t y;
      if (!add_requantize(x, in_q, prefix + ".in", &y, error)) return false;
      op.inputs[0] = y;
    }
    const Activation a = table_activation(o.op);
    if (q_.is16) {
      const std::vector<int16_t> t = make_table_s16(a, in_q.scale[0], out_q.scale[0]);
      op.tensors[kSlotTable] =
          w_.add_tensor(prefix + ".table", DType::kS16, {kTableEntriesS16}, t.data());
    } else {
      const std::vector<int8_t> t =
          make_table_s8(a, in_q.scale[0], in_q.zero_point[0], out_q.scale[0], out_q.zero_point[0]);
      op.tensors[kSlotTable] =
          w_.add_tensor(prefix + ".table", DType::kS8, {kTableEntriesS8}, t.data());
    }
    return true;
  }

  // A concat: every input not already in the output's quantisation is requantized to it.
  bool requantize_concat_inputs(const OpView& o, const std::string& prefix, OpSpec& op,
                                std::string* error) {
    const ValueQuant& out_q = q_.quant[local(o.output)];
    for (uint32_t i = 0; i < o.input_count; ++i) {
      const uint32_t x = local(o.inputs[i]);
      if (uniform(q_.quant[x]) && q_.quant[x].scale[0] == out_q.scale[0] &&
          q_.quant[x].zero_point[0] == out_q.zero_point[0]) {
        continue;
      }
      if (!add_requantize(
              x, uniform_quant(q_.quant[x].scale.size(), out_q.scale[0], out_q.zero_point[0]),
              prefix + ".in" + std::to_string(i), &op.inputs[i], error)) {
        return false;
      }
    }
    return true;
  }

  FloatGraph& fg_;
  const Model& m_;
  const GraphView& g_;
  const QuantizeOptions& options_;
  ModelWriter& w_;
  const uint32_t nv_;
  std::vector<OpView> ops_;
  std::vector<std::vector<uint32_t>> consumers_;  // op indices reading each value
  std::vector<int> producer_;                     // the op writing each value, -1: graph input
  std::vector<bool> is_output_;
  std::vector<Stats> stats_;
  std::vector<bool> elided_;  // relus left out of the integer graph (add_integer_values)
  DType act_ = DType::kS16;
  int32_t act_lo_ = 0, act_hi_ = 0;
  QuantizedGraph q_;
};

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
  GraphQuantizer gq(fg, options, w);
  if (!gq.calibrate_ranges(calib, error)) return false;
  gq.choose_input_quant();
  if (!gq.choose_op_quant(error)) return false;
  gq.add_integer_values();
  if (!gq.add_integer_ops(error)) return false;
  gq.write_self_tests(selftest_rows);
  *out = std::move(gq.result());
  return true;
}

}  // namespace dodont::exporter
