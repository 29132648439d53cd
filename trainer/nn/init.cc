// Xavier (Glorot) uniform / normal and PyTorch-default initialisation of Linear and Conv2d.
#include "nn/init.h"

#include <cmath>

namespace dodont::nn {
namespace {

void fill_uniform(float* p, Index n, float bound, Rng& rng) {
  for (Index i = 0; i < n; ++i) p[i] = rng.uniform(-bound, bound);
}
void fill_normal(float* p, Index n, float stddev, Rng& rng) {
  for (Index i = 0; i < n; ++i) p[i] = stddev * rng.normal();
}
float xavier_bound(Fans f, float gain) {
  return gain * std::sqrt(6.0f / static_cast<float>(f.fan_in + f.fan_out));
}
float xavier_std(Fans f, float gain) {
  return gain * std::sqrt(2.0f / static_cast<float>(f.fan_in + f.fan_out));
}

template <typename L>
void xavier_uniform_impl(L& l, Rng& rng, float gain) {
  fill_uniform(l.weight.data(), l.weight.size(), xavier_bound(fans(l), gain), rng);
  l.bias.setZero();
}
template <typename L>
void xavier_normal_impl(L& l, Rng& rng, float gain) {
  fill_normal(l.weight.data(), l.weight.size(), xavier_std(fans(l), gain), rng);
  l.bias.setZero();
}
template <typename L>
void pytorch_default_impl(L& l, Rng& rng) {
  const float bound = 1.0f / std::sqrt(static_cast<float>(fans(l).fan_in));
  fill_uniform(l.weight.data(), l.weight.size(), bound, rng);
  fill_uniform(l.bias.data(), l.bias.size(), bound, rng);
}

}  // namespace

Fans fans(const Linear& l) {
  return {l.in_features(), l.out_features()};
}
Fans fans(const Conv2d& c) {
  const Index k2 = c.spec().kernel * c.spec().kernel;
  return {c.spec().in_channels * k2, c.spec().out_channels * k2};
}

void xavier_uniform_init(Linear& l, Rng& rng, float gain) {
  xavier_uniform_impl(l, rng, gain);
}
void xavier_uniform_init(Conv2d& c, Rng& rng, float gain) {
  xavier_uniform_impl(c, rng, gain);
}
void xavier_normal_init(Linear& l, Rng& rng, float gain) {
  xavier_normal_impl(l, rng, gain);
}
void xavier_normal_init(Conv2d& c, Rng& rng, float gain) {
  xavier_normal_impl(c, rng, gain);
}
void pytorch_default_init(Linear& l, Rng& rng) {
  pytorch_default_impl(l, rng);
}
void pytorch_default_init(Conv2d& c, Rng& rng) {
  pytorch_default_impl(c, rng);
}

}  // namespace dodont::nn
