// Fully connected layer: forward y = W x + b, backward dW += dy x^T, db += sum(dy), dx = W^T dy.
#include "nn/linear.h"

#include <cstdio>
#include <cstdlib>

#include "nn/matmul.h"

namespace dodont::nn {

Linear::Linear(Index in_features, Index out_features)
    : weight(RowMatrix::Zero(out_features, in_features)),
      bias(Vector::Zero(out_features)),
      weight_grad(RowMatrix::Zero(out_features, in_features)),
      bias_grad(Vector::Zero(out_features)) {}

ConstView Linear::forward(const ConstRef& x) {
  if (x.rows() != weight.cols()) {
    std::fprintf(stderr, "nn::Linear: input has %td features, the layer takes %td\n", x.rows(),
                 weight.cols());
    std::abort();
  }
  x_.save(x);
  View y = y_.resize(weight.rows(), x.cols());
  // The bias first, then the product accumulates onto it: no temporary.
  y.colwise() = bias;
  matmul_add(y, weight, x);
  return y_.cview();
}

ConstView Linear::backward(const ConstRef& dy, bool need_input_grad) {
  if (requires_grad_) {
    matmul_add(weight_grad, dy, x_.view().transpose());
    bias_grad.noalias() += dy.rowwise().sum();
  }
  if (!need_input_grad) return empty_view();
  View dx = dx_.resize(weight.cols(), dy.cols());
  dx.setZero();
  matmul_add(dx, weight.transpose(), dy);
  return dx_.cview();
}

void Linear::params(std::vector<ParamRef>* out) {
  out->push_back({"weight", weight.data(), weight_grad.data(), weight.size()});
  out->push_back({"bias", bias.data(), bias_grad.data(), bias.size()});
}

std::unique_ptr<Layer> Linear::clone() const {
  auto copy = std::make_unique<Linear>(weight.cols(), weight.rows());
  copy->weight = weight;
  copy->bias = bias;
  return copy;
}

}  // namespace dodont::nn
