// Sequential: forward through the layers, backward in reverse; the MLP builder.
#include "nn/sequential.h"

#include <cstdio>
#include <cstdlib>
#include <new>
#include <string>

#include "nn/init.h"
#include "nn/linear.h"

namespace dodont::nn {

Index Sequential::in_features() const {
  for (const auto& l : layers_) {
    if (l->in_features() != 0) return l->in_features();
  }
  return 0;
}

Index Sequential::out_features() const {
  for (auto it = layers_.rbegin(); it != layers_.rend(); ++it) {
    if ((*it)->out_features() != 0) return (*it)->out_features();
  }
  return 0;
}

ConstView Sequential::forward(const ConstRef& x) {
  if (layers_.empty()) {
    std::fprintf(stderr, "nn::Sequential: forward through an empty network\n");
    std::abort();
  }
  // Eigen maps cannot be reassigned, only rebuilt in place.
  ConstView y = layers_[0]->forward(x);
  for (size_t i = 1; i < layers_.size(); ++i) new (&y) ConstView(layers_[i]->forward(y));
  return y;
}

ConstView Sequential::backward(const ConstRef& dy, bool need_input_grad) {
  ConstView g(dy.data(), dy.rows(), dy.cols(), Eigen::OuterStride<>(dy.outerStride()));
  for (size_t i = layers_.size(); i-- > 0;) {
    new (&g) ConstView(layers_[i]->backward(g, i > 0 || need_input_grad));
  }
  return g;
}

void Sequential::params(std::vector<ParamRef>* out) {
  int fc = 0, conv = 0, other = 0;
  for (const auto& l : layers_) {
    const size_t first = out->size();
    l->params(out);
    if (out->size() == first) continue;
    const std::string kind = l->kind();
    const std::string prefix = kind == "linear"   ? "fc" + std::to_string(fc++)
                               : kind == "conv2d" ? "conv" + std::to_string(conv++)
                                                  : kind + std::to_string(other++);
    for (size_t i = first; i < out->size(); ++i) (*out)[i].name = prefix + "." + (*out)[i].name;
  }
}

std::unique_ptr<Layer> Sequential::clone() const {
  auto copy = std::make_unique<Sequential>();
  for (const auto& l : layers_) copy->add(l->clone());
  return copy;
}

void Sequential::set_requires_grad(bool on) {
  requires_grad_ = on;
  for (const auto& l : layers_) l->set_requires_grad(on);
}

void add_activation(Sequential& net, Act act) {
  switch (act) {
    case Act::kNone:
      return;
    case Act::kRelu:
      net.emplace<Relu>();
      return;
    case Act::kTanh:
      net.emplace<Tanh>();
      return;
    case Act::kElu:
      net.emplace<Elu>();
      return;
    case Act::kSigmoid:
      net.emplace<Sigmoid>();
      return;
  }
}

Sequential make_mlp(const MlpSpec& spec, Rng& rng) {
  if (spec.in < 1 || spec.out < 1) {
    std::fprintf(stderr, "nn::make_mlp: %td inputs and %td outputs; both must be >= 1\n", spec.in,
                 spec.out);
    std::abort();
  }
  Sequential net;
  Index in = spec.in;
  for (size_t i = 0; i <= spec.hidden.size(); ++i) {
    const bool last = i == spec.hidden.size();
    const Index out = last ? spec.out : spec.hidden[i];
    Linear& l = net.emplace<Linear>(in, out);
    const float gain = last ? spec.out_gain : 1.0f;
    switch (spec.init) {
      case Init::kXavierUniform:
        xavier_uniform_init(l, rng, gain);
        break;
      case Init::kXavierNormal:
        xavier_normal_init(l, rng, gain);
        break;
      case Init::kPytorchDefault:
        pytorch_default_init(l, rng);
        break;
    }
    add_activation(net, last ? spec.out_act : spec.hidden_act);
    in = out;
  }
  return net;
}

}  // namespace dodont::nn
