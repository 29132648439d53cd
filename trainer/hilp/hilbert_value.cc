// HILP's Hilbert representation objective: values, expectile weights, one twin's loss and its
// gradient (formulas in hilbert_value.h).
#include "hilp/hilbert_value.h"

#include <algorithm>
#include <cmath>

namespace dodont::hilp {
namespace {

constexpr float kMinSquaredDistance = 1e-6f;  // the clamp inside V (sf.py)
constexpr float kSameState = 1e-6f;           // ||s - g|| below this: g reached

}  // namespace

void hilbert_value(const nn::ConstRef& phi_s, const nn::ConstRef& phi_g, nn::MutRef value) {
  for (nn::Index b = 0; b < phi_s.cols(); ++b) {
    const float d2 = (phi_s.col(b) - phi_g.col(b)).squaredNorm();
    value(0, b) = -std::sqrt(std::max(d2, kMinSquaredDistance));
  }
}

void goal_reached(const nn::ConstRef& obs, const nn::ConstRef& goal, nn::MutRef reached) {
  for (nn::Index b = 0; b < obs.cols(); ++b)
    reached(0, b) = (obs.col(b) - goal.col(b)).norm() < kSameState ? 1.0f : 0.0f;
}

void expectile_weights(const HilbertValueConfig& c, const nn::ConstRef& reached,
                       const nn::ConstRef& target1_s, const nn::ConstRef& target2_s,
                       const nn::ConstRef& target1_next, const nn::ConstRef& target2_next,
                       nn::MutRef weight) {
  for (nn::Index b = 0; b < reached.cols(); ++b) {
    const float r = reached(0, b) > 0 ? 0.0f : -1.0f, m = -r;
    const float next = std::min(target1_next(0, b), target2_next(0, b));
    const float adv = r + c.discount * m * next - 0.5f * (target1_s(0, b) + target2_s(0, b));
    weight(0, b) = adv >= 0 ? c.expectile : 1.0f - c.expectile;
  }
}

float expectile_value_loss(const HilbertValueConfig& c, const nn::ConstRef& reached,
                           const nn::ConstRef& weight, const nn::ConstRef& target_next,
                           const nn::ConstRef& phi_s, const nn::ConstRef& phi_g,
                           nn::MutRef grad_phi_s, nn::MutRef grad_phi_g) {
  const nn::Index batch = phi_s.cols();
  const auto b_f = static_cast<float>(batch);
  double loss = 0;
  for (nn::Index b = 0; b < batch; ++b) {
    const float r = reached(0, b) > 0 ? 0.0f : -1.0f, m = -r;
    const float q = r + c.discount * m * target_next(0, b);
    const auto d = phi_s.col(b) - phi_g.col(b);
    const float d2 = d.squaredNorm();
    const float norm = std::sqrt(std::max(d2, kMinSquaredDistance));
    const float e = q + norm;  // q - V
    loss += double{weight(0, b)} * e * e;
    // d/dphi_s of w (q + ||d||)^2 / B = 2 w e d / (||d|| B); phi_g gets the opposite
    const float k = d2 > kMinSquaredDistance ? 2.0f * weight(0, b) * e / (norm * b_f) : 0.0f;
    grad_phi_s.col(b) = k * d;
    grad_phi_g.col(b) = -k * d;
  }
  return static_cast<float>(loss / static_cast<double>(batch));
}

}  // namespace dodont::hilp
