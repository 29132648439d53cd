// METRA's hyperparameters in one place, with their sources (docs/facts/metra-dmc.md §1,
// DoDont Table 2 for state-based DMC). The SAC part is sac::SacConfig.
#pragma once

#include <cstdint>

#include "sac/sac_config.h"

namespace dodont::metra {

struct MetraConfig {
  int skill_dim = 4;              // DoDont Table 2: 4-D continuous skills for DMC
  int phi_width = 1024;           // METRA: phi MLP obs -> 1024 -> 1024 -> D (ReLU)
  int phi_layers = 2;             // METRA
  double phi_lr = 1e-4;           // METRA --common_lr
  double dual_lr = 1e-4;          // METRA dual_lr defaults to common_lr
  float dual_lambda0 = 30.0f;     // METRA --dual_lam 30 (DoDont Table 2: lambda_0 = 30)
  float dual_slack = 1e-3f;       // METRA --dual_slack 1e-3 (epsilon)
  int episodes_per_epoch = 8;     // METRA --traj_batch_size 8
  int grad_steps_per_epoch = 50;  // DoDont Table 2: 50 for state DMC (METRA default 200: pixels)
  int batch_size = 256;           // METRA --trans_minibatch_size 256
  int64_t buffer_capacity = 1000000;  // DoDont Table 2: 1e6 for state DMC
  int64_t min_buffer_size = 10000;    // METRA --sac_min_buffer_size: warm-up before updates
  // METRA --normalizer_type preset (its state-based runs): inputs (obs - mean) / std, measured on
  // this many random-action rollouts of 50 env steps ("10000 length-50 random rollouts",
  // iod/utils.py). 0 = off (as METRA's pixel runs).
  int normalizer_rollouts = 10000;
  int normalizer_rollout_steps = 50;  // METRA: "length-50"
  sac::SacConfig sac;
};

}  // namespace dodont::metra
