// Adam with PyTorch's update order, and zero_grad / copy / Polyak helpers over parameter views.
#include "nn/adam.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace dodont::nn {
namespace {

using Arr = Eigen::Map<Eigen::ArrayXf>;

void check_same(const std::vector<ParamRef>& src, const std::vector<ParamRef>& dst,
                const char* what) {
  bool ok = src.size() == dst.size();
  for (size_t i = 0; ok && i < src.size(); ++i) ok = src[i].size == dst[i].size;
  if (!ok) {
    std::fprintf(stderr, "nn::%s: the two parameter lists differ in structure\n", what);
    std::abort();
  }
}

}  // namespace

Adam::Adam(std::vector<ParamRef> params, const AdamConfig& config)
    : params_(std::move(params)), config_(config) {
  m_.reserve(params_.size());
  v_.reserve(params_.size());
  for (const ParamRef& p : params_) {
    m_.push_back(Vector::Zero(p.size));
    v_.push_back(Vector::Zero(p.size));
  }
}

void Adam::step() {
  ++t_;
  const double t = static_cast<double>(t_);
  const double bias_correction1 = 1.0 - std::pow(config_.beta1, t);
  const double bias_correction2 = 1.0 - std::pow(config_.beta2, t);
  const float step_size = static_cast<float>(config_.lr / bias_correction1);
  const float bc2_sqrt = static_cast<float>(std::sqrt(bias_correction2));
  const float b1 = static_cast<float>(config_.beta1), b2 = static_cast<float>(config_.beta2);
  const float one_minus_b1 = static_cast<float>(1.0 - config_.beta1);
  const float one_minus_b2 = static_cast<float>(1.0 - config_.beta2);
  const float eps = static_cast<float>(config_.eps);
  for (size_t i = 0; i < params_.size(); ++i) {
    Arr p(params_[i].value, params_[i].size);
    Arr g(params_[i].grad, params_[i].size);
    Arr m(m_[i].data(), m_[i].size());
    Arr v(v_[i].data(), v_[i].size());
    m = m * b1 + g * one_minus_b1;
    // (1 - beta2) g g in addcmul's order
    v = v * b2 + (g * one_minus_b2) * g;
    p = p + (-step_size * m) / (v.sqrt() / bc2_sqrt + eps);
  }
}

void Adam::zero_grad() {
  nn::zero_grad(params_);
}

void zero_grad(const std::vector<ParamRef>& params) {
  for (const ParamRef& p : params) Arr(p.grad, p.size).setZero();
}

void copy_params(const std::vector<ParamRef>& src, const std::vector<ParamRef>& dst) {
  check_same(src, dst, "copy_params");
  for (size_t i = 0; i < src.size(); ++i) {
    Arr(dst[i].value, dst[i].size) = Arr(src[i].value, src[i].size);
  }
}

void polyak_update(const std::vector<ParamRef>& src, const std::vector<ParamRef>& dst, float tau) {
  check_same(src, dst, "polyak_update");
  for (size_t i = 0; i < src.size(); ++i) {
    Arr d(dst[i].value, dst[i].size);
    d = d * (1.0f - tau) + Arr(src[i].value, src[i].size) * tau;
  }
}

}  // namespace dodont::nn
