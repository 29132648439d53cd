// Random-rollout observation statistics, and the normaliser as a graph's first layer.
#include "dodont/obs_normalizer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "envs/env.h"
#include "envs/robot_model.h"
#include "nn/linear.h"
#include "nn/rng.h"

namespace dodont::dodont {

void ObsNormalizer::apply(nn::MutRef x) const {
  const auto n = static_cast<nn::Index>(scale.size());
  for (nn::Index c = 0; c < x.cols(); ++c)
    for (nn::Index i = 0; i < n; ++i)
      x(i, c) = scale[static_cast<size_t>(i)] * x(i, c) + shift[static_cast<size_t>(i)];
}

nn::Sequential ObsNormalizer::prepend_to(const nn::Sequential& net) const {
  nn::Sequential out;
  if (active()) {
    const auto n = static_cast<nn::Index>(scale.size());
    const nn::Index in = net.in_features();
    if (in < n)
      throw std::logic_error("ObsNormalizer::prepend_to: the network takes " + std::to_string(in) +
                             " inputs, fewer than the " + std::to_string(n) + " observed");
    auto& fc = out.emplace<nn::Linear>(in, in);
    fc.weight.setIdentity();
    fc.bias.setZero();
    for (nn::Index i = 0; i < n; ++i) {
      fc.weight(i, i) = scale[static_cast<size_t>(i)];
      fc.bias[i] = shift[static_cast<size_t>(i)];
    }
  }
  for (size_t i = 0; i < net.size(); ++i) out.add(net.layer(i).clone());
  return out;
}

ObsNormalizer measure_random_rollouts(envs::Robot robot, int rollouts, int steps, uint64_t seed) {
  envs::Env env(envs::load_robot(robot));
  const int d = env.obs_dim();
  std::vector<double> sum(static_cast<size_t>(d), 0.0), sum_sq(static_cast<size_t>(d), 0.0);
  std::vector<float> action(static_cast<size_t>(env.action_dim()));
  nn::Rng rng(seed ^ 0x6E6F726Dull);  // "norm"
  int64_t count = 0;
  auto add = [&](std::span<const float> obs) {
    for (int i = 0; i < d; ++i) {
      const double v = obs[static_cast<size_t>(i)];
      sum[static_cast<size_t>(i)] += v;
      sum_sq[static_cast<size_t>(i)] += v * v;
    }
    ++count;
  };
  for (int r = 0; r < rollouts; ++r) {
    add(env.reset(rng.next_u64()));
    for (int t = 0; t < steps && !env.done(); ++t) {
      for (float& a : action) a = rng.uniform(-1.0f, 1.0f);
      add(env.step(action));
    }
  }
  ObsNormalizer out;
  for (int i = 0; i < d; ++i) {
    const double mean = count > 0 ? sum[static_cast<size_t>(i)] / static_cast<double>(count) : 0.0;
    const double var =
        count > 0 ? sum_sq[static_cast<size_t>(i)] / static_cast<double>(count) - mean * mean : 0.0;
    const double sd = std::sqrt(std::max(var, 0.0));
    const double s = sd < 1e-6 ? 1.0 : 1.0 / sd;
    out.scale.push_back(static_cast<float>(s));
    out.shift.push_back(static_cast<float>(-mean * s));
  }
  return out;
}

}  // namespace dodont::dodont
