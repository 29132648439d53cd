// METRA on hand-made batches: reward formula, phi loss, dual-update signs, skills on the sphere,
// and no allocation in the steady-state gradient step.
#include <gtest/gtest.h>

#include <cmath>

#include "metra/metra.h"
#include "nn/linear.h"

namespace dodont::metra {
namespace {

MetraConfig small() {
  MetraConfig c;
  c.skill_dim = 2;
  c.phi_width = 16;
  c.sac.hidden_width = 16;
  return c;
}

// Makes phi(s) = first two obs dims exactly: identity hidden layers (inputs >= 0 pass ReLU).
void make_phi_identity(Metra& m) {
  for (size_t i = 0; i < m.phi.size(); ++i) {
    if (std::string(m.phi.layer(i).kind()) != "linear") continue;
    auto& l = static_cast<nn::Linear&>(m.phi.layer(i));
    l.weight.setZero();
    l.bias.setZero();
    for (nn::Index k = 0; k < std::min(l.weight.rows(), l.weight.cols()); ++k) l.weight(k, k) = 1;
  }
}

TEST(Metra, RewardIsDeltaPhiDotSkill) {
  Metra m(3, 2, small(), 1);
  make_phi_identity(m);
  nn::Matrix s(3, 2), s2(3, 2), z(2, 2), r(1, 2);
  s << 1, 2, 1, 0, 0, 0;
  s2 << 2, 2, 3, 1, 0, 0;
  z << 0.6f, 0, 0.8f, 1;
  m.compute_rewards(s, s2, z, r);
  EXPECT_FLOAT_EQ(r(0, 0), 0.6f * 1 + 0.8f * 2);  // delta = (1, 2)
  EXPECT_FLOAT_EQ(r(0, 1), 0 * 0 + 1 * 1);        // delta = (0, 1)
}

TEST(Metra, PhiLossAndDualSigns) {
  MetraConfig c = small();
  Metra m(3, 2, c, 1);
  make_phi_identity(m);
  nn::Matrix s = nn::Matrix::Constant(3, 1, 1.0f), z(2, 1);
  z << 1, 0;
  // Small step (mean delta^2 = 0.005 < 1): constraint slack above eps, pen = eps.
  nn::Matrix near = s;
  near(0, 0) += 0.1f;
  const float log_lam0 = m.log_lambda;
  EXPECT_NEAR(m.lambda(), 30.0f, 1e-4);
  PhiStats st = m.update_phi_and_dual(s, near, z, nullptr);
  EXPECT_NEAR(st.mean_reward, 0.1f, 1e-6);
  EXPECT_NEAR(st.mean_penalty, 1e-3f, 1e-9);
  EXPECT_NEAR(st.phi_loss, -(0.1f + 30.0f * 1e-3f), 1e-4);
  EXPECT_LT(m.log_lambda, log_lam0);  // satisfied: lambda falls
  // Large step (mean delta^2 = 4.5 > 1): violated, pen = 1 - 4.5 < 0, lambda rises.
  Metra v(3, 2, c, 1);
  make_phi_identity(v);
  nn::Matrix far = s;
  far(0, 0) += 3.0f;
  st = v.update_phi_and_dual(s, far, z, nullptr);
  EXPECT_NEAR(st.mean_penalty, 1.0f - 4.5f, 1e-5);
  EXPECT_GT(v.log_lambda, log_lam0);
  // The constraint's pull shrinks phi's distance: the new reward is smaller than before.
  nn::Matrix r(1, 1);
  v.compute_rewards(s, far, z, r);
  EXPECT_LT(r(0, 0), 3.0f);
  // With a lax distance bound p = 2.5 (delayed variant) the same step is inside, because the
  // bound enters squared (4.5 <= 2.5^2): lambda falls.
  Metra w(3, 2, c, 1);
  make_phi_identity(w);
  nn::Matrix bound = nn::Matrix::Constant(1, 1, 2.5f);
  st = w.update_phi_and_dual(s, far, z, &bound);
  EXPECT_NEAR(st.mean_penalty, 1e-3f, 1e-9);
  EXPECT_LT(w.log_lambda, log_lam0);
}

// DoDont's delayed variant bounds |phi(s') - phi(s)| by p_hat; on METRA's mean-over-dims
// constraint that is mean_d delta^2 <= p_hat^2. A step with mean delta^2 = 0.32 is inside an
// unsquared bound 0.5 but outside 0.5^2 = 0.25: the penalty must be 0.25 - 0.32.
TEST(Metra, DistanceBoundEntersSquared) {
  Metra m(3, 2, small(), 1);
  make_phi_identity(m);
  nn::Matrix s = nn::Matrix::Constant(3, 1, 1.0f), z(2, 1);
  z << 1, 0;
  nn::Matrix step = s;
  step(0, 0) += 0.8f;
  const nn::Matrix bound = nn::Matrix::Constant(1, 1, 0.5f);
  const float log_lam0 = m.log_lambda;
  const PhiStats st = m.update_phi_and_dual(s, step, z, &bound);
  EXPECT_NEAR(st.mean_penalty, 0.25f - 0.32f, 1e-5);
  EXPECT_GT(m.log_lambda, log_lam0);  // violated: lambda rises
}

// The phi-weighted variant (DoDont Eq. 7): J_phi = mean[w dphi^T z + lambda pen]. Identity phi,
// two transitions with the same step delta = (0.1, 0, 0) and opposite skills z = +-(1, 0), both
// inside the constraint (pen = eps): unweighted, their pulls on phi cancel; with w = (1, 0.25)
// the first one wins and its reward grows.
TEST(Metra, RewardWeightScalesPhisRewardTerm) {
  nn::Matrix s = nn::Matrix::Constant(3, 2, 1.0f), z(2, 2);
  z << 1, -1, 0, 0;
  nn::Matrix near = s;
  near(0, 0) += 0.1f;
  near(0, 1) += 0.1f;
  float first_reward[2];
  for (int k = 0; k < 2; ++k) {
    Metra m(3, 2, small(), 1);
    make_phi_identity(m);
    nn::Matrix w(1, 2);
    w << 1.0f, k == 0 ? 1.0f : 0.25f;
    const PhiStats st = m.update_phi_and_dual(s, near, z, nullptr, &w);
    EXPECT_NEAR(st.mean_reward, 0.5f * (0.1f - w(0, 1) * 0.1f), 1e-6);
    EXPECT_NEAR(st.mean_penalty, 1e-3f, 1e-9);
    nn::Matrix r(1, 2);
    m.compute_rewards(s, near, z, r);
    first_reward[k] = r(0, 0);
  }
  EXPECT_NEAR(first_reward[0], 0.1f, 1e-6) << "equal weights: the pulls cancel";
  EXPECT_GT(first_reward[1], 0.1f + 1e-5f) << "the heavier transition moves phi its way";
}

TEST(Metra, PhiStepIncreasesRewardAlongSkill) {
  Metra m(3, 2, small(), 2);
  nn::Rng rng(1);
  nn::Matrix s(3, 64), s2(3, 64), z(2, 64), r0(1, 64), r1(1, 64);
  for (int i = 0; i < 64; ++i) {
    for (int k = 0; k < 3; ++k) s(k, i) = rng.normal(), s2(k, i) = s(k, i) + 0.05f * rng.normal();
    sample_skill(rng, z.col(i).data(), 2);
  }
  m.compute_rewards(s, s2, z, r0);
  for (int i = 0; i < 50; ++i) m.update_phi_and_dual(s, s2, z, nullptr);
  m.compute_rewards(s, s2, z, r1);
  EXPECT_GT(r1.mean(), r0.mean());
}

TEST(Metra, SkillsAreUnitVectors) {
  nn::Rng rng(9);
  float z[4];
  for (int i = 0; i < 100; ++i) {
    sample_skill(rng, z, 4);
    EXPECT_NEAR(z[0] * z[0] + z[1] * z[1] + z[2] * z[2] + z[3] * z[3], 1.0f, 1e-5);
  }
}

TEST(Metra, FullStepOnReplayBatch) {
  MetraConfig c = small();
  Metra m(3, 2, c, 3);
  ReplayBuffer buf(3, 2, 2, 100);
  nn::Rng rng(2);
  float o[3], n[3], a[2], z[2];
  for (int i = 0; i < 150; ++i) {  // wraps: FIFO
    for (float& v : o) v = rng.normal();
    for (float& v : n) v = rng.normal();
    a[0] = a[1] = 0.5f;
    sample_skill(rng, z, 2);
    buf.add(o, a, n, z, i % 10 == 9, 1.0f);
  }
  EXPECT_EQ(buf.size(), 100);
  EXPECT_EQ(buf.next(), 50);
  Minibatch b;
  b.resize(3, 2, 2, 32);
  buf.sample(rng, &b);
  MetraStats s = m.update(b, rng);
  EXPECT_TRUE(std::isfinite(s.sac.q_loss));
  EXPECT_TRUE(std::isfinite(s.phi.phi_loss));
  EXPECT_FLOAT_EQ(b.action(0, 0), 0.5f);
}

}  // namespace
}  // namespace dodont::metra
