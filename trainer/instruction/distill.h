// The state-based safety scorer: an MLP on (s, s') that a robot without a third-person camera can
// run on its own transitions. Trained either to match p̂ψ on rendered transitions (distillation,
// soft BCE targets) or directly from Do (1) / Don't (0) state trajectories; written as graph
// `safety` (input 1 x 1 x 2·obs_dim = [s, s'], output sigmoid p in [0, 1]).
#pragma once

#include <mujoco/mujoco.h>

#include <functional>
#include <string>
#include <vector>

#include "dodont/model_writer.h"
#include "instruction/pixel_scorer.h"
#include "instruction/trajectory_csv.h"
#include "nn/sequential.h"

namespace dodont::instruction {

struct StateScorerConfig {
  std::vector<int> hidden = {256, 256};  // as the policy / phi MLPs (docs/facts/metra-dmc.md §1.5)
  double lr = 1e-3;
  int batch = 256;
  int epochs = 30;
  double val_fraction = 0.25;  // share of trajectories held out
  uint64_t seed = 1;
};

// Transitions of many trajectories: column t of x is [s_t, s_t+1]; target in [0, 1].
struct TransitionSet {
  int obs_dim = 0;
  std::vector<float> x;  // 2 obs_dim per transition, back to back
  std::vector<float> target;
  std::vector<size_t> trajectory;  // which trajectory each transition came from
  size_t size() const { return target.size(); }
  // Appends the trajectory's transitions with one target each (targets.size() == rows() - 1).
  void add(const Trajectory& t, const std::vector<float>& targets, size_t trajectory_id);
};

struct StateScorerEpoch {
  int epoch = 0;
  double train_loss = 0;
  double val_agreement = 0;  // (p >= 0.5) == (target >= 0.5) on held-out trajectories
  double val_mae = 0;        // mean |p - target|
  double val_auc = 0;        // against the binarised targets (NaN if one class is absent)
};

// Which trajectories train_state_scorer holds out (indexed by trajectory id): round(val_fraction
// x n) of each class's n trajectories, at least 1 and never all when the class has 2 or more, so
// validation sees both classes whenever it can. A trajectory's class is whether its mean target is
// >= 0.5.
std::vector<bool> held_out_trajectories(const TransitionSet& data, double val_fraction);

// Trains the MLP (output logits; BCE with logits on soft targets, Adam) and returns it with a
// final sigmoid appended (the deploy form). Holds out whole trajectories of each class
// (held_out_trajectories).
nn::Sequential train_state_scorer(const TransitionSet& data, const StateScorerConfig& c,
                                  std::vector<StateScorerEpoch>* epochs,
                                  const std::function<void(const StateScorerEpoch&)>& on_epoch);

// p̂ψ of each transition of a trajectory: every row's qpos / qvel is set into d, mj_forward
// computes the kinematics, the scorer renders it. Throws when the trajectory's sizes differ from
// the model's.
std::vector<float> teacher_scores(const mjModel* m, mjData* d, PixelScorer& scorer,
                                  const Trajectory& t);

// The oracle in place of p_hat (DoDont paper §5.3.2's "METRA with a hand-written safe-side
// function"): on [s, s'], p = sigmoid(gain x') on the safe side of x = 0 (hazard_left: safe is
// x > 0), x' the torso's x after the transition, found by name in `observation` (the host
// layout's: "q:rootx", "q:x" or "xpos:torso:0"; *x_element gets its index). Throws
// std::runtime_error when the observation has none.
nn::Sequential oracle_scorer(const std::vector<std::string>& observation, bool hazard_left,
                             double gain, int* x_element);

// Adds graph `safety` (a deploy-form MLP ending in sigmoid) and its metadata.
bool add_safety_graph(ModelWriter& w, const nn::Sequential& net, int obs_dim, std::string* error);

}  // namespace dodont::instruction
