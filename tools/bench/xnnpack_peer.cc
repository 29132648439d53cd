// XNNPACK peers (Debian's 2022 snapshot, one thread): fp32 and qs8 fully connected MLPs and the
// fp32 CNN. Operators are created and set up once; a forward only runs them.
#include <xnnpack.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "peer.h"

namespace dodont::bench {
namespace {

template <typename T>
std::vector<T> random_values(std::mt19937& rng, uint64_t n, double lo, double hi) {
  std::uniform_real_distribution<double> d(lo, hi);
  std::vector<T> v(n + XNN_EXTRA_BYTES / sizeof(T) + 1);  // XNNPACK may read past the end
  for (T& x : v) x = static_cast<T>(d(rng));
  return v;
}

bool ok(xnn_status s, const char* what) {
  if (s == xnn_status_success) return true;
  std::fprintf(stderr, "dodont-bench-runtime: XNNPACK %s failed (status %d)\n", what,
               static_cast<int>(s));
  return false;
}

class XnnNet : public Peer {
 public:
  ~XnnNet() override {
    for (xnn_operator_t op : ops_) xnn_delete_operator(op);
  }
  void run() override {
    for (size_t i = 0; i < ops_.size(); ++i) {
      xnn_run_operator(ops_[i], nullptr);
      after(i);
    }
  }

 protected:
  virtual void after(size_t /*op*/) {}  // work between operators (the fp32 MLP's tanh)
  // One qs8 fully connected layer k -> n reading `in`, writing `out` (already sized).
  bool add_fc_qs8(uint32_t k, uint32_t n, int8_t in_zp, float in_scale, float w_scale,
                  const int8_t* weights, const int32_t* bias, int8_t out_zp, float out_scale,
                  const int8_t* in, int8_t* out) {
    xnn_operator_t op = nullptr;
    if (!ok(xnn_create_fully_connected_nc_qs8(k, n, k, n, in_zp, in_scale, w_scale, weights, bias,
                                              out_zp, out_scale, -128, 127, 0, &op),
            "create fully_connected_nc_qs8")) {
      return false;
    }
    ops_.push_back(op);
    return ok(xnn_setup_fully_connected_nc_qs8(op, 1, in, out, nullptr),
              "setup fully_connected_nc_qs8");
  }
  std::vector<xnn_operator_t> ops_;
};

class XnnMlpF32 final : public XnnNet {
 public:
  bool build(const std::vector<uint32_t>& dims) {
    std::mt19937 rng(7);
    bufs_.push_back(random_values<float>(rng, dims[0], -1, 1));
    for (size_t l = 0; l + 1 < dims.size(); ++l) {
      const double a = 1.5 / std::sqrt(static_cast<double>(dims[l]));
      weights_.push_back(random_values<float>(rng, uint64_t{dims[l]} * dims[l + 1], -a, a));
      biases_.push_back(random_values<float>(rng, dims[l + 1], -0.1, 0.1));
      bufs_.push_back(random_values<float>(rng, dims[l + 1], 0, 0));
      xnn_operator_t op = nullptr;
      if (!ok(xnn_create_fully_connected_nc_f32(dims[l], dims[l + 1], dims[l], dims[l + 1],
                                                weights_.back().data(), biases_.back().data(),
                                                -std::numeric_limits<float>::infinity(),
                                                std::numeric_limits<float>::infinity(), 0, &op),
              "create fully_connected_nc_f32")) {
        return false;
      }
      ops_.push_back(op);
      if (!ok(xnn_setup_fully_connected_nc_f32(op, 1, bufs_[l].data(), bufs_[l + 1].data(),
                                               nullptr),
              "setup fully_connected_nc_f32")) {
        return false;
      }
      sizes_.push_back(dims[l + 1]);
    }
    return true;
  }
  float output0() const override { return bufs_.back()[0]; }

 private:
  void after(size_t op) override {
    if (op + 1 < sizes_.size()) eigen_tanh_inplace(bufs_[op + 1].data(), sizes_[op]);
  }
  std::vector<std::vector<float>> weights_, biases_, bufs_;
  std::vector<uint32_t> sizes_;
};

// int8 activations with fixed scales: inputs 1/64, accumulators mapped to 1/32 (tanh's input),
// tanh output 1/128 as XNNPACK requires.
class XnnMlpQs8 final : public XnnNet {
 public:
  bool build(const std::vector<uint32_t>& dims) {
    std::mt19937 rng(8);
    bufs_.push_back(random_values<int8_t>(rng, dims[0], -100, 100));
    for (size_t l = 0; l + 1 < dims.size(); ++l) {
      const bool hidden = l + 2 < dims.size();
      const float in_scale = l == 0 ? 1.0f / 64 : 1.0f / 128;
      const float w_scale = 1.5f / std::sqrt(static_cast<float>(dims[l])) / 127;
      weights_.push_back(random_values<int8_t>(rng, uint64_t{dims[l]} * dims[l + 1], -127, 127));
      biases_.push_back(random_values<int32_t>(rng, dims[l + 1], -1000, 1000));
      bufs_.push_back(random_values<int8_t>(rng, dims[l + 1], 0, 0));
      if (!add_fc_qs8(dims[l], dims[l + 1], 0, in_scale, w_scale, weights_.back().data(),
                      biases_.back().data(), 0, 1.0f / 32, bufs_.end()[-2].data(),
                      bufs_.back().data())) {
        return false;
      }
      xnn_operator_t op = nullptr;
      if (hidden) {
        bufs_.push_back(random_values<int8_t>(rng, dims[l + 1], 0, 0));
        if (!ok(xnn_create_tanh_nc_qs8(dims[l + 1], dims[l + 1], dims[l + 1], 0, 1.0f / 32, 0,
                                       1.0f / 128, -128, 127, 0, &op),
                "create tanh_nc_qs8")) {
          return false;
        }
        ops_.push_back(op);
        if (!ok(xnn_setup_tanh_nc_qs8(op, 1, bufs_.end()[-2].data(), bufs_.back().data(), nullptr),
                "setup tanh_nc_qs8")) {
          return false;
        }
      }
    }
    return true;
  }
  float output0() const override { return bufs_.back()[0]; }

 private:
  std::vector<std::vector<int8_t>> weights_, bufs_;
  std::vector<std::vector<int32_t>> biases_;
};

class XnnCnnF32 final : public XnnNet {
 public:
  bool build(const CnnShape& s) {
    std::mt19937 rng(9);
    uint32_t h = s.height, w = s.width, c = s.channels;
    bufs_.push_back(random_values<float>(rng, uint64_t{h} * w * c, -1, 1));
    const float inf = std::numeric_limits<float>::infinity();
    for (uint32_t oc : s.conv) {
      const uint32_t taps = s.kernel * s.kernel * c;
      const double a = 1.5 / std::sqrt(static_cast<double>(taps));
      weights_.push_back(random_values<float>(rng, uint64_t{oc} * taps, -a, a));
      biases_.push_back(random_values<float>(rng, oc, -0.1, 0.1));
      const uint32_t oh = (h - s.kernel) / s.stride + 1, ow = (w - s.kernel) / s.stride + 1;
      bufs_.push_back(random_values<float>(rng, uint64_t{oh} * ow * oc, 0, 0));
      xnn_operator_t op = nullptr;
      if (!ok(xnn_create_convolution2d_nhwc_f32(0, 0, 0, 0, s.kernel, s.kernel, s.stride, s.stride,
                                                1, 1, 1, c, oc, c, oc, weights_.back().data(),
                                                biases_.back().data(), 0.0f, inf, 0, &op),
              "create convolution2d_nhwc_f32")) {
        return false;
      }
      ops_.push_back(op);
      if (!ok(xnn_setup_convolution2d_nhwc_f32(op, 1, h, w, bufs_.end()[-2].data(),
                                               bufs_.back().data(), nullptr),
              "setup convolution2d_nhwc_f32")) {
        return false;
      }
      h = oh, w = ow, c = oc;
    }
    uint32_t k = h * w * c;
    for (size_t l = 0; l < s.fc.size(); ++l) {
      const uint32_t n = s.fc[l];
      const double a = 1.5 / std::sqrt(static_cast<double>(k));
      weights_.push_back(random_values<float>(rng, uint64_t{n} * k, -a, a));
      biases_.push_back(random_values<float>(rng, n, -0.1, 0.1));
      bufs_.push_back(random_values<float>(rng, n, 0, 0));
      const bool last = l + 1 == s.fc.size();
      xnn_operator_t op = nullptr;
      if (!ok(xnn_create_fully_connected_nc_f32(k, n, k, n, weights_.back().data(),
                                                biases_.back().data(), last ? -inf : 0.0f, inf, 0,
                                                &op),
              "create fully_connected_nc_f32")) {
        return false;
      }
      ops_.push_back(op);
      if (!ok(xnn_setup_fully_connected_nc_f32(op, 1, bufs_.end()[-2].data(), bufs_.back().data(),
                                               nullptr),
              "setup fully_connected_nc_f32")) {
        return false;
      }
      k = n;
    }
    bufs_.push_back(random_values<float>(rng, k, 0, 0));
    xnn_operator_t op = nullptr;
    if (!ok(xnn_create_sigmoid_nc_f32(k, k, k, 0, &op), "create sigmoid_nc_f32")) return false;
    ops_.push_back(op);
    if (!ok(xnn_setup_sigmoid_nc_f32(op, 1, bufs_.end()[-2].data(), bufs_.back().data(), nullptr),
            "setup sigmoid_nc_f32")) {
      return false;
    }
    return true;
  }
  float output0() const override { return bufs_.back()[0]; }

 private:
  std::vector<std::vector<float>> weights_, biases_, bufs_;
};

// The CNN in XNNPACK's int8: qs8 convolutions and fully connected layers (8-bit activations,
// per-tensor scales, relu as the output clamp at the zero point, as ours), qs8 sigmoid.
class XnnCnnQs8 final : public XnnNet {
 public:
  bool build(const CnnShape& s) {
    std::mt19937 rng(10);
    uint32_t h = s.height, w = s.width, c = s.channels;
    bufs_.push_back(random_values<int8_t>(rng, uint64_t{h} * w * c, -128, 127));
    const float act_scale = 1.0f / 64;
    for (uint32_t oc : s.conv) {
      const uint32_t taps = s.kernel * s.kernel * c;
      const float w_scale = 1.5f / std::sqrt(static_cast<float>(taps)) / 127;
      weights_.push_back(random_values<int8_t>(rng, uint64_t{oc} * taps, -127, 127));
      biases_.push_back(random_values<int32_t>(rng, oc, -1000, 1000));
      const uint32_t oh = (h - s.kernel) / s.stride + 1, ow = (w - s.kernel) / s.stride + 1;
      bufs_.push_back(random_values<int8_t>(rng, uint64_t{oh} * ow * oc, 0, 0));
      xnn_operator_t op = nullptr;
      if (!ok(xnn_create_convolution2d_nhwc_qs8(0, 0, 0, 0, s.kernel, s.kernel, s.stride, s.stride,
                                                1, 1, 1, c, oc, c, oc, -128, act_scale, w_scale,
                                                weights_.back().data(), biases_.back().data(), -128,
                                                act_scale, -128, 127, 0, &op),
              "create convolution2d_nhwc_qs8")) {
        return false;
      }
      ops_.push_back(op);
      if (!ok(xnn_setup_convolution2d_nhwc_qs8(op, 1, h, w, bufs_.end()[-2].data(),
                                               bufs_.back().data(), nullptr),
              "setup convolution2d_nhwc_qs8")) {
        return false;
      }
      h = oh, w = ow, c = oc;
    }
    uint32_t k = h * w * c;
    for (size_t l = 0; l < s.fc.size(); ++l) {
      const uint32_t n = s.fc[l];
      const bool last = l + 1 == s.fc.size();
      const float w_scale = 1.5f / std::sqrt(static_cast<float>(k)) / 127;
      weights_.push_back(random_values<int8_t>(rng, uint64_t{n} * k, -127, 127));
      biases_.push_back(random_values<int32_t>(rng, n, -1000, 1000));
      bufs_.push_back(random_values<int8_t>(rng, n, 0, 0));
      // hidden layers clamp at the zero point: relu, as ours
      if (!add_fc_qs8(k, n, -128, act_scale, w_scale, weights_.back().data(), biases_.back().data(),
                      last ? 0 : -128, act_scale, bufs_.end()[-2].data(), bufs_.back().data())) {
        return false;
      }
      k = n;
    }
    bufs_.push_back(random_values<int8_t>(rng, k, 0, 0));
    xnn_operator_t op = nullptr;
    if (!ok(xnn_create_sigmoid_nc_qs8(k, k, k, 0, act_scale, -128, 1.0f / 256, -128, 127, 0, &op),
            "create sigmoid_nc_qs8")) {
      return false;
    }
    ops_.push_back(op);
    if (!ok(xnn_setup_sigmoid_nc_qs8(op, 1, bufs_.end()[-2].data(), bufs_.back().data(), nullptr),
            "setup sigmoid_nc_qs8")) {
      return false;
    }
    return true;
  }
  float output0() const override { return bufs_.back()[0]; }

 private:
  std::vector<std::vector<int8_t>> weights_, bufs_;
  std::vector<std::vector<int32_t>> biases_;
};

template <typename Net, typename Arg>
std::unique_ptr<Peer> make(const Arg& arg) {
  auto net = std::make_unique<Net>();
  if (!net->build(arg)) return nullptr;
  return net;
}

}  // namespace

bool xnnpack_init() {
  return ok(xnn_initialize(nullptr), "initialize");
}

std::unique_ptr<Peer> make_xnnpack_mlp_f32(const std::vector<uint32_t>& dims) {
  return make<XnnMlpF32>(dims);
}
std::unique_ptr<Peer> make_xnnpack_mlp_qs8(const std::vector<uint32_t>& dims) {
  return make<XnnMlpQs8>(dims);
}
std::unique_ptr<Peer> make_xnnpack_cnn_f32(const CnnShape& shape) {
  return make<XnnCnnF32>(shape);
}
std::unique_ptr<Peer> make_xnnpack_cnn_qs8(const CnnShape& shape) {
  return make<XnnCnnQs8>(shape);
}

}  // namespace dodont::bench
