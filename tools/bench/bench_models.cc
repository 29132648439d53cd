// Builders of the benchmark's integer models (bench_models.h): random weights, biases and
// per-channel requantisation scaled so that activations use their range without saturating.
#include "bench_models.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "dodont/model_writer.h"
#include "dodont/quantization.h"

namespace dodont::bench {
namespace {

using format::DType;
using format::OpType;

constexpr double kWeightSd = 73.3;     // uniform in [-127, 127]
constexpr double kWeightSd16 = 18918;  // uniform in [-32767, 32767] (16x16)

struct Builder {
  ModelWriter w;
  std::mt19937_64 rng;
  uint32_t g = 0;

  int64_t uniform(int64_t lo, int64_t hi) {
    return std::uniform_int_distribution<int64_t>(lo, hi)(rng);
  }
  std::vector<int8_t> weights(uint64_t n) {
    std::vector<int8_t> v(n);
    for (int8_t& x : v) x = static_cast<int8_t>(uniform(-127, 127));
    return v;
  }
  // per-channel multipliers mapping an accumulator of spread acc_sd to out_sd
  void requant(const std::string& name, uint32_t n, double acc_sd, double out_sd, OpSpec& op) {
    std::vector<int32_t> m(n), s(n);
    for (uint32_t i = 0; i < n; ++i) {
      const double jitter = 0.8 + 0.4 * static_cast<double>(uniform(0, 1000)) / 1000.0;
      if (!quantize_multiplier(out_sd / acc_sd * jitter, &m[i], &s[i])) std::abort();
    }
    op.tensors[format::kSlotMultiplier] =
        w.add_tensor(name + ".multiplier", DType::kS32, {n}, m.data());
    op.tensors[format::kSlotShift] = w.add_tensor(name + ".shift", DType::kS32, {n}, s.data());
  }
  std::vector<uint8_t> finish(uint32_t input, uint32_t output, uint64_t input_bytes, bool is16) {
    w.set_graph_io(g, {input}, {output});
    std::vector<uint8_t> selftest(input_bytes);
    for (uint64_t i = 0; i < input_bytes; i += is16 ? 2 : 1) {
      const int64_t v = is16 ? uniform(-16384, 16384) : uniform(-128, 127);
      selftest[i] = static_cast<uint8_t>(v);
      if (is16) selftest[i + 1] = static_cast<uint8_t>(v >> 8);
    }
    w.add_selftest(g, 1, {selftest});
    std::vector<uint8_t> bytes;
    std::string error;
    if (!w.finish(&bytes, &error)) {
      std::fprintf(stderr, "dodont-bench-runtime: cannot build a model: %s\n", error.c_str());
      std::exit(1);
    }
    return bytes;
  }
};

}  // namespace

std::vector<uint8_t> build_mlp_16x8(const std::vector<uint32_t>& dims, uint64_t seed,
                                    const std::vector<uint32_t>& layers16, bool row_major) {
  Builder b{{}, std::mt19937_64(seed)};
  b.g = b.w.add_graph("policy", false);
  const uint32_t input = b.w.add_value(b.g, DType::kS16, {1, 1, dims[0]});
  uint32_t x = input;
  double sd = 9000;  // inputs spread over [-16384, 16384]
  for (size_t l = 0; l + 1 < dims.size(); ++l) {
    const uint32_t k = dims[l], n = dims[l + 1];
    const bool hidden = l + 2 < dims.size();
    const std::string name = "policy/fc" + std::to_string(l);
    const uint32_t y = b.w.add_value(b.g, DType::kS16, {1, 1, n});
    OpSpec op{OpType::kFullyConnected, {x}, y};
    const bool w16 = std::find(layers16.begin(), layers16.end(), l) != layers16.end();
    if (w16) {
      std::vector<int16_t> wt(uint64_t{n} * k);
      for (int16_t& v : wt) v = static_cast<int16_t>(b.uniform(-32767, 32767));
      op.tensors[format::kSlotWeights] =
          b.w.add_tensor(name + ".weight", DType::kS16, {n, k}, wt.data());
    } else {
      const std::vector<int8_t> wt = b.weights(uint64_t{n} * k);
      op.tensors[format::kSlotWeights] =
          row_major || !blocked_weights_pay(n)
              ? b.w.add_tensor(name + ".weight", DType::kS8, {n, k}, wt.data())
              : b.w.add_tensor(name + ".weight", DType::kS8Blocked, {n, k},
                               pack_blocked_s8(wt.data(), n, k).data());
    }
    const double acc_sd = std::sqrt(static_cast<double>(k)) * sd * (w16 ? kWeightSd16 : kWeightSd);
    std::vector<int64_t> bias(n);
    for (int64_t& v : bias)
      v = b.uniform(-static_cast<int64_t>(acc_sd), static_cast<int64_t>(acc_sd));
    op.tensors[format::kSlotBias] = b.w.add_tensor(name + ".bias", DType::kS64, {n}, bias.data());
    // hidden: tanh input with scale 2^-12 and spread 1.0; output: spread 8000
    b.requant(name, n, acc_sd, hidden ? 4096 : 8000, op);
    op.act_min = -32768;
    op.act_max = 32767;
    b.w.add_op(b.g, op);
    x = y;
    if (hidden) {
      const uint32_t t = b.w.add_value(b.g, DType::kS16, {1, 1, n});
      OpSpec tanh{OpType::kTanh, {x}, t};
      const std::vector<int16_t> table = make_table_s16(Activation::kTanh, 1.0 / 4096, 1.0 / 32768);
      tanh.tensors[format::kSlotTable] =
          b.w.add_tensor(name + ".tanh", DType::kS16, {513}, table.data());
      tanh.act_min = -32768;
      tanh.act_max = 32767;
      b.w.add_op(b.g, tanh);
      x = t;
      sd = 0.6 * 32768;  // tanh of a unit-spread input
    }
  }
  return b.finish(input, x, uint64_t{dims[0]} * 2, true);
}

std::vector<uint8_t> build_cnn_8x8(const CnnShape& s, uint64_t seed) {
  Builder b{{}, std::mt19937_64(seed)};
  b.g = b.w.add_graph("scorer", false);
  uint32_t h = s.height, wd = s.width, c = s.channels;
  int32_t zp = -3;
  const uint32_t input = b.w.add_value(b.g, DType::kS8, {h, wd, c}, zp);
  uint32_t x = input;
  for (size_t l = 0; l < s.conv.size(); ++l) {
    const uint32_t oc = s.conv[l];
    const uint32_t oh = (h - s.kernel) / s.stride + 1, ow = (wd - s.kernel) / s.stride + 1;
    const int32_t out_zp = -128;  // relu output starts at the bottom of the range
    const uint32_t y = b.w.add_value(b.g, DType::kS8, {oh, ow, oc}, out_zp);
    OpSpec op{OpType::kConv2d, {x}, y};
    const std::string name = "scorer/conv" + std::to_string(l);
    const uint32_t taps = s.kernel * s.kernel * c;
    const std::vector<int8_t> wt = b.weights(uint64_t{oc} * taps);
    op.tensors[format::kSlotWeights] =
        b.w.add_tensor(name + ".weight", DType::kS8, {oc, s.kernel, s.kernel, c}, wt.data());
    std::vector<int32_t> bias(oc);  // input zero point folded in: bias - zp * sum(w)
    for (uint32_t o = 0; o < oc; ++o) {
      int32_t sum = 0;
      for (uint32_t t = 0; t < taps; ++t) sum += wt[uint64_t{o} * taps + t];
      bias[o] = static_cast<int32_t>(b.uniform(-2000, 2000)) - zp * sum;
    }
    op.tensors[format::kSlotBias] = b.w.add_tensor(name + ".bias", DType::kS32, {oc}, bias.data());
    b.requant(name, oc, std::sqrt(static_cast<double>(taps)) * 60.0 * kWeightSd, 60, op);
    op.act_min = out_zp;
    op.act_max = 127;
    op.stride_h = op.stride_w = static_cast<uint8_t>(s.stride);
    b.w.add_op(b.g, op);
    x = y, h = oh, wd = ow, c = oc, zp = out_zp;
  }
  uint32_t k = h * wd * c;
  for (size_t l = 0; l < s.fc.size(); ++l) {
    const uint32_t n = s.fc[l];
    const bool last = l + 1 == s.fc.size();
    const int32_t out_zp = last ? 0 : -128;
    const uint32_t y = b.w.add_value(b.g, DType::kS8, {1, 1, n}, out_zp);
    OpSpec op{OpType::kFullyConnected, {x}, y};
    const std::string name = "scorer/fc" + std::to_string(l);
    const std::vector<int8_t> wt = b.weights(uint64_t{n} * k);
    op.tensors[format::kSlotWeights] =
        b.w.add_tensor(name + ".weight", DType::kS8, {n, k}, wt.data());
    std::vector<int32_t> bias(n);
    for (uint32_t o = 0; o < n; ++o) {
      int32_t sum = 0;
      for (uint32_t t = 0; t < k; ++t) sum += wt[uint64_t{o} * k + t];
      bias[o] = static_cast<int32_t>(b.uniform(-2000, 2000)) - zp * sum;
    }
    op.tensors[format::kSlotBias] = b.w.add_tensor(name + ".bias", DType::kS32, {n}, bias.data());
    b.requant(name, n, std::sqrt(static_cast<double>(k)) * 60.0 * kWeightSd, last ? 40 : 60, op);
    op.act_min = last ? -128 : out_zp;
    op.act_max = 127;
    b.w.add_op(b.g, op);
    x = y, k = n, zp = out_zp;
  }
  const uint32_t score = b.w.add_value(b.g, DType::kS8, {1, 1, k}, -128);
  OpSpec sig{OpType::kSigmoid, {x}, score};
  const std::vector<int8_t> table =
      make_table_s8(Activation::kSigmoid, 1.0 / 16, 0, 1.0 / 256, -128);
  sig.tensors[format::kSlotTable] =
      b.w.add_tensor("scorer/sigmoid", DType::kS8, {256}, table.data());
  sig.act_min = -128;
  sig.act_max = 127;
  b.w.add_op(b.g, sig);
  return b.finish(input, score, uint64_t{s.height} * s.width * s.channels, false);
}

uint64_t mlp_macs(const std::vector<uint32_t>& dims) {
  uint64_t macs = 0;
  for (size_t l = 0; l + 1 < dims.size(); ++l) macs += uint64_t{dims[l]} * dims[l + 1];
  return macs;
}

uint64_t cnn_macs(const CnnShape& s) {
  uint64_t macs = 0;
  uint32_t h = s.height, w = s.width, c = s.channels;
  for (uint32_t oc : s.conv) {
    const uint32_t oh = (h - s.kernel) / s.stride + 1, ow = (w - s.kernel) / s.stride + 1;
    macs += uint64_t{oh} * ow * oc * s.kernel * s.kernel * c;
    h = oh, w = ow, c = oc;
  }
  uint64_t k = uint64_t{h} * w * c;
  for (uint32_t n : s.fc) {
    macs += k * n;
    k = n;
  }
  return macs;
}

}  // namespace dodont::bench
