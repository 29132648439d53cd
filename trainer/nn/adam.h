// Adam (Kingma & Ba) exactly as PyTorch 1.13's torch.optim.Adam without weight decay or amsgrad,
// plus the parameter helpers a trainer needs around it (zero_grad, copy, Polyak averaging).
//
// One step, with t counting steps from 1 and g the accumulated gradient:
//   m  <- beta1 m + (1 - beta1) g
//   v  <- beta2 v + (1 - beta2) g^2
//   p  <- p - (lr / (1 - beta1^t)) m / (sqrt(v) / sqrt(1 - beta2^t) + eps)
// eps is added *after* bias-correcting sqrt(v) (PyTorch's placement; the paper's algorithm box
// adds it to sqrt of the corrected v, which is the same thing). The bias corrections are computed
// in double, as PyTorch does in Python floats, then used as float.
#pragma once

#include <cstdint>
#include <vector>

#include "nn/layer.h"

namespace dodont::nn {

// PyTorch's defaults; METRA uses lr = 1e-4 for every optimiser (docs/facts/metra-dmc.md §1.5).
struct AdamConfig {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
};

class Adam {
 public:
  // The moment buffers are allocated here, once; step() allocates nothing.
  Adam(std::vector<ParamRef> params, const AdamConfig& config = AdamConfig{});

  void step();
  void zero_grad();

  const AdamConfig& config() const { return config_; }
  void set_lr(double lr) { config_.lr = lr; }
  int64_t steps() const { return t_; }
  const std::vector<ParamRef>& params() const { return params_; }
  // First and second moments of parameter i (for checkpoints and tests).
  Vector& m(size_t i) { return m_[i]; }
  Vector& v(size_t i) { return v_[i]; }
  void set_steps(int64_t t) { t_ = t; }

 private:
  std::vector<ParamRef> params_;
  AdamConfig config_;
  std::vector<Vector> m_, v_;
  int64_t t_ = 0;
};

// Sets every gradient to zero.
void zero_grad(const std::vector<ParamRef>& params);
// dst <- src, parameter by parameter (shapes must match: same network structure).
void copy_params(const std::vector<ParamRef>& src, const std::vector<ParamRef>& dst);
// Polyak averaging of target networks: dst <- (1 - tau) dst + tau src (SAC, tau = 0.005).
void polyak_update(const std::vector<ParamRef>& src, const std::vector<ParamRef>& dst, float tau);

}  // namespace dodont::nn
