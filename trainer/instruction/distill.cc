// Training the state scorer by distillation or from labelled trajectories.
#include "instruction/distill.h"

#include <cmath>
#include <stdexcept>

#include "instruction/metrics.h"
#include "nn/adam.h"
#include "nn/checkpoint.h"
#include "nn/linear.h"
#include "nn/losses.h"

namespace dodont::instruction {

void TransitionSet::add(const Trajectory& t, const std::vector<float>& targets,
                        size_t trajectory_id) {
  if (obs_dim == 0) obs_dim = t.obs_dim;
  if (t.obs_dim != obs_dim) {
    throw std::invalid_argument("trajectories of different observation sizes (" +
                                std::to_string(t.obs_dim) + " and " + std::to_string(obs_dim) +
                                ")");
  }
  for (size_t r = 0; r + 1 < t.rows(); ++r) {
    x.insert(x.end(), t.obs[r].begin(), t.obs[r].end());
    x.insert(x.end(), t.obs[r + 1].begin(), t.obs[r + 1].end());
    target.push_back(targets.at(r));
    trajectory.push_back(trajectory_id);
  }
}

std::vector<bool> held_out_trajectories(const TransitionSet& data, double val_fraction) {
  size_t n_traj = 0;
  for (const size_t t : data.trajectory) n_traj = std::max(n_traj, t + 1);
  // A trajectory's class is its mean target rounded: exact for labelled Do / Don't files, the
  // teacher's majority verdict for scored replay.
  std::vector<double> sum(n_traj, 0.0);
  std::vector<size_t> count(n_traj, 0);
  for (size_t i = 0; i < data.size(); ++i) {
    sum[data.trajectory[i]] += data.target[i];
    ++count[data.trajectory[i]];
  }
  std::vector<bool> is_val(n_traj, false);
  for (const bool positive : {true, false}) {
    std::vector<size_t> ids;
    for (size_t t = 0; t < n_traj; ++t) {
      if (count[t] > 0 && (sum[t] >= 0.5 * static_cast<double>(count[t])) == positive) {
        ids.push_back(t);
      }
    }
    const size_t n = ids.size();
    if (val_fraction <= 0 || n < 2) continue;  // a lone trajectory of a class stays in training
    const size_t n_val = std::clamp<size_t>(
        static_cast<size_t>(std::lround(val_fraction * static_cast<double>(n))), 1, n - 1);
    // Every k-th of the class, from the middle of each stretch: deterministic and spread out.
    for (size_t i = 0; i < n_val; ++i) is_val[ids[(i * n) / n_val + (n / n_val) / 2]] = true;
  }
  return is_val;
}

nn::Sequential train_state_scorer(const TransitionSet& data, const StateScorerConfig& c,
                                  std::vector<StateScorerEpoch>* epochs,
                                  const std::function<void(const StateScorerEpoch&)>& on_epoch) {
  if (data.size() == 0) throw std::invalid_argument("no transitions to train the state scorer on");
  nn::Rng rng(c.seed);
  const std::vector<bool> is_val = held_out_trajectories(data, c.val_fraction);
  std::vector<size_t> train, val;
  for (size_t i = 0; i < data.size(); ++i) (is_val[data.trajectory[i]] ? val : train).push_back(i);
  if (train.empty()) throw std::invalid_argument("no training transitions left after the split");

  const nn::Index in = 2 * data.obs_dim;
  nn::MlpSpec spec;
  spec.in = in;
  for (const int h : c.hidden) spec.hidden.push_back(h);
  spec.out = 1;
  nn::Sequential net = nn::make_mlp(spec, rng);
  nn::AdamConfig ac;
  ac.lr = c.lr;
  nn::Adam adam(net.params(), ac);
  const nn::Index B = c.batch;
  nn::Matrix x(in, B), y(1, B), g(1, B);
  auto column = [&](size_t i) { return data.x.data() + i * static_cast<size_t>(in); };

  std::vector<float> val_targets;
  for (const size_t i : val) val_targets.push_back(data.target[i]);
  const int steps = std::max<int>(1, static_cast<int>((train.size() + B - 1) / B));
  for (int epoch = 1; epoch <= c.epochs; ++epoch) {
    double loss = 0;
    for (int s = 0; s < steps; ++s) {
      for (nn::Index j = 0; j < B; ++j) {
        const size_t i = train[rng.below(train.size())];
        std::copy(column(i), column(i) + in, x.col(j).data());
        y(0, j) = data.target[i];
      }
      const nn::ConstView logits = net.forward(x);
      loss += nn::bce_with_logits_loss(logits, y, g);
      adam.zero_grad();
      net.backward(g, false);
      adam.step();
    }
    StateScorerEpoch r;
    r.epoch = epoch;
    r.train_loss = loss / steps;
    r.val_agreement = r.val_mae = r.val_auc = std::nan("");
    if (!val.empty()) {
      std::vector<float> p;
      nn::Matrix xv(in, 1);
      for (size_t b0 = 0; b0 < val.size(); b0 += static_cast<size_t>(B)) {
        const nn::Index n = static_cast<nn::Index>(std::min(val.size() - b0, size_t(B)));
        xv.resize(in, n);
        for (nn::Index j = 0; j < n; ++j) {
          const size_t i = val[b0 + static_cast<size_t>(j)];
          std::copy(column(i), column(i) + in, xv.col(j).data());
        }
        const nn::ConstView lv = net.forward(xv);
        for (nn::Index j = 0; j < n; ++j) p.push_back(1.0f / (1.0f + std::exp(-lv(0, j))));
      }
      double mae = 0;
      std::vector<float> binary(val_targets.size());
      for (size_t i = 0; i < p.size(); ++i) {
        mae += std::fabs(p[i] - val_targets[i]);
        binary[i] = val_targets[i] >= 0.5f ? 1.0f : 0.0f;
      }
      r.val_mae = mae / static_cast<double>(p.size());
      r.val_agreement = accuracy(p, binary);
      r.val_auc = roc_auc(p, binary);
    }
    epochs->push_back(r);
    if (on_epoch) on_epoch(r);
  }
  net.emplace<nn::Sigmoid>();
  return net;
}

std::vector<float> teacher_scores(const mjModel* m, mjData* d, PixelScorer& scorer,
                                  const Trajectory& t) {
  if (t.nq != m->nq || t.nv != m->nv) {
    throw std::invalid_argument("trajectory has nq " + std::to_string(t.nq) + ", nv " +
                                std::to_string(t.nv) + "; the model has nq " +
                                std::to_string(m->nq) + ", nv " + std::to_string(m->nv));
  }
  for (size_t r = 0; r < t.rows(); ++r) {
    std::copy(t.qpos[r].begin(), t.qpos[r].end(), d->qpos);
    std::copy(t.qvel[r].begin(), t.qvel[r].end(), d->qvel);
    mj_forward(m, d);
    scorer.push(d);
  }
  return scorer.score_pushed();
}

bool add_safety_graph(ModelWriter& w, const nn::Sequential& net, int obs_dim, std::string* error) {
  if (!nn::write_sequential(w, "safety", net, error)) return false;
  w.set_u32("safety.obs_dim", static_cast<uint32_t>(obs_dim));
  w.set_string("safety.input_layout", "[s, s']: obs of s then obs of s' (2 x obs_dim)");
  w.set_string("safety.output", "p in [0, 1], sigmoid; Do >= dodont.safety_threshold");
  return true;
}

nn::Sequential oracle_scorer(const std::vector<std::string>& observation, bool hazard_left,
                             double gain, int* x_element) {
  const int n = static_cast<int>(observation.size());
  int x = -1;  // a root slide joint, or the torso's position
  for (const char* name : {"q:rootx", "q:x", "xpos:torso:0"}) {
    for (int k = 0; k < n && x < 0; ++k) {
      if (observation[static_cast<size_t>(k)] == name) x = k;
    }
  }
  if (x < 0)
    throw std::runtime_error("the observation has no torso x (q:rootx, q:x, xpos:torso:0)");
  nn::Sequential net;
  auto& l = net.emplace<nn::Linear>(2 * n, 1);
  l.weight.setZero();
  l.bias.setZero();
  l.weight(0, n + x) = static_cast<float>(hazard_left ? gain : -gain);
  net.emplace<nn::Sigmoid>();
  *x_element = x;
  return net;
}

}  // namespace dodont::instruction
