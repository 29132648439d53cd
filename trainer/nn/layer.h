// The layer interface of the NN library: batched forward and backward, and views of the parameters
// and their gradients for an optimiser.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "nn/tensor.h"

namespace dodont::nn {

// One parameter tensor: `size` floats at `value`, its gradient at `grad`. The memory belongs to
// the layer (or the caller, for free parameters such as METRA's log lambda).
struct ParamRef {
  std::string name;  // "fc0.weight", "conv1.bias", ... (prefixed by Sequential)
  float* value;
  float* grad;
  Index size;
};

// Layers keep their outputs (and the gradient w.r.t. their input) in their own grow-only buffers:
// the views they return stay valid until the layer runs again. forward() remembers where its input
// lives, so the input must stay unchanged until backward(). Parameter gradients accumulate
// (PyTorch semantics): zero them before each backward pass that should start afresh.
class Layer {
 public:
  virtual ~Layer() = default;

  // Short kind name: "linear", "conv2d", "relu", "tanh", "elu", "sigmoid", "sequential".
  virtual const char* kind() const = 0;
  // Input and output features per sample (0 for elementwise layers, which take any size).
  virtual Index in_features() const = 0;
  virtual Index out_features() const = 0;

  // y = f(x) for x of [in_features, batch]; returns y of [out_features, batch].
  virtual ConstView forward(const ConstRef& x) = 0;
  // Takes dL/dy for the last forward(), adds dL/dparams to the gradients and returns dL/dx
  // (an empty view when need_input_grad is false, which skips that product).
  virtual ConstView backward(const ConstRef& dy, bool need_input_grad = true) = 0;

  // Appends views of the parameters (none for activations).
  virtual void params(std::vector<ParamRef>* /*out*/) {}
  // A deep copy with the same parameters and fresh buffers (target networks).
  virtual std::unique_ptr<Layer> clone() const = 0;

  // PyTorch's requires_grad_: when false, backward() leaves the parameter gradients alone and
  // skips their products (SAC's policy loss only needs dL/da through the critics).
  virtual void set_requires_grad(bool on) { requires_grad_ = on; }
  bool requires_grad() const { return requires_grad_; }

 protected:
  bool requires_grad_ = true;
};

// Elementwise activations keep only their output: every derivative here is a function of y.
class Activation : public Layer {
 public:
  Index in_features() const override { return 0; }
  Index out_features() const override { return 0; }
  ConstView forward(const ConstRef& x) override;
  ConstView backward(const ConstRef& dy, bool need_input_grad = true) override;

 protected:
  virtual void apply(const ConstRef& x, View y) const = 0;
  // dx = dy * f'(x), written from y = f(x).
  virtual void derivative(const ConstView& y, const ConstRef& dy, View dx) const = 0;

 private:
  Buffer y_, dx_;
};

class Relu final : public Activation {
 public:
  const char* kind() const override { return "relu"; }
  std::unique_ptr<Layer> clone() const override { return std::make_unique<Relu>(); }

 protected:
  void apply(const ConstRef& x, View y) const override;
  void derivative(const ConstView& y, const ConstRef& dy, View dx) const override;
};

class Tanh final : public Activation {
 public:
  const char* kind() const override { return "tanh"; }
  std::unique_ptr<Layer> clone() const override { return std::make_unique<Tanh>(); }

 protected:
  void apply(const ConstRef& x, View y) const override;
  void derivative(const ConstView& y, const ConstRef& dy, View dx) const override;
};

// ELU with alpha = 1 (PyTorch's default and METRA's encoder): x > 0 ? x : e^x - 1.
class Elu final : public Activation {
 public:
  const char* kind() const override { return "elu"; }
  std::unique_ptr<Layer> clone() const override { return std::make_unique<Elu>(); }

 protected:
  void apply(const ConstRef& x, View y) const override;
  void derivative(const ConstView& y, const ConstRef& dy, View dx) const override;
};

// 1 / (1 + e^-x).
class Sigmoid final : public Activation {
 public:
  const char* kind() const override { return "sigmoid"; }
  std::unique_ptr<Layer> clone() const override { return std::make_unique<Sigmoid>(); }

 protected:
  void apply(const ConstRef& x, View y) const override;
  void derivative(const ConstView& y, const ConstRef& dy, View dx) const override;
};

}  // namespace dodont::nn
