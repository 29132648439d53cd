// DoDont (Kim et al., NeurIPS 2024): METRA whose reward is scaled by a frozen instruction network,
// r = alpha p_hat(s, s') (phi(s') - phi(s))^T z, with p_hat computed once per transition at
// collection time and stored in the replay buffer (docs/ARCHITECTURE.md §5,
// docs/facts/metra-dmc.md §5). Also the paper's ablations, and the scorer interface.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "dodont/transition_scorer.h"
#include "metra/metra.h"
#include "nn/sequential.h"

namespace dodont::dodont {

// How p_hat enters METRA (flag --variant).
enum class Variant {
  kMetra,        // plain METRA: p_hat ignored (stored as 1)
  kDodont,       // r = alpha p_hat r_METRA (Eq. 7, §5.3.2 with alpha)
  kOnlyDos,      // "Only Do's" ablation: r = alpha max(p_hat, 0.5) r_METRA
  kAdditive,     // additive ablation: r = r_METRA + alpha p_hat
  kConstraint,   // delayed signal (Eq. 5-6): |dphi| <= p_hat in phi's constraint, on METRA's
                 // mean-over-dims form |dphi|^2 / D <= p_hat^2; the policy only feels it once phi
                 // has moved (see DESIGN.md)
  kPhiWeighted,  // Eq. 7 read literally: p_hat also weights phi's objective,
                 // J_phi = E[p_hat dphi^T z + lambda pen]; the reward as kDodont (Algorithm 1
                 // trains phi on METRA's objective, the default)
};
const char* variant_name(Variant v);
std::optional<Variant> variant_from_name(std::string_view name);

struct DodontConfig {
  Variant variant = Variant::kDodont;
  float alpha = 2.0f;  // DoDont Table 2: instruction network coefficient 2 (online DMC)
};

// The shaped reward of one transition from METRA's r and the stored p_hat.
float shaped_reward(const DodontConfig& c, float r_metra, float p_hat);

// One DoDont gradient step: phi (with p_hat in the constraint for kConstraint), log lambda,
// rewards recomputed with the new phi, shaped with the stored p_hat, then SAC.
metra::MetraStats dodont_update(metra::Metra& m, const DodontConfig& c,
                                const metra::Minibatch& batch, nn::Matrix* reward_buffer,
                                nn::Rng& rng);

// A frozen state scorer p_hat(s, s'): any float graph `instruction` or `safety` of a checkpoint
// whose input is concat(s, s') (2 obs_dim) and output 1 value. The output is mapped to [0, 1]:
// (y + 1) / 2 after a final tanh (the paper's tanh-bounded head), y after a final sigmoid,
// clamp(y, 0, 1) otherwise.
class Scorer final : public TransitionScorer {
 public:
  // Throws std::runtime_error (one line) for a missing file, no such graph, or wrong sizes.
  static Scorer load(const std::string& path, int obs_dim);
  explicit Scorer(nn::Sequential net, std::string graph = "safety");

  // p_hat for the columns of pairs [2 obs_dim, n] into out [1, n].
  void score(const nn::ConstRef& pairs, nn::MutRef out) override;
  const std::string& graph() const override { return graph_; }

 private:
  enum class Map { kTanh, kSigmoid, kClamp };
  nn::Sequential net_;
  std::string graph_;
  Map map_;
};

}  // namespace dodont::dodont
