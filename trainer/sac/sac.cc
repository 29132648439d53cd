// SAC update (METRA's iod/sac_utils.py semantics), written out step by step like CleanRL.
#include "sac/sac.h"

#include <algorithm>
#include <cmath>
#include <new>
#include <vector>

#include "nn/init.h"
#include "nn/linear.h"
#include "nn/matmul.h"

namespace dodont::sac {
namespace {

using nn::Index;

constexpr float kHalfLog2Pi = 0.91893853320467274f;

nn::Linear& last_linear(nn::Sequential& net) {
  return static_cast<nn::Linear&>(net.layer(net.size() - 1));
}

std::vector<Index> hidden(const SacConfig& c) {
  return std::vector<Index>(static_cast<size_t>(c.hidden_layers), c.hidden_width);
}

std::vector<nn::ParamRef> concat(std::vector<nn::ParamRef> a, const std::vector<nn::ParamRef>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

}  // namespace

Sac::Sac(int input_dim, int action_dim, const SacConfig& config, uint64_t seed)
    : config_(config),
      input_dim_(input_dim),
      action_dim_(action_dim),
      target_entropy_(config.target_entropy_per_action_dim * static_cast<float>(action_dim)) {
  nn::Rng rng(seed);
  const Index a = action_dim;
  // Policy: tanh trunk (garage's default hidden nonlinearity), xavier_uniform hidden layers, two
  // linear heads (mean, log sigma) stored as one [2A, width] layer.
  policy = nn::make_mlp({.in = input_dim,
                         .hidden = hidden(config),
                         .out = 2 * a,
                         .hidden_act = nn::Act::kTanh,
                         .out_act = nn::Act::kNone,
                         .init = nn::Init::kXavierUniform},
                        rng);
  // Each head separately: xavier_normal x 0.1 with its own fan_out (METRA xavier_normal_ex).
  nn::Linear& head = last_linear(policy);
  for (Index h = 0; h < 2; ++h) {
    nn::Linear part(head.in_features(), a);
    nn::xavier_normal_init(part, rng, config.head_gain);
    head.weight.middleRows(h * a, a) = part.weight;
  }
  head.bias.setZero();
  // Critics: ReLU, xavier_normal weights, zero biases.
  const nn::MlpSpec q_spec{.in = input_dim + a,
                           .hidden = hidden(config),
                           .out = 1,
                           .hidden_act = nn::Act::kRelu,
                           .out_act = nn::Act::kNone,
                           .init = nn::Init::kXavierNormal};
  q1 = nn::make_mlp(q_spec, rng);
  q2 = nn::make_mlp(q_spec, rng);
  q1_target = nn::make_mlp(q_spec, rng);
  q2_target = nn::make_mlp(q_spec, rng);
  nn::copy_params(q1.params(), q1_target.params());
  nn::copy_params(q2.params(), q2_target.params());
  log_alpha = std::log(config.alpha0);
  q1_params_ = q1.params();
  q2_params_ = q2.params();
  q1_target_params_ = q1_target.params();
  q2_target_params_ = q2_target.params();

  const nn::AdamConfig adam{.lr = config.lr};
  policy_opt = std::make_unique<nn::Adam>(policy.params(), adam);
  q_opt = std::make_unique<nn::Adam>(concat(q1.params(), q2.params()), adam);
  alpha_opt = std::make_unique<nn::Adam>(
      std::vector<nn::ParamRef>{{"log_alpha", &log_alpha, &log_alpha_grad, 1}},
      nn::AdamConfig{.lr = config.alpha_lr});
}

float Sac::alpha() const {
  return std::exp(log_alpha);
}

void Sac::sample(const nn::ConstView& out, nn::Rng& rng) {
  const Index a_dim = action_dim_, batch = out.cols();
  nn::View u = u_.resize(a_dim, batch), a = a_.resize(a_dim, batch);
  nn::View eps = eps_.resize(a_dim, batch), logp = logp_.resize(1, batch);
  for (Index b = 0; b < batch; ++b) {
    float lp = 0;
    for (Index j = 0; j < a_dim; ++j) {
      const float ls = std::clamp(out(a_dim + j, b), config_.log_std_min, config_.log_std_max);
      const float e = rng.normal();
      const float uj = out(j, b) + std::exp(ls) * e;
      const float aj = std::tanh(uj);
      eps(j, b) = e;
      u(j, b) = uj;
      a(j, b) = aj;
      // log N(u; mean, sigma) - log(1 - tanh^2 u + 1e-6)  (garage TanhNormal)
      lp += -0.5f * e * e - ls - kHalfLog2Pi - std::log(1.0f - aj * aj + config_.tanh_eps);
    }
    logp(0, b) = lp;
  }
}

void Sac::act(const nn::ConstRef& obs, bool deterministic, nn::Rng& rng, nn::MutRef action) {
  const nn::ConstView out = policy.forward(obs);
  if (deterministic) {
    action = out.topRows(action_dim_).array().tanh().matrix();
    return;
  }
  sample(out, rng);
  action = a_.cview();
}

SacStats Sac::update(const nn::ConstRef& obs, const nn::ConstRef& action,
                     const nn::ConstRef& reward, const nn::ConstRef& next_obs,
                     const nn::ConstRef& done, nn::Rng& rng) {
  begin_update(obs, action, next_obs, rng);
  return finish_update(reward, done, rng);
}

void Sac::begin_update(const nn::ConstRef& obs, const nn::ConstRef& action,
                       const nn::ConstRef& next_obs, nn::Rng& rng) {
  const Index batch = obs.cols(), a_dim = action_dim_, in = input_dim_;
  const float alpha = std::exp(log_alpha);

  // ---- Critic target without the reward: v = min_i Qbar_i(s', a') - alpha log pi(a' | s')
  sample(policy.forward(next_obs), rng);
  nn::View tin = target_in_.resize(in + a_dim, batch);
  tin.topRows(in) = next_obs;
  tin.bottomRows(a_dim) = a_.cview();
  nn::View cin = critic_in_.resize(in + a_dim, batch);
  cin.topRows(in) = obs;
  cin.bottomRows(a_dim) = action;
  // Each critic with its target: the two halves share no data.
  nn::View v = v_next_.resize(2, batch);
  nn::run_pair(
      [&] {
        v.row(0) = q1_target.forward(tin);
        new (&c1_) nn::ConstView(q1.forward(cin));
      },
      [&] {
        v.row(1) = q2_target.forward(tin);
        new (&c2_) nn::ConstView(q2.forward(cin));
      });
  const nn::ConstView logp_next = logp_.cview();
  for (Index b = 0; b < batch; ++b) v(0, b) = std::min(v(0, b), v(1, b)) - alpha * logp_next(0, b);
}

SacStats Sac::finish_update(const nn::ConstRef& reward, const nn::ConstRef& done, nn::Rng& rng) {
  const Index batch = c1_.cols(), a_dim = action_dim_;
  const float inv_b = 1.0f / static_cast<float>(batch);
  const float alpha = std::exp(log_alpha);
  SacStats stats;

  // ---- y = r + gamma (1 - done) v
  nn::View y = y_.resize(1, batch);
  const nn::ConstView v = v_next_.cview();
  for (Index b = 0; b < batch; ++b) {
    y(0, b) = config_.reward_scale * reward(0, b) + config_.gamma * (1.0f - done(0, b)) * v(0, b);
  }

  // ---- Critic loss: 0.5 MSE(Q1, y) + 0.5 MSE(Q2, y), one optimiser over both critics
  q_opt->zero_grad();
  nn::View dq1 = dq1_.resize(1, batch), dq2 = dq2_.resize(1, batch);
  dq1 = (c1_ - y) * inv_b;  // d/dQ1 of 0.5 mean((Q1 - y)^2)
  dq2 = (c2_ - y) * inv_b;
  stats.q_loss = 0.5f * inv_b * ((c1_ - y).squaredNorm() + (c2_ - y).squaredNorm());
  stats.q_mean = c1_.mean();
  nn::run_pair([&] { q1.backward(dq1, /*need_input_grad=*/false); },
               [&] { q2.backward(dq2, /*need_input_grad=*/false); });
  q_opt->step();

  // ---- Policy loss: mean(alpha log pi(a~ | s) - min(Q1, Q2)(s, a~)), a~ reparameterised
  const nn::ConstView pout = policy.forward(critic_in_.cview().topRows(input_dim_));
  sample(pout, rng);
  nn::View cin = critic_in_.view();
  cin.bottomRows(a_dim) = a_.cview();
  // dL/dQ1, dL/dQ2: -1/B on the smaller one (dq1, dq2 reused; each a contiguous row, which binds
  // to backward()'s ConstRef without a copy, unlike a row of a 2 x B matrix).
  nn::View dout = dout_.resize(2 * a_dim, batch);
  // Only dL/da is wanted from the critics: their parameter gradients are not computed.
  q1.set_requires_grad(false);
  q2.set_requires_grad(false);
  nn::ConstView c1 = nn::empty_view(), c2 = nn::empty_view();
  nn::run_pair([&] { new (&c1) nn::ConstView(q1.forward(cin)); },
               [&] { new (&c2) nn::ConstView(q2.forward(cin)); });
  const nn::ConstView logp = logp_.cview();
  float policy_loss = 0, logp_sum = 0;
  for (Index b = 0; b < batch; ++b) {
    const bool first = c1(0, b) <= c2(0, b);
    dq1(0, b) = first ? -inv_b : 0.0f;
    dq2(0, b) = first ? 0.0f : -inv_b;
    policy_loss += alpha * logp(0, b) - std::min(c1(0, b), c2(0, b));
    logp_sum += logp(0, b);
  }
  stats.policy_loss = policy_loss * inv_b;
  stats.entropy = -logp_sum * inv_b;
  nn::ConstView dx1 = nn::empty_view(), dx2 = nn::empty_view();
  nn::run_pair([&] { new (&dx1) nn::ConstView(q1.backward(dq1, /*need_input_grad=*/true)); },
               [&] { new (&dx2) nn::ConstView(q2.backward(dq2, /*need_input_grad=*/true)); });
  dout.topRows(a_dim) = dx1.bottomRows(a_dim) + dx2.bottomRows(a_dim);
  q1.set_requires_grad(true);
  q2.set_requires_grad(true);
  // Chain rule through a = tanh(u), u = mean + sigma eps, and log pi (see sample()):
  //   d logpi / du = 2 a (1 - a^2) / (1 - a^2 + 1e-6),  d logpi / d log sigma (direct) = -1.
  const nn::ConstView a = a_.cview(), eps = eps_.cview();
  for (Index b = 0; b < batch; ++b) {
    for (Index j = 0; j < a_dim; ++j) {
      const float aj = a(j, b), one_m = 1.0f - aj * aj;
      const float raw_ls = pout(a_dim + j, b);
      const float ls = std::clamp(raw_ls, config_.log_std_min, config_.log_std_max);
      const float sigma_eps = std::exp(ls) * eps(j, b);
      const float dlogp_du = 2.0f * aj * one_m / (one_m + config_.tanh_eps);
      const float dl_du = alpha * inv_b * dlogp_du + dout(j, b) * one_m;
      dout(j, b) = dl_du;
      const bool inside = raw_ls >= config_.log_std_min && raw_ls <= config_.log_std_max;
      dout(a_dim + j, b) = inside ? dl_du * sigma_eps - alpha * inv_b : 0.0f;
    }
  }
  policy_opt->zero_grad();
  policy.backward(dout, /*need_input_grad=*/false);
  policy_opt->step();

  // ---- Temperature: loss = mean(-log alpha (log pi + H_target)), log pi detached
  const float mean_logp = logp_sum * inv_b;
  stats.alpha_loss = -log_alpha * (mean_logp + target_entropy_);
  alpha_opt->zero_grad();
  log_alpha_grad = -(mean_logp + target_entropy_);
  alpha_opt->step();
  stats.alpha = std::exp(log_alpha);

  // ---- Polyak averaging of the critics' targets: theta_bar <- (1 - tau) theta_bar + tau theta
  nn::run_pair([&] { nn::polyak_update(q1_params_, q1_target_params_, config_.tau); },
               [&] { nn::polyak_update(q2_params_, q2_target_params_, config_.tau); });
  return stats;
}

nn::Sequential Sac::deterministic_policy() const {
  nn::Sequential out;
  for (size_t i = 0; i + 1 < policy.size(); ++i) out.add(policy.layer(i).clone());
  const auto& head = static_cast<const nn::Linear&>(policy.layer(policy.size() - 1));
  auto& mean = out.emplace<nn::Linear>(head.in_features(), Index{action_dim_});
  mean.weight = head.weight.topRows(action_dim_);
  mean.bias = head.bias.head(action_dim_);
  out.emplace<nn::Tanh>();
  return out;
}

}  // namespace dodont::sac
