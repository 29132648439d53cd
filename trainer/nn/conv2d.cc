// 2-D convolution: im2col over chunks of samples, one GEMM per chunk, col2im for the input
// gradient.
#include "nn/conv2d.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "nn/matmul.h"

namespace dodont::nn {

Conv2d::Conv2d(const Conv2dSpec& spec) : spec_(spec) {
  if (spec.height < 1 || spec.width < 1 || spec.in_channels < 1 || spec.out_channels < 1 ||
      spec.kernel < 1 || spec.stride < 1 || spec.padding < 0 ||
      spec.height + 2 * spec.padding < spec.kernel || spec.width + 2 * spec.padding < spec.kernel) {
    std::fprintf(stderr,
                 "nn::Conv2d: input %td x %td x %td, %td output channels, kernel %td, stride %td, "
                 "padding %td gives no output\n",
                 spec.height, spec.width, spec.in_channels, spec.out_channels, spec.kernel,
                 spec.stride, spec.padding);
    std::abort();
  }
  out_h_ = conv_output_size(spec.height, spec.kernel, spec.stride, spec.padding);
  out_w_ = conv_output_size(spec.width, spec.kernel, spec.stride, spec.padding);
  weight = RowMatrix::Zero(spec.out_channels, patch_size());
  bias = Vector::Zero(spec.out_channels);
  weight_grad = RowMatrix::Zero(spec.out_channels, patch_size());
  bias_grad = Vector::Zero(spec.out_channels);
}

Index Conv2d::chunk_samples() const {
  const Index per_sample = patch_size() * out_h_ * out_w_;
  return std::max<Index>(1, (Index{1} << 18) / per_sample);
}

void Conv2d::im2col(const ConstView& x, Index b0, Index n, View cols) const {
  const Index c_in = spec_.in_channels, k = spec_.kernel;
  const size_t row_bytes = sizeof(float) * static_cast<size_t>(c_in);
  Index col = 0;
  for (Index b = b0; b < b0 + n; ++b) {
    const float* img = x.col(b).data();
    for (Index oy = 0; oy < out_h_; ++oy) {
      for (Index ox = 0; ox < out_w_; ++ox, ++col) {
        float* dst = cols.col(col).data();
        // One (ky, kx) tap copies Cin contiguous channels; taps in the padding are zeros.
        for (Index ky = 0; ky < k; ++ky) {
          const Index iy = oy * spec_.stride - spec_.padding + ky;
          for (Index kx = 0; kx < k; ++kx, dst += c_in) {
            const Index ix = ox * spec_.stride - spec_.padding + kx;
            if (iy < 0 || iy >= spec_.height || ix < 0 || ix >= spec_.width) {
              std::memset(dst, 0, row_bytes);
            } else {
              std::memcpy(dst, img + (iy * spec_.width + ix) * c_in, row_bytes);
            }
          }
        }
      }
    }
  }
}

void Conv2d::col2im(const ConstView& dcols, Index b0, Index n, View dx) const {
  const Index c_in = spec_.in_channels, k = spec_.kernel;
  Index col = 0;
  for (Index b = b0; b < b0 + n; ++b) {
    float* img = dx.col(b).data();
    for (Index oy = 0; oy < out_h_; ++oy) {
      for (Index ox = 0; ox < out_w_; ++ox, ++col) {
        const float* src = dcols.col(col).data();
        for (Index ky = 0; ky < k; ++ky) {
          const Index iy = oy * spec_.stride - spec_.padding + ky;
          for (Index kx = 0; kx < k; ++kx, src += c_in) {
            const Index ix = ox * spec_.stride - spec_.padding + kx;
            if (iy < 0 || iy >= spec_.height || ix < 0 || ix >= spec_.width) continue;
            float* d = img + (iy * spec_.width + ix) * c_in;
            for (Index c = 0; c < c_in; ++c) d[c] += src[c];
          }
        }
      }
    }
  }
}

ConstView Conv2d::forward(const ConstRef& x) {
  if (x.rows() != in_features()) {
    std::fprintf(stderr, "nn::Conv2d: input has %td features, the layer takes %td\n", x.rows(),
                 in_features());
    std::abort();
  }
  x_.save(x);
  const Index batch = x.cols(), pixels = out_h_ * out_w_, chunk = chunk_samples();
  y_.resize(out_features(), batch);
  for (Index b0 = 0; b0 < batch; b0 += chunk) {
    const Index n = std::min(chunk, batch - b0);
    View cols = cols_.resize(patch_size(), pixels * n);
    im2col(x_.view(), b0, n, cols);
    // The chunk's outputs as [Cout, Ho * Wo * n]: channel fastest, i.e. HWC per sample.
    View y(y_.view().col(b0).data(), spec_.out_channels, pixels * n);
    y.colwise() = bias;
    matmul_add(y, weight, cols);
  }
  return y_.cview();
}

ConstView Conv2d::backward(const ConstRef& dy, bool need_input_grad) {
  const Index batch = dy.cols(), pixels = out_h_ * out_w_;
  // A chunk of samples is one matrix only when dy's columns are back to back.
  const Index chunk = dy.outerStride() == dy.rows() ? chunk_samples() : 1;
  if (need_input_grad) dx_.resize(in_features(), batch).setZero();
  for (Index b0 = 0; b0 < batch; b0 += chunk) {
    const Index n = std::min(chunk, batch - b0);
    // Patches are recomputed rather than kept: the whole batch's would be ~100 MB for 64 x 64.
    const Eigen::Map<const Matrix, 0, Eigen::OuterStride<>> g(
        dy.col(b0).data(), spec_.out_channels, pixels * n,
        Eigen::OuterStride<>(spec_.out_channels));
    if (requires_grad_) {
      View cols = cols_.resize(patch_size(), pixels * n);
      im2col(x_.view(), b0, n, cols);
      matmul_add(weight_grad, g, cols.transpose());
      bias_grad.noalias() += g.rowwise().sum();
    }
    if (need_input_grad) {
      View dcols = dcols_.resize(patch_size(), pixels * n);
      dcols.setZero();
      matmul_add(dcols, weight.transpose(), g);
      col2im(dcols_.cview(), b0, n, dx_.view());
    }
  }
  if (!need_input_grad) return empty_view();
  return dx_.cview();
}

void Conv2d::params(std::vector<ParamRef>* out) {
  out->push_back({"weight", weight.data(), weight_grad.data(), weight.size()});
  out->push_back({"bias", bias.data(), bias_grad.data(), bias.size()});
}

std::unique_ptr<Layer> Conv2d::clone() const {
  auto copy = std::make_unique<Conv2d>(spec_);
  copy->weight = weight;
  copy->bias = bias;
  return copy;
}

}  // namespace dodont::nn
