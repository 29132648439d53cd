// METRA (Park et al., ICLR 2024) as released: the temporal-distance representation phi, its dual
// variable, the intrinsic reward, and one full gradient step with SAC
// (docs/facts/metra-dmc.md §1.3, §1.4).
//
//   pen    = min(eps, c - (1/D) sum_d (phi_d(s') - phi_d(s))^2)      c = 1 (METRA), p^2 (bound p)
//   J_phi  = mean[w (phi(s') - phi(s))^T z + stopgrad(lambda) pen],  L_phi = -J_phi
//            w = 1 (METRA), p_hat (DoDont's Eq. 7 read literally: the phi-weighted variant)
//   L_lam  = log lambda * mean[stopgrad(pen)],  lambda = exp(log lambda), lambda_0 = 30
//   r      = (phi(s') - phi(s))^T z, recomputed per minibatch with the updated phi
//
// The mean over dims (not the paper's norm) is the released code's constraint
// (docs/facts/metra-dmc.md §0.1).
#pragma once

#include <cstdint>
#include <memory>

#include "metra/metra_config.h"
#include "metra/replay_buffer.h"
#include "nn/adam.h"
#include "nn/matmul.h"
#include "nn/rng.h"
#include "nn/sequential.h"
#include "sac/sac.h"

namespace dodont::metra {

struct PhiStats {
  float phi_loss = 0;      // L_phi
  float mean_reward = 0;   // mean (phi(s') - phi(s))^T z before the phi step
  float mean_penalty = 0;  // mean pen before the phi step
  float lambda = 0;        // after the dual step
};

struct MetraStats {
  PhiStats phi;
  sac::SacStats sac;
  float mean_reward = 0;  // mean of the reward SAC was trained on
};

class Metra {
 public:
  Metra(int obs_dim, int action_dim, const MetraConfig& config, uint64_t seed);
  Metra(const Metra&) = delete;
  Metra& operator=(const Metra&) = delete;

  // One phi step then one log-lambda step. distance_bound is a bound p per transition ([1, B]) on
  // the latent step, |phi(s') - phi(s)| <= p (DoDont Eq. 5-6, whose delayed variant passes p_hat),
  // or nullptr for METRA's p = 1. The constraint is on mean_d delta^2, so p enters squared, as
  // METRA's `l2` dual distance does: mean_d delta^2 <= p^2.
  // reward_weight ([1, B] or nullptr for 1) weights each transition's reward term in J_phi.
  PhiStats update_phi_and_dual(const nn::ConstRef& obs, const nn::ConstRef& next_obs,
                               const nn::ConstRef& skill, const nn::Matrix* distance_bound,
                               const nn::Matrix* reward_weight = nullptr);
  // r = (phi(s') - phi(s))^T z for each column into reward [1, B].
  void compute_rewards(const nn::ConstRef& obs, const nn::ConstRef& next_obs,
                       const nn::ConstRef& skill, nn::MutRef reward);
  // SAC on concat(obs, z) with the given reward.
  sac::SacStats update_sac(const Minibatch& batch, const nn::ConstRef& reward, nn::Rng& rng);

  // Plain METRA gradient step: phi, lambda, recompute rewards, SAC (docs/facts/metra-dmc.md §1.3).
  MetraStats update(const Minibatch& batch, nn::Rng& rng);

  // The same step with the reward shaped by shape(nn::View reward [1, B]) after the recompute,
  // and c per transition as in update_phi_and_dual (DoDont's variants). With 2 threads the phi
  // step, dual step and reward run next to SAC's reward-free part (targets at s', critics at
  // (s, a)); neither reads what the other writes, so the bytes are those of 1 thread.
  template <typename Shape>
  MetraStats update_shaped(const Minibatch& batch, const nn::Matrix* distance_bound, Shape&& shape,
                           nn::Rng& rng, const nn::Matrix* reward_weight = nullptr) {
    MetraStats stats;
    nn::View r = reward_.resize(1, batch.obs.cols());
    nn::run_pair(
        [&] {
          stats.phi = update_phi_and_dual(batch.obs, batch.next_obs, batch.skill, distance_bound,
                                          reward_weight);
          compute_rewards(batch.obs, batch.next_obs, batch.skill, r);
          shape(r);
        },
        [&] { begin_sac(batch, rng); });
    stats.mean_reward = r.mean();
    stats.sac = sac.finish_update(r, batch.done, rng);
    return stats;
  }

  // phi(s) for the columns of obs into out [D, B] (evaluation, goal skills).
  void embed(const nn::ConstRef& obs, nn::MutRef out);

  // The reward SAC was trained on in the last update (after shaping), [1, B].
  nn::ConstView last_reward() const { return reward_.cview(); }

  float lambda() const;
  int obs_dim() const { return obs_dim_; }
  int action_dim() const { return action_dim_; }
  int skill_dim() const { return config_.skill_dim; }
  const MetraConfig& config() const { return config_; }

  nn::Sequential phi;  // obs -> ReLU MLP -> D (the mean head; METRA never uses the std head)
  float log_lambda = 0;
  float log_lambda_grad = 0;
  std::unique_ptr<nn::Adam> phi_opt, dual_opt;
  sac::Sac sac;

 private:
  // Runs phi on [obs | next_obs] (one batch of 2B) and leaves delta_ = phi(s') - phi(s).
  void forward_delta(const nn::ConstRef& obs, const nn::ConstRef& next_obs);
  // concat(obs, z) and concat(next_obs, z), then Sac::begin_update.
  void begin_sac(const Minibatch& batch, nn::Rng& rng);

  MetraConfig config_;
  int obs_dim_, action_dim_;
  nn::Buffer stacked_, delta_, dphi_, reward_, sac_obs_, sac_next_;
};

// z = g / |g|, g ~ N(0, I_D): uniform on the unit sphere (METRA's continuous skills).
void sample_skill(nn::Rng& rng, float* z, int dim);

}  // namespace dodont::metra
