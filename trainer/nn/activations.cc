// Elementwise activations: ReLU, Tanh, ELU, Sigmoid, forward and backward.
#include "nn/layer.h"

namespace dodont::nn {

ConstView Activation::forward(const ConstRef& x) {
  View y = y_.resize(x.rows(), x.cols());
  apply(x, y);
  return y_.cview();
}

ConstView Activation::backward(const ConstRef& dy, bool need_input_grad) {
  if (!need_input_grad) return empty_view();
  View dx = dx_.resize(dy.rows(), dy.cols());
  derivative(y_.cview(), dy, dx);
  return dx_.cview();
}

void Relu::apply(const ConstRef& x, View y) const {
  y.array() = x.array().max(0.0f);
}
void Relu::derivative(const ConstView& y, const ConstRef& dy, View dx) const {
  dx.array() = (y.array() > 0.0f).select(dy.array(), 0.0f);
}

void Tanh::apply(const ConstRef& x, View y) const {
  y.array() = x.array().tanh();
}
void Tanh::derivative(const ConstView& y, const ConstRef& dy, View dx) const {
  dx.array() = dy.array() * (1.0f - y.array().square());
}

// expm1 keeps e^x - 1 accurate near 0, as PyTorch's ELU does.
void Elu::apply(const ConstRef& x, View y) const {
  y.array() = (x.array() > 0.0f).select(x.array(), x.array().expm1());
}
// For x <= 0, d/dx (e^x - 1) = e^x = y + 1.
void Elu::derivative(const ConstView& y, const ConstRef& dy, View dx) const {
  dx.array() = (y.array() > 0.0f).select(dy.array(), dy.array() * (y.array() + 1.0f));
}

void Sigmoid::apply(const ConstRef& x, View y) const {
  y.array() = 1.0f / (1.0f + (-x.array()).exp());
}
void Sigmoid::derivative(const ConstView& y, const ConstRef& dy, View dx) const {
  dx.array() = dy.array() * y.array() * (1.0f - y.array());
}

}  // namespace dodont::nn
