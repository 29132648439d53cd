// METRA's phi / dual / reward steps and its full gradient step (iod/metra.py semantics).
#include "metra/metra.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace dodont::metra {
namespace {
using nn::Index;
}

Metra::Metra(int obs_dim, int action_dim, const MetraConfig& config, uint64_t seed)
    : sac(obs_dim + config.skill_dim, action_dim, config.sac, seed ^ 0x5ac5ac5ac5ac5acull),
      config_(config),
      obs_dim_(obs_dim),
      action_dim_(action_dim) {
  nn::Rng rng(seed);
  // phi: ReLU MLP, xavier_uniform weights, zero biases (METRA's trajectory encoder mean).
  phi = nn::make_mlp(
      {.in = obs_dim,
       .hidden = std::vector<Index>(static_cast<size_t>(config.phi_layers), config.phi_width),
       .out = config.skill_dim,
       .hidden_act = nn::Act::kRelu,
       .out_act = nn::Act::kNone,
       .init = nn::Init::kXavierUniform},
      rng);
  log_lambda = std::log(config.dual_lambda0);
  phi_opt = std::make_unique<nn::Adam>(phi.params(), nn::AdamConfig{.lr = config.phi_lr});
  dual_opt = std::make_unique<nn::Adam>(
      std::vector<nn::ParamRef>{{"log_lambda", &log_lambda, &log_lambda_grad, 1}},
      nn::AdamConfig{.lr = config.dual_lr});
}

float Metra::lambda() const {
  return std::exp(log_lambda);
}

void Metra::forward_delta(const nn::ConstRef& obs, const nn::ConstRef& next_obs) {
  const Index batch = obs.cols();
  nn::View x = stacked_.resize(obs_dim_, 2 * batch);
  x.leftCols(batch) = obs;
  x.rightCols(batch) = next_obs;
  const nn::ConstView out = phi.forward(x);
  delta_.resize(config_.skill_dim, batch) = out.rightCols(batch) - out.leftCols(batch);
}

PhiStats Metra::update_phi_and_dual(const nn::ConstRef& obs, const nn::ConstRef& next_obs,
                                    const nn::ConstRef& skill, const nn::Matrix* distance_bound,
                                    const nn::Matrix* reward_weight) {
  const Index batch = obs.cols(), d = config_.skill_dim;
  const float inv_b = 1.0f / static_cast<float>(batch), inv_d = 1.0f / static_cast<float>(d);
  const float lam = std::exp(log_lambda), eps = config_.dual_slack;
  PhiStats stats;

  // ---- phi loss: -mean[w (phi(s') - phi(s))^T z + lambda min(eps, c - mean_d delta^2)]
  forward_delta(obs, next_obs);
  const nn::ConstView delta = delta_.cview();
  nn::View dphi = dphi_.resize(d, 2 * batch);
  float reward_sum = 0, pen_sum = 0;
  for (Index b = 0; b < batch; ++b) {
    const float w = reward_weight ? (*reward_weight)(0, b) : 1.0f;
    const float r = w * delta.col(b).dot(skill.col(b));
    const float p = distance_bound ? (*distance_bound)(0, b) : 1.0f;
    const float c = p * p;
    const float slack = c - delta.col(b).squaredNorm() * inv_d;
    const float pen = std::min(eps, slack);
    reward_sum += r;
    pen_sum += pen;
    // dL/d delta = -(1/B) [z + lambda d pen / d delta]; the clamp passes no gradient above eps.
    const bool active = slack < eps;
    for (Index k = 0; k < d; ++k) {
      const float dpen = active ? -2.0f * inv_d * delta(k, b) : 0.0f;
      const float g = -inv_b * (w * skill(k, b) + lam * dpen);
      dphi(k, batch + b) = g;  // phi(s')
      dphi(k, b) = -g;         // phi(s)
    }
  }
  stats.mean_reward = reward_sum * inv_b;
  stats.mean_penalty = pen_sum * inv_b;
  stats.phi_loss = -(stats.mean_reward + lam * stats.mean_penalty);
  phi_opt->zero_grad();
  phi.backward(dphi, /*need_input_grad=*/false);
  phi_opt->step();

  // ---- dual step: L = log lambda * mean(pen): lambda falls while the constraint holds
  dual_opt->zero_grad();
  log_lambda_grad = stats.mean_penalty;
  dual_opt->step();
  stats.lambda = std::exp(log_lambda);
  return stats;
}

void Metra::compute_rewards(const nn::ConstRef& obs, const nn::ConstRef& next_obs,
                            const nn::ConstRef& skill, nn::MutRef reward) {
  forward_delta(obs, next_obs);
  reward = (delta_.cview().array() * skill.array()).colwise().sum().matrix();
}

void Metra::embed(const nn::ConstRef& obs, nn::MutRef out) {
  out = phi.forward(obs);
}

void Metra::begin_sac(const Minibatch& batch, nn::Rng& rng) {
  const Index n = batch.obs.cols();
  // The policy and critics see concat(obs, z); next_options = the same z.
  nn::View so = sac_obs_.resize(obs_dim_ + config_.skill_dim, n);
  so.topRows(obs_dim_) = batch.obs;
  so.bottomRows(config_.skill_dim) = batch.skill;
  nn::View sn = sac_next_.resize(obs_dim_ + config_.skill_dim, n);
  sn.topRows(obs_dim_) = batch.next_obs;
  sn.bottomRows(config_.skill_dim) = batch.skill;
  sac.begin_update(so, batch.action, sn, rng);
}

sac::SacStats Metra::update_sac(const Minibatch& batch, const nn::ConstRef& reward, nn::Rng& rng) {
  begin_sac(batch, rng);
  return sac.finish_update(reward, batch.done, rng);
}

MetraStats Metra::update(const Minibatch& batch, nn::Rng& rng) {
  // 1-2. phi step (reward inside its loss), then the dual step; 3. rewards recomputed with the
  // updated phi; 4. SAC: critics, policy, alpha, Polyak.
  return update_shaped(
      batch, nullptr, [](nn::View) {}, rng);
}

void sample_skill(nn::Rng& rng, float* z, int dim) {
  double norm2 = 0;
  for (int k = 0; k < dim; ++k) {
    z[k] = rng.normal();
    norm2 += static_cast<double>(z[k]) * z[k];
  }
  const double norm = std::sqrt(std::max(norm2, 1e-12));
  for (int k = 0; k < dim; ++k) z[k] = static_cast<float>(z[k] / norm);
}

}  // namespace dodont::metra
