// Finite-difference gradient checks of every layer and loss of trainer/nn (central differences).
#include <gtest/gtest.h>

#include "fd_check.h"
#include "nn/conv2d.h"
#include "nn/init.h"
#include "nn/linear.h"
#include "nn/losses.h"
#include "nn/sequential.h"

namespace dodont::nn {
namespace {

using testing::check_layer_gradients;
using testing::random_away_from_zero;
using testing::random_matrix;

TEST(Gradients, Linear) {
  Rng rng(1);
  Linear l(7, 5);
  pytorch_default_init(l, rng);
  check_layer_gradients(l, random_matrix(7, 4, rng), 11);
}

TEST(Gradients, LinearAccumulatesAcrossBackwardCalls) {
  Rng rng(2);
  Linear l(3, 2);
  xavier_uniform_init(l, rng);
  const Matrix x = random_matrix(3, 5, rng), dy = random_matrix(2, 5, rng);
  l.forward(x);
  l.backward(dy);
  const RowMatrix once = l.weight_grad;
  l.forward(x);
  l.backward(dy);
  EXPECT_TRUE(l.weight_grad.isApprox(2.0f * once, 1e-6f));
  const RowMatrix expected = dy * x.transpose();
  EXPECT_TRUE(once.isApprox(expected, 1e-5f));
}

TEST(Gradients, Conv2dStride2Padding1) {
  Rng rng(3);
  Conv2d c(Conv2dSpec{7, 6, 3, 4, 3, 2, 1});
  EXPECT_EQ(c.out_height(), 4);
  EXPECT_EQ(c.out_width(), 3);
  pytorch_default_init(c, rng);
  check_layer_gradients(c, random_matrix(c.in_features(), 3, rng), 13);
}

TEST(Gradients, Conv2dNoPaddingStride1) {
  Rng rng(4);
  Conv2d c(Conv2dSpec{5, 5, 2, 3, 2, 1, 0});
  xavier_uniform_init(c, rng);
  check_layer_gradients(c, random_matrix(c.in_features(), 2, rng), 14);
}

// The instruction CNN's first layer geometry: 64 x 64 x 6, k4 s2 gives 31 x 31; a batch of 3 runs
// as several im2col chunks, so chunk boundaries are checked too.
TEST(Gradients, Conv2dInstructionGeometryInChunks) {
  Rng rng(5);
  Conv2d c(Conv2dSpec{64, 64, 6, 2, 4, 2, 0});
  EXPECT_EQ(c.out_height(), 31);
  pytorch_default_init(c, rng);
  check_layer_gradients(c, random_matrix(c.in_features(), 3, rng), 15, 60);
}

TEST(Gradients, Relu) {
  Rng rng(6);
  Relu r;
  check_layer_gradients(r, random_away_from_zero(6, 4, rng, 2 * testing::kFdStep), 16);
}

TEST(Gradients, Tanh) {
  Rng rng(7);
  Tanh t;
  check_layer_gradients(t, random_matrix(6, 4, rng, -2.0f, 2.0f), 17);
}

TEST(Gradients, Elu) {
  Rng rng(8);
  Elu e;
  check_layer_gradients(e, random_away_from_zero(6, 4, rng, 2 * testing::kFdStep), 18);
}

TEST(Gradients, Sigmoid) {
  Rng rng(9);
  Sigmoid s;
  check_layer_gradients(s, random_matrix(6, 4, rng, -3.0f, 3.0f), 19);
}

TEST(Gradients, TanhMlp) {
  Rng rng(10);
  MlpSpec spec;
  spec.in = 5;
  spec.hidden = {8, 8};
  spec.out = 3;
  spec.hidden_act = Act::kTanh;
  Sequential net = make_mlp(spec, rng);
  check_layer_gradients(net, random_matrix(5, 4, rng), 20);
}

// conv -> elu -> conv -> elu -> flatten (implicit: HWC columns) -> linear -> tanh.
TEST(Gradients, SmallCnn) {
  Rng rng(11);
  Sequential net;
  xavier_uniform_init(net.emplace<Conv2d>(Conv2dSpec{8, 8, 2, 3, 3, 2, 1}), rng);
  net.emplace<Elu>();
  xavier_uniform_init(net.emplace<Conv2d>(Conv2dSpec{4, 4, 3, 4, 2, 2, 0}), rng);
  net.emplace<Elu>();
  xavier_uniform_init(net.emplace<Linear>(16, 2), rng);
  net.emplace<Tanh>();
  check_layer_gradients(net, random_matrix(8 * 8 * 2, 2, rng), 21);
}

// Loss gradients against central differences of the loss itself.
template <typename Loss>
void check_loss(Loss loss, const Matrix& input_in, const Matrix& target) {
  Matrix input = input_in;
  Matrix grad(input.rows(), input.cols()), scratch(input.rows(), input.cols());
  loss(input, target, grad);
  auto f = [&] { return static_cast<double>(loss(input, target, scratch)); };
  for (Index i = 0; i < input.size(); ++i) {
    testing::expect_close(testing::central_difference(&input.data()[i], f), grad.data()[i], "loss",
                          i);
  }
}

TEST(Gradients, MseLoss) {
  Rng rng(12);
  const Matrix pred = random_matrix(2, 6, rng), target = random_matrix(2, 6, rng);
  check_loss(mse_loss, pred, target);
  Matrix g(2, 6);
  const float l = mse_loss(pred, target, g);
  EXPECT_NEAR(l, (pred - target).array().square().mean(), 1e-6);
}

TEST(Gradients, BceWithLogitsLoss) {
  Rng rng(13);
  const Matrix logits = random_matrix(1, 8, rng, -4.0f, 4.0f);
  Matrix target = random_matrix(1, 8, rng, 0.0f, 1.0f);
  target(0, 0) = 0.0f;
  target(0, 1) = 1.0f;
  check_loss(bce_with_logits_loss, logits, target);
  // Stable at extreme logits: log(1 + e^50) would overflow a naive float formula.
  Matrix x(1, 2), y(1, 2), g(1, 2);
  x << 50.0f, -50.0f;
  y << 0.0f, 1.0f;
  EXPECT_NEAR(bce_with_logits_loss(x, y, g), 50.0, 1e-4);
}

TEST(Gradients, BceLossOnProbabilities) {
  Rng rng(14);
  const Matrix prob = random_matrix(1, 8, rng, 0.1f, 0.9f);
  const Matrix target = random_matrix(1, 8, rng, 0.0f, 1.0f);
  check_loss(bce_loss, prob, target);
  // p = 0 with y = 1 gives PyTorch's clamped -log 0 = 100, not infinity.
  Matrix p(1, 1), y(1, 1), g(1, 1);
  p << 0.0f;
  y << 1.0f;
  EXPECT_FLOAT_EQ(bce_loss(p, y, g), 100.0f);
  EXPECT_TRUE(std::isfinite(g(0, 0)));
}

}  // namespace
}  // namespace dodont::nn
