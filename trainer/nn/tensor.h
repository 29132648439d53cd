// Matrix types of the NN library and the grow-only buffers that keep training steps
// allocation-free.
#pragma once

#include <Eigen/Core>

#if !EIGEN_VERSION_AT_LEAST(3, 4, 0)
#error "trainer/nn needs Eigen 3.4"
#endif

namespace dodont::nn {

using Index = Eigen::Index;

// Activations are column-major [features, batch]: one sample is one contiguous column, so a batch
// read from a replay buffer of row-per-transition records maps onto it without a copy.
using Matrix = Eigen::MatrixXf;
// Weights are row-major [out, in], the layout of PyTorch and of the model file (FORMAT.md §7).
using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vector = Eigen::VectorXf;

// Inputs: a matrix, a map or a column/row block with unit inner stride binds without a copy.
using ConstRef = Eigen::Ref<const Matrix>;
// Outputs and gradients written in place (a Matrix, a Map or a block).
using MutRef = Eigen::Ref<Matrix>;
// A read-only view of memory owned by a layer (valid until that layer runs again).
using ConstView = Eigen::Map<const Matrix, 0, Eigen::OuterStride<>>;
using View = Eigen::Map<Matrix>;

// A matrix whose storage only grows: after the first step at the largest batch size, every later
// resize() is free. (Eigen's own resize reallocates whenever rows x cols changes.)
class Buffer {
 public:
  View resize(Index rows, Index cols) {
    if (rows * cols > storage_.size()) storage_.resize(rows * cols);
    rows_ = rows;
    cols_ = cols;
    return view();
  }
  View view() { return View(storage_.data(), rows_, cols_); }
  ConstView cview() const {
    return ConstView(storage_.data(), rows_, cols_, Eigen::OuterStride<>(rows_));
  }
  Index rows() const { return rows_; }
  Index cols() const { return cols_; }
  Index capacity() const { return storage_.size(); }

 private:
  Vector storage_;
  Index rows_ = 0, cols_ = 0;
};

inline ConstView empty_view() {
  return ConstView(nullptr, 0, 0, Eigen::OuterStride<>(0));
}

// Where a layer's input lives, kept from forward() for backward() (the caller keeps the memory).
class SavedInput {
 public:
  void save(const ConstRef& x) {
    data_ = x.data();
    rows_ = x.rows();
    cols_ = x.cols();
    stride_ = x.outerStride();
  }
  ConstView view() const { return ConstView(data_, rows_, cols_, Eigen::OuterStride<>(stride_)); }

 private:
  const float* data_ = nullptr;
  Index rows_ = 0, cols_ = 0, stride_ = 0;
};

}  // namespace dodont::nn
