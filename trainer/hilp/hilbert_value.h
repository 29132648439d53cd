// HILP's Hilbert representation objective (Park, Kreiman, Levine, ICML 2024; the released code,
// seohongpark/HILP hilp_zsrl/url_benchmark/agent/sf.py, class HILP): phi is trained so that the
// goal-conditioned value V(s, g) = -||phi(s) - phi(g)|| is minus the temporal distance from s to g,
// by expectile regression against EMA target twins (nets 1 and 2):
//   r = 0, m = 0 where s reaches g (||s - g|| < 1e-6 on raw observations), else r = -1, m = 1
//   adv   = r + gamma m min(Vt1(s', g), Vt2(s', g)) - (Vt1(s, g) + Vt2(s, g)) / 2
//   q_i   = r + gamma m Vt_i(s', g)
//   L_phi = sum_i mean_B[ w (q_i - V_i(s, g))^2 ],  w = tau if adv >= 0 else 1 - tau
// with V = -sqrt(max(||phi(s) - phi(g)||^2, 1e-6)) and Vt the same on the targets. The advantage
// uses target values only, so w carries no gradient. Matrices are [features, batch].
#pragma once

#include "nn/tensor.h"

namespace dodont::hilp {

struct HilbertValueConfig {
  float discount = 0.98f;  // hilp_discount of the cheetah and quadruped runs (0.96 walker)
  float expectile = 0.5f;  // tau of every HILP zero-shot run (0.9 for the goal-conditioned HILP-G)
};

// V(s, g) = -sqrt(max(||phi_s - phi_g||^2, 1e-6)) per column, into value [1, B].
void hilbert_value(const nn::ConstRef& phi_s, const nn::ConstRef& phi_g, nn::MutRef value);

// 1 where the raw observations s and g are the same state (||s - g|| < 1e-6), else 0: [1, B].
void goal_reached(const nn::ConstRef& obs, const nn::ConstRef& goal, nn::MutRef reached);

// The expectile weight w per column from the target twins' values at (s, g) and (s', g).
void expectile_weights(const HilbertValueConfig& c, const nn::ConstRef& reached,
                       const nn::ConstRef& target1_s, const nn::ConstRef& target2_s,
                       const nn::ConstRef& target1_next, const nn::ConstRef& target2_next,
                       nn::MutRef weight);

// One twin's term mean_B[w (q - V(s, g))^2] with q = r + gamma m target_next; returns it and
// writes its gradient with respect to phi(s) and phi(g) ([D, B] each). Where ||phi_s - phi_g||^2
// is clamped at 1e-6, V is constant and the gradient is zero, as in the released code.
float expectile_value_loss(const HilbertValueConfig& c, const nn::ConstRef& reached,
                           const nn::ConstRef& weight, const nn::ConstRef& target_next,
                           const nn::ConstRef& phi_s, const nn::ConstRef& phi_g,
                           nn::MutRef grad_phi_s, nn::MutRef grad_phi_g);

}  // namespace dodont::hilp
