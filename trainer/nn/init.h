// Weight initialisers of PyTorch's torch.nn.init, drawn from the library's own PRNG.
//
// METRA (docs/facts/metra-dmc.md §1.5): policy trunk and phi use xavier_uniform with zero
// bias, the critics xavier_normal with zero bias, the policy heads xavier_normal with gain 0.1.
// PyTorch's default nn.Linear / nn.Conv2d init (what METRA's CNN encoder gets) is
// pytorch_default_init. Weights are drawn in row-major order, then the bias.
#pragma once

#include "nn/conv2d.h"
#include "nn/linear.h"
#include "nn/rng.h"

namespace dodont::nn {

// Fans as PyTorch computes them: Linear (in, out); Conv2d (Cin k^2, Cout k^2).
struct Fans {
  Index fan_in, fan_out;
};
Fans fans(const Linear& l);
Fans fans(const Conv2d& c);

// W ~ U(-a, a), a = gain sqrt(6 / (fan_in + fan_out)); b = 0.
void xavier_uniform_init(Linear& l, Rng& rng, float gain = 1.0f);
void xavier_uniform_init(Conv2d& c, Rng& rng, float gain = 1.0f);
// W ~ N(0, s^2), s = gain sqrt(2 / (fan_in + fan_out)); b = 0.
void xavier_normal_init(Linear& l, Rng& rng, float gain = 1.0f);
void xavier_normal_init(Conv2d& c, Rng& rng, float gain = 1.0f);
// PyTorch's reset_parameters(): kaiming_uniform(a = sqrt 5) gives W ~ U(-1/sqrt(fan_in),
// 1/sqrt(fan_in)), and b ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)).
void pytorch_default_init(Linear& l, Rng& rng);
void pytorch_default_init(Conv2d& c, Rng& rng);

}  // namespace dodont::nn
