// SAC update: finite losses, alpha moves toward the target entropy, Polyak-averaged targets,
// done stops bootstrapping, deterministic policy = tanh(mean).
#include <gtest/gtest.h>

#include <cmath>

#include "nn/linear.h"
#include "sac/sac.h"

namespace dodont::sac {
namespace {

SacConfig small() {
  SacConfig c;
  c.hidden_width = 32;
  return c;
}

struct Batch {
  nn::Matrix obs, action, reward, next, done;
  explicit Batch(nn::Rng& rng, int in = 5, int a = 2, int n = 64) {
    obs.resize(in, n);
    next.resize(in, n);
    action.resize(a, n);
    reward.resize(1, n);
    done.setZero(1, n);
    for (int i = 0; i < obs.size(); ++i) obs(i) = rng.normal(), next(i) = rng.normal();
    for (int i = 0; i < action.size(); ++i) action(i) = rng.uniform(-1, 1);
    for (int i = 0; i < n; ++i) reward(0, i) = rng.normal();
  }
};

TEST(Sac, UpdateIsFiniteAndAlphaMovesTowardTargetEntropy) {
  Sac sac(5, 2, small(), 1);
  EXPECT_FLOAT_EQ(sac.target_entropy(), -1.0f);  // -|A| / 2
  nn::Rng rng(3);
  Batch b(rng);
  const float alpha0 = sac.alpha();
  SacStats s;
  for (int i = 0; i < 20; ++i) s = sac.update(b.obs, b.action, b.reward, b.next, b.done, rng);
  EXPECT_TRUE(std::isfinite(s.q_loss));
  EXPECT_TRUE(std::isfinite(s.policy_loss));
  // A fresh policy has sigma ~ 1 per dim: its entropy is far above -1, so alpha must fall.
  EXPECT_GT(s.entropy, sac.target_entropy());
  EXPECT_LT(sac.alpha(), alpha0);
  // Adam moves log alpha by about lr per step.
  EXPECT_NEAR(std::log(sac.alpha()), std::log(alpha0) - 20 * 1e-4, 2e-5);
}

TEST(Sac, TargetsArePolyakAveraged) {
  Sac sac(5, 2, small(), 1);
  nn::Rng rng(4);
  Batch b(rng);
  const auto q = sac.q1.params(), t = sac.q1_target.params();
  const float before_t = t[0].value[0];
  sac.update(b.obs, b.action, b.reward, b.next, b.done, rng);
  const float after_q = q[0].value[0];
  EXPECT_NEAR(t[0].value[0], 0.995f * before_t + 0.005f * after_q, 1e-7);
  EXPECT_NE(t[0].value[0], after_q);
}

TEST(Sac, CriticLearnsRewardWhenDoneStopsBootstrap) {
  SacConfig c = small();
  c.lr = 1e-3;
  Sac sac(5, 2, c, 2);
  nn::Rng rng(5);
  Batch b(rng);
  b.done.setOnes();
  b.reward.setConstant(1.0f);  // y = r exactly when done = 1
  for (int i = 0; i < 300; ++i) sac.update(b.obs, b.action, b.reward, b.next, b.done, rng);
  nn::Matrix in(7, b.obs.cols());
  in.topRows(5) = b.obs;
  in.bottomRows(2) = b.action;
  EXPECT_NEAR(sac.q1.forward(in).mean(), 1.0f, 0.05f);
}

TEST(Sac, DeterministicPolicyIsTanhOfMean) {
  Sac sac(5, 2, small(), 1);
  nn::Rng rng(6);
  nn::Matrix obs(5, 3);
  for (int i = 0; i < obs.size(); ++i) obs(i) = rng.normal();
  nn::Matrix a(2, 3);
  sac.act(obs, true, rng, a);
  nn::Sequential det = sac.deterministic_policy();
  const nn::Matrix d = det.forward(obs);
  EXPECT_LT((d - a).cwiseAbs().maxCoeff(), 1e-6f);
  const nn::Matrix raw = sac.policy.forward(obs);
  EXPECT_LT((raw.topRows(2).array().tanh().matrix() - a).cwiseAbs().maxCoeff(), 1e-6f);
  nn::Matrix s(2, 3);
  sac.act(obs, false, rng, s);
  EXPECT_LE(s.cwiseAbs().maxCoeff(), 1.0f);
  EXPECT_GT((s - a).cwiseAbs().maxCoeff(), 1e-3f);  // sampling adds noise
}

}  // namespace
}  // namespace dodont::sac
