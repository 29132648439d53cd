// SAC's hyperparameters as METRA uses them, in one place (source: docs/facts/metra-dmc.md §1.5,
// METRA's tests/main.py and iod/sac_utils.py).
#pragma once

namespace dodont::sac {

struct SacConfig {
  int hidden_width = 1024;  // METRA --model_master_dim 1024 (DoDont Table 2: 2 x 1024)
  int hidden_layers = 2;    // METRA: [1024, 1024] for policy and critics
  double lr = 1e-4;         // METRA --common_lr 1e-4 (policy, critics and alpha)
  double alpha_lr = 1e-4;   // METRA: alpha's lr = common_lr (Kitchen: 0, fixed alpha)
  float gamma = 0.99f;      // METRA --sac_discount 0.99
  float tau = 0.005f;       // METRA Polyak rate (DoDont Table 2: target smoothing 0.995)
  float alpha0 = 0.01f;     // METRA --alpha 0.01: log alpha starts at ln(0.01)
  float target_entropy_per_action_dim = -0.5f;  // METRA: H_target = -|A| / 2 (sac_target_coef 1)
  float log_std_min = -13.815511f;              // garage: log sigma clamped to [ln 1e-6, 2]
  float log_std_max = 2.0f;
  float tanh_eps = 1e-6f;     // garage TanhNormal: log(1 - tanh^2 u + 1e-6)
  float head_gain = 0.1f;     // METRA xavier_normal_ex: policy heads' init x 0.1
  float reward_scale = 1.0f;  // METRA --sac_scale_reward 1
};

}  // namespace dodont::sac
