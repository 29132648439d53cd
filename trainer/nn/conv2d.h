// 2-D convolution over HWC images (the model file's layout), batched, by im2col and GEMM.
#pragma once

#include "nn/layer.h"

namespace dodont::nn {

struct Conv2dSpec {
  Index height = 0, width = 0, in_channels = 0;  // input image, HWC
  Index out_channels = 0;
  Index kernel = 0;   // square kernel
  Index stride = 1;   // same in both directions
  Index padding = 0;  // zeros on every side
};

// Output size of one spatial dimension: (n + 2 padding - kernel) / stride + 1 (PyTorch's floor).
inline Index conv_output_size(Index n, Index kernel, Index stride, Index padding) {
  return (n + 2 * padding - kernel) / stride + 1;
}

// Input columns hold one H x W x Cin image each (channel fastest); output columns one
// Ho x Wo x Cout image. Weights are [Cout, KH * KW * Cin], i.e. the model file's [Cout, KH, KW,
// Cin] row-major, so a checkpoint is a plain copy.
class Conv2d final : public Layer {
 public:
  // Parameters start at zero; initialise them with nn/init.h. Aborts with a message on a
  // geometry that gives no output pixel.
  explicit Conv2d(const Conv2dSpec& spec);

  const char* kind() const override { return "conv2d"; }
  Index in_features() const override { return spec_.height * spec_.width * spec_.in_channels; }
  Index out_features() const override { return out_h_ * out_w_ * spec_.out_channels; }
  ConstView forward(const ConstRef& x) override;
  ConstView backward(const ConstRef& dy, bool need_input_grad = true) override;
  void params(std::vector<ParamRef>* out) override;
  std::unique_ptr<Layer> clone() const override;

  const Conv2dSpec& spec() const { return spec_; }
  Index out_height() const { return out_h_; }
  Index out_width() const { return out_w_; }
  Index patch_size() const { return spec_.kernel * spec_.kernel * spec_.in_channels; }

  RowMatrix weight;       // [Cout, KH * KW * Cin]
  Vector bias;            // [Cout]
  RowMatrix weight_grad;  // [Cout, KH * KW * Cin]
  Vector bias_grad;       // [Cout]

 private:
  // Samples [b0, b0 + n) of x into patch columns [patch, Ho * Wo * n].
  void im2col(const ConstView& x, Index b0, Index n, View cols) const;
  // Adds patch-column gradients back onto the input gradient of samples [b0, b0 + n).
  void col2im(const ConstView& dcols, Index b0, Index n, View dx) const;
  // Samples per im2col chunk: keeps the patch matrix near 1 MiB (the L2 size) whatever the batch.
  Index chunk_samples() const;

  Conv2dSpec spec_;
  Index out_h_, out_w_;
  SavedInput x_;
  Buffer y_, dx_, cols_, dcols_;
};

}  // namespace dodont::nn
