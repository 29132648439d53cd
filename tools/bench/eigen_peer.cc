// Eigen fp32 peers of the benchmark networks: matrix-vector products for the MLP, im2col plus one
// matrix product per convolution for the CNN; compiled with -O3 -march=native.
#include <Eigen/Dense>
#include <cstring>

#include "peer.h"

namespace dodont::bench {
namespace {

using Mat = Eigen::MatrixXf;
using Vec = Eigen::VectorXf;
using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

class EigenMlp final : public Peer {
 public:
  explicit EigenMlp(const std::vector<uint32_t>& dims) : x_(Vec::Random(dims[0])) {
    for (size_t l = 0; l + 1 < dims.size(); ++l) {
      const float scale = 1.5f / std::sqrt(static_cast<float>(dims[l]));
      w_.push_back(Mat::Random(dims[l + 1], dims[l]) * scale);
      b_.push_back(Vec::Random(dims[l + 1]) * 0.1f);
      h_.push_back(Vec::Zero(dims[l + 1]));
    }
  }
  void run() override {
    const Vec* in = &x_;
    for (size_t l = 0; l < w_.size(); ++l) {
      h_[l].noalias() = w_[l] * *in;
      h_[l] += b_[l];
      if (l + 1 < w_.size()) h_[l] = h_[l].array().tanh();
      in = &h_[l];
    }
  }
  float output0() const override { return h_.back()[0]; }

 private:
  Vec x_;
  std::vector<Mat> w_;
  std::vector<Vec> b_, h_;
};

class EigenCnn final : public Peer {
 public:
  explicit EigenCnn(const CnnShape& s) : k_(s.kernel), stride_(s.stride) {
    uint32_t h = s.height, w = s.width, c = s.channels;
    image_ = RowMat::Random(uint64_t{h} * w, c);
    for (uint32_t oc : s.conv) {
      Conv l;
      l.h = h, l.w = w, l.c = c;
      l.oh = (h - k_) / stride_ + 1, l.ow = (w - k_) / stride_ + 1, l.oc = oc;
      const uint32_t taps = k_ * k_ * c;
      l.weights = Mat::Random(taps, oc) * (1.5f / std::sqrt(static_cast<float>(taps)));
      l.bias = Eigen::RowVectorXf::Random(oc) * 0.1f;
      l.patches = RowMat::Zero(uint64_t{l.oh} * l.ow, taps);
      l.out = RowMat::Zero(uint64_t{l.oh} * l.ow, oc);
      conv_.push_back(std::move(l));
      h = conv_.back().oh, w = conv_.back().ow, c = oc;
    }
    uint32_t k = h * w * c;
    for (uint32_t n : s.fc) {
      fw_.push_back(Mat::Random(n, k) * (1.5f / std::sqrt(static_cast<float>(k))));
      fb_.push_back(Vec::Random(n) * 0.1f);
      fh_.push_back(Vec::Zero(n));
      k = n;
    }
  }
  void run() override {
    const float* in = image_.data();
    for (Conv& l : conv_) {
      // im2col: one row of (ky, kx, c) taps per output position (HWC input, valid padding)
      const uint64_t run_floats = uint64_t{k_} * l.c;
      for (uint32_t oy = 0; oy < l.oh; ++oy) {
        for (uint32_t ox = 0; ox < l.ow; ++ox) {
          float* row = l.patches.data() + (uint64_t{oy} * l.ow + ox) * l.patches.cols();
          for (uint32_t ky = 0; ky < k_; ++ky) {
            const float* src =
                in + ((uint64_t{oy} * stride_ + ky) * l.w + uint64_t{ox} * stride_) * l.c;
            std::memcpy(row + ky * run_floats, src, run_floats * sizeof(float));
          }
        }
      }
      l.out.noalias() = l.patches * l.weights;
      l.out = (l.out.rowwise() + l.bias).cwiseMax(0.0f);
      in = l.out.data();
    }
    const Eigen::Map<const Vec> flat(in, fw_[0].cols());
    const Vec* x = nullptr;
    for (size_t l = 0; l < fw_.size(); ++l) {
      if (l == 0) {
        fh_[l].noalias() = fw_[l] * flat;
      } else {
        fh_[l].noalias() = fw_[l] * *x;
      }
      fh_[l] += fb_[l];
      if (l + 1 < fw_.size()) {
        fh_[l] = fh_[l].cwiseMax(0.0f);
      } else {
        fh_[l] = (1.0f + (-fh_[l].array()).exp()).inverse();
      }
      x = &fh_[l];
    }
  }
  float output0() const override { return fh_.back()[0]; }

 private:
  struct Conv {
    uint32_t h, w, c, oh, ow, oc;
    Mat weights;
    Eigen::RowVectorXf bias;
    RowMat patches, out;
  };
  uint32_t k_, stride_;
  RowMat image_;
  std::vector<Conv> conv_;
  std::vector<Mat> fw_;
  std::vector<Vec> fb_, fh_;
};

}  // namespace

std::unique_ptr<Peer> make_eigen_mlp(const std::vector<uint32_t>& dims) {
  return std::make_unique<EigenMlp>(dims);
}
std::unique_ptr<Peer> make_eigen_cnn(const CnnShape& shape) {
  return std::make_unique<EigenCnn>(shape);
}
void eigen_tanh_inplace(float* x, uint64_t n) {
  Eigen::Map<Eigen::ArrayXf> a(x, static_cast<Eigen::Index>(n));
  a = a.tanh();
}

}  // namespace dodont::bench
