// MSE and binary cross-entropy losses (on logits and on probabilities) with their gradients.
#include "nn/losses.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace dodont::nn {
namespace {

void check_shapes(const char* loss, const ConstRef& a, const ConstRef& b, const MutRef& g) {
  if (a.rows() != b.rows() || a.cols() != b.cols() || g.rows() != a.rows() ||
      g.cols() != a.cols() || a.size() == 0) {
    std::fprintf(stderr, "nn::%s: input %td x %td, target %td x %td, gradient %td x %td differ\n",
                 loss, a.rows(), a.cols(), b.rows(), b.cols(), g.rows(), g.cols());
    std::abort();
  }
}

}  // namespace

float mse_loss(const ConstRef& pred, const ConstRef& target, MutRef grad) {
  check_shapes("mse_loss", pred, target, grad);
  const float inv_n = 1.0f / static_cast<float>(pred.size());
  grad.array() = (pred.array() - target.array()) * (2.0f * inv_n);
  // The sum in double: a batch of 1024 squared errors loses no digits in the reported loss.
  return static_cast<float>((pred.array() - target.array()).square().cast<double>().sum() /
                            static_cast<double>(pred.size()));
}

float bce_with_logits_loss(const ConstRef& logits, const ConstRef& target, MutRef grad) {
  check_shapes("bce_with_logits_loss", logits, target, grad);
  const float inv_n = 1.0f / static_cast<float>(logits.size());
  double sum = 0.0;
  for (Index j = 0; j < logits.cols(); ++j) {
    for (Index i = 0; i < logits.rows(); ++i) {
      const float x = logits(i, j), y = target(i, j);
      sum += std::fmax(x, 0.0f) - x * y + std::log1p(std::exp(-std::fabs(x)));
      grad(i, j) = (1.0f / (1.0f + std::exp(-x)) - y) * inv_n;
    }
  }
  return static_cast<float>(sum / static_cast<double>(logits.size()));
}

float bce_loss(const ConstRef& prob, const ConstRef& target, MutRef grad) {
  check_shapes("bce_loss", prob, target, grad);
  const float inv_n = 1.0f / static_cast<float>(prob.size());
  double sum = 0.0;
  for (Index j = 0; j < prob.cols(); ++j) {
    for (Index i = 0; i < prob.rows(); ++i) {
      const float p = prob(i, j), y = target(i, j);
      const float log_p = std::fmax(std::log(p), -100.0f);
      const float log_1mp = std::fmax(std::log1p(-p), -100.0f);
      sum -= y * log_p + (1.0f - y) * log_1mp;
      grad(i, j) = (p - y) / std::fmax(p * (1.0f - p), 1e-12f) * inv_n;
    }
  }
  return static_cast<float>(sum / static_cast<double>(prob.size()));
}

}  // namespace dodont::nn
