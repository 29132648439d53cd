// Soft actor-critic as METRA runs it: tanh-Gaussian policy, twin critics with Polyak-averaged
// targets, learned temperature, done = 1 on the last step (docs/facts/metra-dmc.md §1.5).
//
// Shapes: every batch is column-major [features, batch]. "obs" here is the policy input, i.e.
// METRA's concat(observation, skill). Buffers are sized on the first update and reused, so
// update() and act() allocate nothing once the batch size stops growing.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "nn/adam.h"
#include "nn/rng.h"
#include "nn/sequential.h"
#include "sac/sac_config.h"

namespace dodont::sac {

struct SacStats {
  float q_loss = 0;       // 0.5 MSE(Q1, y) + 0.5 MSE(Q2, y)
  float policy_loss = 0;  // mean(alpha log pi - min Q)
  float alpha_loss = 0;   // mean(-log alpha (log pi + H_target))
  float alpha = 0;        // after the update
  float entropy = 0;      // -mean log pi of the policy step's actions
  float q_mean = 0;       // mean Q1 on the batch
};

class Sac {
 public:
  // input_dim = observation + skill size; networks are initialised from seed (METRA's inits).
  Sac(int input_dim, int action_dim, const SacConfig& config, uint64_t seed);
  // The optimisers point into the networks and log_alpha: not copyable or movable.
  Sac(const Sac&) = delete;
  Sac& operator=(const Sac&) = delete;

  // One SAC gradient step in METRA's order: critics, policy, alpha, Polyak on the critics.
  // reward and done are [1, batch]; done = 1 stops bootstrapping (the last step of a path).
  SacStats update(const nn::ConstRef& obs, const nn::ConstRef& action, const nn::ConstRef& reward,
                  const nn::ConstRef& next_obs, const nn::ConstRef& done, nn::Rng& rng);

  // update() in two parts, so the reward can be computed while the first part runs (METRA's phi
  // step on the other thread): begin_update() needs no reward (the target networks' values at s'
  // and both critics' forward passes at (s, a)); finish_update() does the rest. obs and action
  // must stay unchanged in between; nothing else may run the networks in between.
  void begin_update(const nn::ConstRef& obs, const nn::ConstRef& action,
                    const nn::ConstRef& next_obs, nn::Rng& rng);
  SacStats finish_update(const nn::ConstRef& reward, const nn::ConstRef& done, nn::Rng& rng);

  // Actions in [-1, 1] for the columns of obs into action [action_dim, batch]: tanh(mean) when
  // deterministic, a tanh-Gaussian sample otherwise.
  void act(const nn::ConstRef& obs, bool deterministic, nn::Rng& rng, nn::MutRef action);

  // The deployable policy: trunk, mean head, tanh (a fresh copy; graph "policy" of a checkpoint).
  nn::Sequential deterministic_policy() const;

  int input_dim() const { return input_dim_; }
  int action_dim() const { return action_dim_; }
  float alpha() const;
  float target_entropy() const { return target_entropy_; }
  const SacConfig& config() const { return config_; }

  // Networks and optimiser state (public for checkpoints and tests).
  nn::Sequential policy;  // input -> tanh MLP -> [mean (A); log sigma (A)]
  nn::Sequential q1, q2;  // concat(input, action) -> ReLU MLP -> 1
  nn::Sequential q1_target, q2_target;
  float log_alpha = 0;
  float log_alpha_grad = 0;
  std::unique_ptr<nn::Adam> policy_opt, q_opt, alpha_opt;

 private:
  // Samples actions for policy output `out` [2A, B]: fills a_, logp_, eps_.
  void sample(const nn::ConstView& out, nn::Rng& rng);

  SacConfig config_;
  // Parameter lists cached for Polyak averaging (building them allocates).
  std::vector<nn::ParamRef> q1_params_, q2_params_, q1_target_params_, q2_target_params_;
  int input_dim_, action_dim_;
  float target_entropy_;
  // Step buffers (grow-only).
  nn::Buffer critic_in_, target_in_, y_, dq1_, dq2_, a_, u_, logp_, eps_, dout_, v_next_;
  // The critics' outputs at (s, a) from begin_update (views into their buffers).
  nn::ConstView c1_ = nn::empty_view(), c2_ = nn::empty_view();
};

}  // namespace dodont::sac
