// Fully connected layer y = W x + b (PyTorch's nn.Linear), batched.
#pragma once

#include "nn/layer.h"

namespace dodont::nn {

class Linear final : public Layer {
 public:
  // Parameters start at zero; initialise them with nn/init.h.
  Linear(Index in_features, Index out_features);

  const char* kind() const override { return "linear"; }
  Index in_features() const override { return weight.cols(); }
  Index out_features() const override { return weight.rows(); }
  ConstView forward(const ConstRef& x) override;
  ConstView backward(const ConstRef& dy, bool need_input_grad = true) override;
  void params(std::vector<ParamRef>* out) override;
  std::unique_ptr<Layer> clone() const override;

  RowMatrix weight;       // [out, in]
  Vector bias;            // [out]
  RowMatrix weight_grad;  // [out, in]
  Vector bias_grad;       // [out]

 private:
  SavedInput x_;
  Buffer y_, dx_;
};

}  // namespace dodont::nn
