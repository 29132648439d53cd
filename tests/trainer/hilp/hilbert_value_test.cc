// HILP's Hilbert representation objective: a hand-computed batch, the expectile weight's sign
// rule, the goal-reached test, and the gradient against central differences.
#include "hilp/hilbert_value.h"

#include <gtest/gtest.h>

#include <random>

namespace dodont::hilp {
namespace {

using nn::Matrix;

// s = (3, 0), g = (0, 4): V = -5; the target net says V(s', g) = -2, so q = -1 + 0.98 (-2) = -2.96,
// q - V = 2.04, and with w = 0.7 the term is 0.7 * 2.04^2 = 2.91312; its gradient on phi(s) is
// 2 w (q - V) d / (||d|| B) = 0.2856 (3, -4) for B = 2. Column 1 reached its goal (phi(s) = phi(g),
// so V sits at the clamp, -0.001): q = 0, term 0.3 * 1e-6, gradient zero.
TEST(HilbertValue, HandComputedBatch) {
  Matrix phi_s(2, 2), phi_g(2, 2), reached(1, 2), weight(1, 2), target_next(1, 2);
  phi_s << 3, 1, 0, 1;
  phi_g << 0, 1, 4, 1;
  reached << 0, 1;
  weight << 0.7f, 0.3f;
  target_next << -2, -7;
  Matrix value(1, 2);
  hilbert_value(phi_s, phi_g, value);
  EXPECT_FLOAT_EQ(value(0, 0), -5.0f);
  EXPECT_NEAR(value(0, 1), -1e-3f, 1e-7f);
  Matrix grad_s(2, 2), grad_g(2, 2);
  const float loss = expectile_value_loss(HilbertValueConfig{}, reached, weight, target_next, phi_s,
                                          phi_g, grad_s, grad_g);
  EXPECT_NEAR(loss, (2.91312 + 0.3e-6) / 2, 1e-5);
  EXPECT_NEAR(grad_s(0, 0), 0.2856f * 3, 1e-5f);
  EXPECT_NEAR(grad_s(1, 0), -0.2856f * 4, 1e-5f);
  EXPECT_NEAR(grad_g(0, 0), -0.2856f * 3, 1e-5f);
  EXPECT_NEAR(grad_g(1, 0), 0.2856f * 4, 1e-5f);
  EXPECT_EQ(grad_s.col(1).squaredNorm(), 0.0f);
  EXPECT_EQ(grad_g.col(1).squaredNorm(), 0.0f);
}

// adv = r + gamma m min(Vt1', Vt2') - (Vt1 + Vt2) / 2; w = tau where adv >= 0, else 1 - tau.
TEST(HilbertValue, ExpectileWeightFollowsTheTargetAdvantage) {
  HilbertValueConfig c;
  c.expectile = 0.9f;
  Matrix reached(1, 3), t1(1, 3), t2(1, 3), n1(1, 3), n2(1, 3), w(1, 3);
  reached << 0, 0, 1;
  n1 << -3, -3, -3;
  n2 << -2, -2, -2;
  t1 << -5, -3, -1;  // col 0: -3.94 - (-4.5) = 0.56 >= 0; col 1: -3.94 - (-3) < 0
  t2 << -4, -3, -1;  // col 2: reached, adv = 0 - (-1) = 1 >= 0 (no bootstrap)
  expectile_weights(c, reached, t1, t2, n1, n2, w);
  EXPECT_FLOAT_EQ(w(0, 0), 0.9f);
  EXPECT_FLOAT_EQ(w(0, 1), 0.1f);
  EXPECT_FLOAT_EQ(w(0, 2), 0.9f);
}

TEST(HilbertValue, GoalReachedOnlyForTheSameState) {
  Matrix s(3, 2), g(3, 2), reached(1, 2);
  s << 1, 1, 2, 2, 3, 3;
  g << 1, 1.001f, 2, 2, 3, 3;
  goal_reached(s, g, reached);
  EXPECT_EQ(reached(0, 0), 1.0f);
  EXPECT_EQ(reached(0, 1), 0.0f);
}

// The analytic gradient of one twin's term equals central differences of the loss, on phi(s)
// and phi(g), for a random batch away from the clamp.
TEST(HilbertValue, GradientMatchesCentralDifferences) {
  std::mt19937 gen(7);
  std::normal_distribution<float> n01;
  const int dim = 3, batch = 5;
  Matrix phi_s(dim, batch), phi_g(dim, batch), weight(1, batch), target_next(1, batch),
      reached = Matrix::Zero(1, batch);
  for (int b = 0; b < batch; ++b) {
    for (int i = 0; i < dim; ++i) {
      phi_s(i, b) = n01(gen);
      phi_g(i, b) = n01(gen);
    }
    weight(0, b) = b % 2 ? 0.9f : 0.1f;
    target_next(0, b) = -2.0f + n01(gen);
  }
  reached(0, 3) = 1;  // one column without bootstrap
  const HilbertValueConfig c;
  Matrix grad_s(dim, batch), grad_g(dim, batch), scratch_s(dim, batch), scratch_g(dim, batch);
  expectile_value_loss(c, reached, weight, target_next, phi_s, phi_g, grad_s, grad_g);
  const auto loss = [&](const Matrix& ps, const Matrix& pg) {
    return expectile_value_loss(c, reached, weight, target_next, ps, pg, scratch_s, scratch_g);
  };
  const float h = 1e-2f;
  for (int b = 0; b < batch; ++b) {
    for (int i = 0; i < dim; ++i) {
      Matrix up = phi_s, down = phi_s;
      up(i, b) += h;
      down(i, b) -= h;
      EXPECT_NEAR((loss(up, phi_g) - loss(down, phi_g)) / (2 * h), grad_s(i, b), 2e-3f)
          << "phi(s) " << i << ", " << b;
      up = phi_g;
      down = phi_g;
      up(i, b) += h;
      down(i, b) -= h;
      EXPECT_NEAR((loss(phi_s, up) - loss(phi_s, down)) / (2 * h), grad_g(i, b), 2e-3f)
          << "phi(g) " << i << ", " << b;
    }
  }
}

}  // namespace
}  // namespace dodont::hilp
