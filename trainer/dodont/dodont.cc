// DoDont's reward shaping, its gradient step and the frozen scorer.
#include "dodont/dodont.h"

#include <algorithm>
#include <stdexcept>
#include <vector>

#include "dodont/file_io.h"
#include "dodont/runtime.h"
#include "nn/checkpoint.h"

namespace dodont::dodont {

const char* variant_name(Variant v) {
  switch (v) {
    case Variant::kMetra:
      return "metra";
    case Variant::kDodont:
      return "dodont";
    case Variant::kOnlyDos:
      return "only-dos";
    case Variant::kAdditive:
      return "additive";
    case Variant::kConstraint:
      return "constraint";
    case Variant::kPhiWeighted:
      return "phi-weighted";
  }
  return "?";
}

std::optional<Variant> variant_from_name(std::string_view name) {
  for (Variant v : {Variant::kMetra, Variant::kDodont, Variant::kOnlyDos, Variant::kAdditive,
                    Variant::kConstraint, Variant::kPhiWeighted}) {
    if (name == variant_name(v)) return v;
  }
  return std::nullopt;
}

float shaped_reward(const DodontConfig& c, float r, float p) {
  switch (c.variant) {
    case Variant::kMetra:
      return r;
    case Variant::kDodont:
    case Variant::kPhiWeighted:
      return c.alpha * p * r;
    case Variant::kOnlyDos:
      return c.alpha * std::max(p, 0.5f) * r;
    case Variant::kAdditive:
      return r + c.alpha * p;
    case Variant::kConstraint:
      return r;
  }
  return r;
}

metra::MetraStats dodont_update(metra::Metra& m, const DodontConfig& c,
                                const metra::Minibatch& batch, nn::Matrix* reward, nn::Rng& rng) {
  // 1-2. phi and log lambda as in METRA (p_hat bounds the latent step for kConstraint, weights
  // phi's reward term for kPhiWeighted); 3. METRA's reward with the updated phi, scaled by the
  // stored p_hat; 4. SAC.
  const nn::Matrix* bound = c.variant == Variant::kConstraint ? &batch.score : nullptr;
  const nn::Matrix* weight = c.variant == Variant::kPhiWeighted ? &batch.score : nullptr;
  const metra::MetraStats stats = m.update_shaped(
      batch, bound,
      [&](nn::View r) {
        for (nn::Index b = 0; b < r.cols(); ++b)
          r(0, b) = shaped_reward(c, r(0, b), batch.score(0, b));
      },
      rng, weight);
  const nn::Index n = batch.obs.cols();
  if (reward->cols() != n) reward->resize(1, n);
  *reward = m.last_reward();
  return stats;
}

Scorer::Scorer(nn::Sequential net, std::string graph)
    : net_(std::move(net)), graph_(std::move(graph)) {
  const std::string last = net_.size() ? net_.layer(net_.size() - 1).kind() : "";
  map_ = last == "tanh" ? Map::kTanh : last == "sigmoid" ? Map::kSigmoid : Map::kClamp;
}

Scorer Scorer::load(const std::string& path, int obs_dim) {
  FileStorage storage;
  size_t size = 0;
  std::string error;
  if (!read_file_aligned(path, &storage, &size, &error)) throw std::runtime_error(error);
  Model model;
  Error err;
  if (model_load(reinterpret_cast<const uint8_t*>(storage.data()), size, &model, &err) !=
      Status::kOk) {
    throw std::runtime_error(path + ": " + err.message);
  }
  for (const char* graph : {"instruction", "safety"}) {
    if (model_find_graph(model, graph) == format::kNone) continue;
    nn::Sequential net;
    if (!nn::read_sequential(model, graph, &net, &error))
      throw std::runtime_error(path + ": " + error);
    if (net.in_features() != 2 * obs_dim || net.out_features() != 1) {
      throw std::runtime_error(
          path + ": graph '" + graph + "' takes " + std::to_string(net.in_features()) +
          " inputs and gives " + std::to_string(net.out_features()) +
          " outputs; a state scorer needs (s, s') = " + std::to_string(2 * obs_dim) +
          " inputs and 1 output");
    }
    return Scorer(std::move(net), graph);
  }
  throw std::runtime_error(path + ": no graph 'instruction' or 'safety'");
}

void Scorer::score(const nn::ConstRef& pairs, nn::MutRef out) {
  const nn::ConstView y = net_.forward(pairs);
  switch (map_) {
    case Map::kTanh:
      out = ((y.array() + 1.0f) * 0.5f).matrix();
      break;
    case Map::kSigmoid:
      out = y;
      break;
    case Map::kClamp:
      out = y.array().min(1.0f).max(0.0f).matrix();
      break;
  }
}

}  // namespace dodont::dodont
