// A chain of layers run in order (PyTorch's nn.Sequential), and the MLP builder the policy,
// critics, phi and the instruction head use.
#pragma once

#include <memory>
#include <utility>
#include <vector>

#include "nn/layer.h"
#include "nn/rng.h"

namespace dodont::nn {

class Sequential final : public Layer {
 public:
  Sequential() = default;

  // Appends a layer and returns it (for initialisation).
  template <typename L, typename... Args>
  L& emplace(Args&&... args) {
    auto layer = std::make_unique<L>(std::forward<Args>(args)...);
    L& ref = *layer;
    layers_.push_back(std::move(layer));
    return ref;
  }
  void add(std::unique_ptr<Layer> layer) { layers_.push_back(std::move(layer)); }

  const char* kind() const override { return "sequential"; }
  // The first and last layers with a fixed size decide (0 when there is none).
  Index in_features() const override;
  Index out_features() const override;
  ConstView forward(const ConstRef& x) override;
  // need_input_grad = false skips the first layer's input-gradient product (critic and phi
  // updates); SAC's policy loss passes true through the critics to reach the action.
  ConstView backward(const ConstRef& dy, bool need_input_grad = true) override;
  // Names are "<kind><k>.<name>": fc0.weight, fc0.bias, fc1.weight, conv0.weight, ... where k
  // counts the layers of that kind (the checkpoint's tensor names, FORMAT.md §5.2).
  void params(std::vector<ParamRef>* out) override;
  std::unique_ptr<Layer> clone() const override;
  // Applies to every layer.
  void set_requires_grad(bool on) override;

  std::vector<ParamRef> params() {
    std::vector<ParamRef> out;
    params(&out);
    return out;
  }
  size_t size() const { return layers_.size(); }
  Layer& layer(size_t i) { return *layers_[i]; }
  const Layer& layer(size_t i) const { return *layers_[i]; }

 private:
  std::vector<std::unique_ptr<Layer>> layers_;
};

enum class Act { kNone, kRelu, kTanh, kElu, kSigmoid };
// Appends the activation layer (nothing for kNone).
void add_activation(Sequential& net, Act act);

enum class Init { kXavierUniform, kXavierNormal, kPytorchDefault };

// in -> hidden[0] -> ... -> out, every hidden Linear followed by hidden_act, the last by out_act.
struct MlpSpec {
  Index in = 0;
  std::vector<Index> hidden;
  Index out = 0;
  Act hidden_act = Act::kRelu;
  Act out_act = Act::kNone;
  Init init = Init::kXavierUniform;  // METRA's phi and policy trunk (docs/facts/metra-dmc.md §1.5)
  float out_gain = 1.0f;             // gain of the last layer's Xavier init (policy heads: 0.1)
};
// Builds and initialises the MLP; the same seed gives the same bytes.
Sequential make_mlp(const MlpSpec& spec, Rng& rng);

}  // namespace dodont::nn
