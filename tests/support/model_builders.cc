// Seeded builders of small quantised models (see model_builders.h).
#include "support/model_builders.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "dodont/quantization.h"

namespace dodont::testing {

using format::DType;
using format::OpType;

namespace {

std::vector<uint8_t> random_bytes(Rng& rng, DType dtype, uint64_t elements, int64_t lo,
                                  int64_t hi) {
  const size_t size = format::dtype_size(static_cast<uint32_t>(dtype));
  std::vector<uint8_t> b(elements * size);
  for (uint64_t i = 0; i < elements; ++i) {
    const int64_t v = rng.uniform(lo, hi);
    std::memcpy(b.data() + i * size, &v, size);  // little-endian: low bytes first
  }
  return b;
}

std::vector<int8_t> random_weights(Rng& rng, uint64_t n) {
  std::vector<int8_t> w(n);
  for (int8_t& x : w) x = static_cast<int8_t>(rng.uniform(-127, 127));
  return w;
}

// Per-channel multipliers that map an accumulator of standard deviation acc_sd to output_sd.
void add_requant(ModelWriter& w, const std::string& prefix, uint32_t n, double acc_sd,
                 double output_sd, Rng& rng, OpSpec& op) {
  std::vector<int32_t> mult(n), shift(n);
  for (uint32_t c = 0; c < n; ++c) {
    const double jitter = 0.75 + 0.5 * static_cast<double>(rng.uniform(0, 1000)) / 1000.0;
    if (!quantize_multiplier(output_sd / acc_sd * jitter, &mult[c], &shift[c])) std::abort();
  }
  op.tensors[format::kSlotMultiplier] =
      w.add_tensor(prefix + ".multiplier", DType::kS32, {n}, mult.data());
  op.tensors[format::kSlotShift] = w.add_tensor(prefix + ".shift", DType::kS32, {n}, shift.data());
}

// Adds a fully connected layer (16x8 when s16, 16x16 with w16 too, else 8x8; a 16x8 one's weights
// s8_blocked with `blocked`) and returns its output value.
uint32_t add_fc(ModelWriter& w, uint32_t g, const std::string& prefix, uint32_t input, uint32_t k,
                uint32_t n, DType dtype, double input_sd, double output_sd, bool relu,
                int32_t out_zp, Rng& rng, bool w16 = false, bool blocked = false) {
  const bool is16 = dtype == DType::kS16;
  const uint32_t out = w.add_value(g, dtype, {1, 1, n}, out_zp);
  OpSpec op{OpType::kFullyConnected, {input}, out};
  double weight_sd = 73.0;  // uniform in [-127, 127]
  if (w16) {
    std::vector<int16_t> weights(uint64_t{n} * k);
    for (int16_t& x : weights) x = static_cast<int16_t>(rng.uniform(-32767, 32767));
    op.tensors[format::kSlotWeights] =
        w.add_tensor(prefix + ".weight", DType::kS16, {n, k}, weights.data());
    weight_sd = 18918.0;  // uniform in [-32767, 32767]
  } else {
    const std::vector<int8_t> weights = random_weights(rng, uint64_t{n} * k);
    op.tensors[format::kSlotWeights] =
        blocked && is16 ? w.add_tensor(prefix + ".weight", DType::kS8Blocked, {n, k},
                                       pack_blocked_s8(weights.data(), n, k).data())
                        : w.add_tensor(prefix + ".weight", DType::kS8, {n, k}, weights.data());
  }
  const double acc_sd = std::sqrt(static_cast<double>(k)) * input_sd * weight_sd;
  const int64_t bias_range = static_cast<int64_t>(acc_sd);
  const std::vector<uint8_t> bias =
      random_bytes(rng, is16 ? DType::kS64 : DType::kS32, n, -bias_range, bias_range);
  op.tensors[format::kSlotBias] =
      w.add_tensor(prefix + ".bias", is16 ? DType::kS64 : DType::kS32, {n}, bias.data());
  add_requant(w, prefix, n, acc_sd, output_sd, rng, op);
  op.act_min = relu ? out_zp : (is16 ? -32768 : -128);
  op.act_max = is16 ? 32767 : 127;
  w.add_op(g, op);
  return out;
}

uint32_t add_table_op(ModelWriter& w, uint32_t g, const std::string& name, OpType type,
                      Activation a, uint32_t input, DType dtype, std::array<uint32_t, 3> dims,
                      double in_scale, int32_t in_zp, double out_scale, int32_t out_zp) {
  const uint32_t out = w.add_value(g, dtype, dims, out_zp);
  OpSpec op{type, {input}, out};
  if (dtype == DType::kS16) {
    const std::vector<int16_t> t = make_table_s16(a, in_scale, out_scale);
    op.tensors[format::kSlotTable] = w.add_tensor(name, DType::kS16, {513}, t.data());
  } else {
    const std::vector<int8_t> t = make_table_s8(a, in_scale, in_zp, out_scale, out_zp);
    op.tensors[format::kSlotTable] = w.add_tensor(name, DType::kS8, {256}, t.data());
  }
  op.act_min = dtype == DType::kS16 ? -32768 : -128;
  op.act_max = dtype == DType::kS16 ? 32767 : 127;
  w.add_op(g, op);
  return out;
}

}  // namespace

void add_mlp_policy(ModelWriter& w, const MlpSpec& spec, uint64_t seed) {
  Rng rng(seed);
  const uint32_t g = w.add_graph(spec.graph, false);
  const uint32_t obs = w.add_value(g, DType::kS16, {1, 1, spec.obs});
  const uint32_t skill = w.add_value(g, DType::kS16, {1, 1, spec.skill});
  uint32_t x = w.add_value(g, DType::kS16, {1, 1, spec.obs + spec.skill});
  w.add_op(g, OpSpec{OpType::kConcat, {obs, skill}, x});
  uint32_t k = spec.obs + spec.skill;
  double sd = 9000;  // uniform inputs in [-16384, 16384]
  const auto w16 = [&](size_t l) {
    return std::find(spec.layers16.begin(), spec.layers16.end(), l) != spec.layers16.end();
  };
  for (size_t l = 0; l < spec.hidden.size(); ++l) {
    x = add_fc(w, g, spec.graph + "/fc" + std::to_string(l), x, k, spec.hidden[l], DType::kS16, sd,
               6000, true, 0, rng, w16(l), spec.blocked);
    k = spec.hidden[l];
    sd = 4000;  // relu halves the spread
  }
  x = add_fc(w, g, spec.graph + "/fc" + std::to_string(spec.hidden.size()), x, k, spec.out,
             DType::kS16, sd, 8000, false, 0, rng, w16(spec.hidden.size()), spec.blocked);
  // tanh of an input with scale 2^-12 (|x| < 8), output scale 2^-15
  const uint32_t action =
      add_table_op(w, g, spec.graph + "/tanh.table", OpType::kTanh, Activation::kTanh, x,
                   DType::kS16, {1, 1, spec.out}, 1.0 / 4096, 0, 1.0 / 32768, 0);
  w.set_graph_io(g, {obs, skill}, {action});
  w.add_selftest(
      g, spec.selftest_vectors,
      {random_bytes(rng, DType::kS16, uint64_t{spec.selftest_vectors} * spec.obs, -16384, 16384),
       random_bytes(rng, DType::kS16, uint64_t{spec.selftest_vectors} * spec.skill, -16384,
                    16384)});
}

void add_cnn_scorer(ModelWriter& w, const CnnSpec& spec, uint64_t seed) {
  Rng rng(seed);
  const uint32_t g = w.add_graph(spec.graph, false);
  uint32_t h = spec.height, wd = spec.width, c = spec.channels;
  int32_t zp = -3;
  const uint32_t image = w.add_value(g, DType::kS8, {h, wd, c}, zp);
  uint32_t x = image;
  for (size_t l = 0; l < spec.conv_channels.size(); ++l) {
    const uint32_t co = spec.conv_channels[l];
    const uint32_t ho = (h + 2 * spec.pad - spec.kernel) / spec.stride + 1;
    const uint32_t wo = (wd + 2 * spec.pad - spec.kernel) / spec.stride + 1;
    const int32_t out_zp = -128;  // relu output: zero at the bottom of the range
    const uint32_t out = w.add_value(g, DType::kS8, {ho, wo, co}, out_zp);
    OpSpec op{OpType::kConv2d, {x}, out};
    const std::string prefix = spec.graph + "/conv" + std::to_string(l);
    const uint32_t taps = spec.kernel * spec.kernel * c;
    const std::vector<int8_t> weights = random_weights(rng, uint64_t{co} * taps);
    op.tensors[format::kSlotWeights] = w.add_tensor(
        prefix + ".weight", DType::kS8, {co, spec.kernel, spec.kernel, c}, weights.data());
    // bias with the input zero point folded in: bias' = bias - zp * sum(w)
    std::vector<int32_t> bias(co);
    for (uint32_t o = 0; o < co; ++o) {
      int32_t sum = 0;
      for (uint32_t t = 0; t < taps; ++t) sum += weights[uint64_t{o} * taps + t];
      bias[o] = static_cast<int32_t>(rng.uniform(-2000, 2000)) - zp * sum;
    }
    op.tensors[format::kSlotBias] = w.add_tensor(prefix + ".bias", DType::kS32, {co}, bias.data());
    add_requant(w, prefix, co, std::sqrt(static_cast<double>(taps)) * 60.0 * 73.0, 60, rng, op);
    op.act_min = out_zp;
    op.act_max = 127;
    op.stride_h = op.stride_w = static_cast<uint8_t>(spec.stride);
    op.pad_h = op.pad_w = static_cast<uint8_t>(spec.pad);
    w.add_op(g, op);
    x = out;
    h = ho;
    wd = wo;
    c = co;
    zp = out_zp;
  }
  uint32_t k = h * wd * c;
  for (size_t l = 0; l < spec.fc.size(); ++l) {
    // 8x8 fully connected; the random bias stands for one with the input zero point folded in
    x = add_fc(w, g, spec.graph + "/fc" + std::to_string(l), x, k, spec.fc[l], DType::kS8, 60, 50,
               true, -128, rng);
    k = spec.fc[l];
  }
  x = add_fc(w, g, spec.graph + "/fc" + std::to_string(spec.fc.size()), x, k, 1, DType::kS8, 50, 40,
             false, 0, rng);
  const uint32_t score =
      add_table_op(w, g, spec.graph + "/sigmoid.table", OpType::kSigmoid, Activation::kSigmoid, x,
                   DType::kS8, {1, 1, 1}, 1.0 / 16, 0, 1.0 / 256, -128);
  w.set_graph_io(g, {image}, {score});
  w.add_selftest(
      g, spec.selftest_vectors,
      {random_bytes(rng, DType::kS8,
                    uint64_t{spec.selftest_vectors} * spec.height * spec.width * spec.channels,
                    -128, 127)});
}

void add_every_op(ModelWriter& w, uint64_t seed) {
  Rng rng(seed);
  const uint32_t g = w.add_graph("safety", false);
  // raw s32 bus readings -> s16 model inputs (requantize with offsets)
  const uint32_t raw = w.add_value(g, DType::kS32, {1, 1, 12});
  const uint32_t obs = w.add_value(g, DType::kS16, {1, 1, 12});
  {
    OpSpec op{OpType::kRequantize, {raw}, obs};
    std::vector<int32_t> offset(12), mult(12), shift(12);
    for (int i = 0; i < 12; ++i) {
      offset[i] = static_cast<int32_t>(rng.uniform(30000, 35000));
      quantize_multiplier(0.5 + i * 0.1, &mult[i], &shift[i]);
    }
    op.tensors[format::kSlotInputOffset] =
        w.add_tensor("safety/in.offset", DType::kS32, {12}, offset.data());
    op.tensors[format::kSlotMultiplier] =
        w.add_tensor("safety/in.multiplier", DType::kS32, {12}, mult.data());
    op.tensors[format::kSlotShift] =
        w.add_tensor("safety/in.shift", DType::kS32, {12}, shift.data());
    op.act_min = -32768;
    op.act_max = 32767;
    w.add_op(g, op);
  }
  const uint32_t skill = w.add_value(g, DType::kS16, {1, 1, 4});
  const uint32_t cat = w.add_value(g, DType::kS16, {1, 1, 16});
  w.add_op(g, OpSpec{OpType::kConcat, {obs, skill}, cat});
  const uint32_t h0 =
      add_fc(w, g, "safety/fc0", cat, 16, 32, DType::kS16, 9000, 9000, false, 0, rng);
  const uint32_t r0 = w.add_value(g, DType::kS16, {1, 1, 32});
  w.add_op(g, OpSpec{OpType::kRelu, {h0}, r0});
  const uint32_t t0 = add_table_op(w, g, "safety/tanh16.table", OpType::kTanh, Activation::kTanh,
                                   r0, DType::kS16, {1, 1, 32}, 1.0 / 4096, 0, 1.0 / 32768, 0);
  const uint32_t s0 =
      add_table_op(w, g, "safety/sigmoid16.table", OpType::kSigmoid, Activation::kSigmoid, h0,
                   DType::kS16, {1, 1, 32}, 1.0 / 4096, 0, 1.0 / 32768, 0);
  const uint32_t e0 = add_table_op(w, g, "safety/elu16.table", OpType::kElu, Activation::kElu, h0,
                                   DType::kS16, {1, 1, 32}, 1.0 / 4096, 0, 1.0 / 4096, 0);
  const uint32_t cat16 = w.add_value(g, DType::kS16, {1, 1, 64});
  w.add_op(g, OpSpec{OpType::kConcat, {t0, s0}, cat16});
  const uint32_t h1 =
      add_fc(w, g, "safety/fc1", cat16, 64, 16, DType::kS16, 12000, 9000, false, 0, rng);
  // s16 -> s8 image of 2 x 2 x 4 for the 8x8 ops
  const uint32_t img = w.add_value(g, DType::kS8, {2, 2, 4}, 5);
  {
    OpSpec op{OpType::kRequantize, {h1}, img};
    std::vector<int32_t> mult(16), shift(16);
    for (int i = 0; i < 16; ++i) quantize_multiplier(1.0 / 128, &mult[i], &shift[i]);
    op.tensors[format::kSlotMultiplier] =
        w.add_tensor("safety/to8.multiplier", DType::kS32, {16}, mult.data());
    op.tensors[format::kSlotShift] =
        w.add_tensor("safety/to8.shift", DType::kS32, {16}, shift.data());
    op.act_min = -128;
    op.act_max = 127;
    w.add_op(g, op);
  }
  const uint32_t conv = w.add_value(g, DType::kS8, {2, 2, 3}, -2);
  {
    OpSpec op{OpType::kConv2d, {img}, conv};
    const std::vector<int8_t> weights = random_weights(rng, 3 * 3 * 3 * 4);
    op.tensors[format::kSlotWeights] =
        w.add_tensor("safety/conv.weight", DType::kS8, {3, 3, 3, 4}, weights.data());
    std::vector<int32_t> bias(3);
    for (int o = 0; o < 3; ++o) {
      int32_t sum = 0;
      for (int t = 0; t < 36; ++t) sum += weights[o * 36 + t];
      bias[o] = static_cast<int32_t>(rng.uniform(-500, 500)) - 5 * sum;
    }
    op.tensors[format::kSlotBias] = w.add_tensor("safety/conv.bias", DType::kS32, {3}, bias.data());
    add_requant(w, "safety/conv", 3, 6.0 * 50 * 73, 50, rng, op);
    op.act_min = -128;
    op.act_max = 127;
    op.stride_h = op.stride_w = 1;
    op.pad_h = op.pad_w = 1;
    w.add_op(g, op);
  }
  const uint32_t r8 = w.add_value(g, DType::kS8, {2, 2, 3}, -2);
  w.add_op(g, OpSpec{OpType::kRelu, {conv}, r8});
  const uint32_t t8 = add_table_op(w, g, "safety/tanh8.table", OpType::kTanh, Activation::kTanh, r8,
                                   DType::kS8, {1, 1, 12}, 1.0 / 32, -2, 1.0 / 128, 0);
  const uint32_t e8 = add_table_op(w, g, "safety/elu8.table", OpType::kElu, Activation::kElu, conv,
                                   DType::kS8, {1, 1, 12}, 1.0 / 32, -2, 1.0 / 32, -4);
  const uint32_t t8b = w.add_value(g, DType::kS8, {1, 1, 12}, -4);
  {
    // requantize tanh (scale 1/128, zp 0) to elu's (1/32, -4) so concat sees one quantisation
    OpSpec op{OpType::kRequantize, {t8}, t8b};
    std::vector<int32_t> mult(12), shift(12);
    for (int i = 0; i < 12; ++i) quantize_multiplier(0.25, &mult[i], &shift[i]);
    op.tensors[format::kSlotMultiplier] =
        w.add_tensor("safety/align.multiplier", DType::kS32, {12}, mult.data());
    op.tensors[format::kSlotShift] =
        w.add_tensor("safety/align.shift", DType::kS32, {12}, shift.data());
    op.act_min = -128;
    op.act_max = 127;
    w.add_op(g, op);
  }
  const uint32_t cat8 = w.add_value(g, DType::kS8, {1, 1, 24}, -4);
  w.add_op(g, OpSpec{OpType::kConcat, {t8b, e8}, cat8});
  const uint32_t h2 = add_fc(w, g, "safety/fc2", cat8, 24, 1, DType::kS8, 40, 30, false, 0, rng);
  const uint32_t score =
      add_table_op(w, g, "safety/sigmoid8.table", OpType::kSigmoid, Activation::kSigmoid, h2,
                   DType::kS8, {1, 1, 1}, 1.0 / 16, 0, 1.0 / 256, -128);
  w.set_graph_io(g, {raw, skill}, {score, e0});
  constexpr uint32_t kVectors = 16;
  w.add_selftest(g, kVectors,
                 {random_bytes(rng, DType::kS32, kVectors * 12, 0, 65535),
                  random_bytes(rng, DType::kS16, kVectors * 4, -32768, 32767)});
}

namespace {
std::vector<uint8_t> finish_or_die(const ModelWriter& w) {
  std::vector<uint8_t> bytes;
  std::string error;
  if (!w.finish(&bytes, &error)) {
    std::fprintf(stderr, "model_builders: %s\n", error.c_str());
    std::abort();
  }
  return bytes;
}
void common_meta(ModelWriter& w, const char* name) {
  w.set_string("dodont.kind", "deployable");
  w.set_string("dodont.producer", "dodont tests/support/model_builders");
  w.set_string("dodont.model_name", name);
}
}  // namespace

namespace {
std::vector<uint8_t> golden_policy(bool blocked) {
  ModelWriter w;
  common_meta(w, blocked ? "golden policy mlp, s8_blocked" : "golden policy mlp");
  MlpSpec spec;
  spec.obs = 20;
  spec.skill = 2;
  spec.hidden = {48, 40};
  spec.blocked = blocked;
  add_mlp_policy(w, spec, 1);
  return finish_or_die(w);
}
}  // namespace

std::vector<uint8_t> golden_policy_mlp() {
  return golden_policy(false);
}

std::vector<uint8_t> golden_policy_blocked() {
  return golden_policy(true);
}

std::vector<uint8_t> golden_cnn_scorer() {
  ModelWriter w;
  common_meta(w, "golden cnn scorer");
  add_cnn_scorer(w, CnnSpec{}, 2);
  return finish_or_die(w);
}

std::vector<uint8_t> golden_every_op() {
  ModelWriter w;
  common_meta(w, "golden every op");
  add_every_op(w, 3);
  MlpSpec spec;
  spec.obs = 6;
  spec.skill = 2;
  spec.hidden = {8};
  spec.out = 3;
  add_mlp_policy(w, spec, 4);
  return finish_or_die(w);
}

std::vector<uint8_t> golden_policy_mixed() {
  ModelWriter w;
  common_meta(w, "golden mixed-precision policy");
  MlpSpec spec;
  spec.obs = 17;  // odd K: ragged tails in every kernel set
  spec.skill = 2;
  spec.hidden = {48, 40};
  spec.layers16 = {0, 2};
  add_mlp_policy(w, spec, 5);
  return finish_or_die(w);
}

}  // namespace dodont::testing
