// Tiny tasks the NN library must learn: a smooth regression (MSE), a nonlinear classification
// (BCE with logits), and an image task through a CNN with the instruction network's tanh-to-[0, 1]
// output (BCE on probabilities).
#include <gtest/gtest.h>

#include <cmath>

#include "nn/adam.h"
#include "nn/conv2d.h"
#include "nn/init.h"
#include "nn/linear.h"
#include "nn/losses.h"
#include "nn/sequential.h"

namespace dodont::nn {
namespace {

TEST(Learning, RegressionOfASmoothFunction) {
  Rng rng(1);
  Matrix x(2, 256), y(1, 256), g(1, 256);
  for (Index j = 0; j < 256; ++j) {
    x(0, j) = rng.uniform(-2.0f, 2.0f);
    x(1, j) = rng.uniform(-2.0f, 2.0f);
    y(0, j) = std::sin(2.0f * x(0, j)) * std::cos(x(1, j));
  }
  MlpSpec spec;
  spec.in = 2;
  spec.hidden = {64, 64};
  spec.out = 1;
  spec.hidden_act = Act::kTanh;
  Sequential net = make_mlp(spec, rng);
  Adam adam(net.params(), AdamConfig{3e-3});
  const float initial = mse_loss(net.forward(x), y, g);
  float loss = initial;
  for (int step = 0; step < 1500; ++step) {
    adam.zero_grad();
    loss = mse_loss(net.forward(x), y, g);
    net.backward(g, false);
    adam.step();
  }
  // The target's variance is ~0.2; a fit that learned nothing stays there.
  EXPECT_GT(initial, 0.1f);
  EXPECT_LT(loss, 0.01f);
}

// Label 1 inside a ring 0.5 < |x| < 1, 0 elsewhere: not linearly separable. Accuracy is measured on
// held-out points.
TEST(Learning, ClassificationOfARing) {
  Rng rng(2);
  auto make = [&](Matrix* x, Matrix* y) {
    for (Index j = 0; j < x->cols(); ++j) {
      (*x)(0, j) = rng.uniform(-1.5f, 1.5f);
      (*x)(1, j) = rng.uniform(-1.5f, 1.5f);
      const float r = std::hypot((*x)(0, j), (*x)(1, j));
      (*y)(0, j) = (r > 0.5f && r < 1.0f) ? 1.0f : 0.0f;
    }
  };
  Matrix x(2, 512), y(1, 512), xt(2, 512), yt(1, 512), g(1, 512);
  make(&x, &y);
  make(&xt, &yt);
  MlpSpec spec;
  spec.in = 2;
  spec.hidden = {64, 64};
  spec.out = 1;
  Sequential net = make_mlp(spec, rng);
  Adam adam(net.params(), AdamConfig{3e-3});
  for (int step = 0; step < 1500; ++step) {
    adam.zero_grad();
    bce_with_logits_loss(net.forward(x), y, g);
    net.backward(g, false);
    adam.step();
  }
  const ConstView logits = net.forward(xt);
  int correct = 0;
  for (Index j = 0; j < 512; ++j) correct += (logits(0, j) > 0.0f) == (yt(0, j) > 0.5f);
  EXPECT_GE(correct, 0.95 * 512) << correct << " of 512 held-out points";
}

// 12 x 12 RGB images with a bright 3 x 3 patch in the left (label 1) or right half (label 0), on
// noise. conv k4 s2 (12 -> 5) -> ELU -> conv k3 s2 (5 -> 2) -> ELU -> fc 32 -> ELU -> fc 1 -> tanh,
// p = (tanh + 1) / 2 as DoDont's instruction output, trained with BCE on p.
TEST(Learning, CnnTellsLeftFromRight) {
  Rng rng(3);
  auto make = [&](Matrix* x, Matrix* y) {
    for (Index j = 0; j < x->cols(); ++j) {
      for (Index i = 0; i < x->rows(); ++i) (*x)(i, j) = rng.uniform(0.0f, 0.3f);
      const bool left = rng.below(2) == 1;
      const Index py = static_cast<Index>(rng.below(10));
      const Index px = static_cast<Index>(rng.below(4)) + (left ? 0 : 6);
      for (Index dy = 0; dy < 3; ++dy) {
        for (Index dx = 0; dx < 3; ++dx) {
          for (Index c = 0; c < 3; ++c) (*x)(((py + dy) * 12 + px + dx) * 3 + c, j) = 1.0f;
        }
      }
      (*y)(0, j) = left ? 1.0f : 0.0f;
    }
  };
  Matrix x(12 * 12 * 3, 256), y(1, 256), xt(12 * 12 * 3, 256), yt(1, 256);
  make(&x, &y);
  make(&xt, &yt);
  Sequential net;
  pytorch_default_init(net.emplace<Conv2d>(Conv2dSpec{12, 12, 3, 8, 4, 2, 0}), rng);
  net.emplace<Elu>();
  pytorch_default_init(net.emplace<Conv2d>(Conv2dSpec{5, 5, 8, 16, 3, 2, 0}), rng);
  net.emplace<Elu>();
  xavier_uniform_init(net.emplace<Linear>(2 * 2 * 16, 32), rng);
  net.emplace<Elu>();
  xavier_uniform_init(net.emplace<Linear>(32, 1), rng);
  net.emplace<Tanh>();
  Adam adam(net.params(), AdamConfig{1e-3});
  Matrix p(1, 256), dp(1, 256);
  for (int step = 0; step < 300; ++step) {
    adam.zero_grad();
    p = (net.forward(x).array() + 1.0f) * 0.5f;
    bce_loss(p, y, dp);
    net.backward(dp * 0.5f, false);  // dp/dtanh = 1/2
    adam.step();
  }
  const ConstView out = net.forward(xt);
  int correct = 0;
  for (Index j = 0; j < 256; ++j) correct += (out(0, j) > 0.0f) == (yt(0, j) > 0.5f);
  EXPECT_GE(correct, 0.95 * 256) << correct << " of 256 held-out images";
}

}  // namespace
}  // namespace dodont::nn
