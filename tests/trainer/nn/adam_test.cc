// Adam against hand-computed steps (PyTorch defaults and epsilon placement), and the parameter
// helpers (zero_grad, copy, Polyak averaging).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "nn/adam.h"

namespace dodont::nn {
namespace {

// A free parameter vector with its gradient, as a trainer holds log lambda or log alpha.
struct Free {
  std::vector<float> value, grad;
  std::vector<ParamRef> refs() {
    return {{"p", value.data(), grad.data(), static_cast<Index>(value.size())}};
  }
};

TEST(Adam, DefaultsArePytorchs) {
  const AdamConfig c;
  EXPECT_EQ(c.lr, 1e-3);
  EXPECT_EQ(c.beta1, 0.9);
  EXPECT_EQ(c.beta2, 0.999);
  EXPECT_EQ(c.eps, 1e-8);
}

TEST(Adam, TwoStepsMatchTheFormulaByHand) {
  Free f{{0.5f, -1.0f, 2.0f}, {0.1f, -0.2f, 0.3f}};
  Adam adam(f.refs());
  adam.step();
  // Step 1: m_hat = g and sqrt(v_hat) = |g|, so each parameter moves by lr against sign(g)
  // (the eps term changes the 7th digit at most).
  EXPECT_NEAR(f.value[0], 0.499f, 1e-6f);
  EXPECT_NEAR(f.value[1], -0.999f, 1e-6f);
  EXPECT_NEAR(f.value[2], 1.999f, 1e-6f);

  // Step 2 by hand in double from the same (float) gradients.
  const double g1[3] = {0.1f, -0.2f, 0.3f}, g2[3] = {-0.05f, 0.4f, 0.0f};
  const double p1[3] = {f.value[0], f.value[1], f.value[2]};
  f.grad = {-0.05f, 0.4f, 0.0f};
  adam.step();
  for (int i = 0; i < 3; ++i) {
    const double m = 0.9 * (0.1 * g1[i]) + 0.1 * g2[i];
    const double v = 0.999 * (0.001 * g1[i] * g1[i]) + 0.001 * g2[i] * g2[i];
    const double m_hat = m / (1 - 0.9 * 0.9), v_hat = v / (1 - 0.999 * 0.999);
    const double expected = p1[i] - 1e-3 * m_hat / (std::sqrt(v_hat) + 1e-8);
    EXPECT_NEAR(f.value[i], expected, 2e-7) << "element " << i;
  }
  EXPECT_EQ(adam.steps(), 2);
}

// eps is added to sqrt(v_hat) (PyTorch), not inside the square root: with |g| = 1e-8 = eps the
// first step is lr * g / (|g| + eps) = lr / 2. Inside the root it would be ~lr * 1e-4.
TEST(Adam, EpsilonIsAddedAfterTheSquareRoot) {
  Free f{{1.0f}, {1e-8f}};
  AdamConfig c;
  c.lr = 1e-2;
  Adam adam(f.refs(), c);
  adam.step();
  EXPECT_NEAR(f.value[0], 1.0f - 0.5e-2f, 2e-7f);
}

TEST(Adam, ZeroGradAndMetraLearningRate) {
  Free f{{3.0f, 3.0f}, {1.0f, -1.0f}};
  AdamConfig c;
  c.lr = 1e-4;  // METRA's common_lr
  Adam adam(f.refs(), c);
  adam.step();
  EXPECT_NEAR(f.value[0], 3.0f - 1e-4f, 1e-6f);
  EXPECT_NEAR(f.value[1], 3.0f + 1e-4f, 1e-6f);
  adam.zero_grad();
  EXPECT_EQ(f.grad[0], 0.0f);
  EXPECT_EQ(f.grad[1], 0.0f);
}

TEST(ParamHelpers, CopyAndPolyak) {
  Free src{{1.0f, 2.0f}, {0.0f, 0.0f}}, dst{{0.0f, 10.0f}, {0.0f, 0.0f}};
  polyak_update(src.refs(), dst.refs(), 0.005f);
  EXPECT_FLOAT_EQ(dst.value[0], 0.005f);
  EXPECT_FLOAT_EQ(dst.value[1], 10.0f * 0.995f + 2.0f * 0.005f);
  copy_params(src.refs(), dst.refs());
  EXPECT_EQ(dst.value, src.value);
}

}  // namespace
}  // namespace dodont::nn
