// METRA's observation normaliser for state-based runs (`--normalizer_type preset`, iod/utils.py):
// every network sees (obs - mean) / std, with mean and std per state dimension measured on
// random-action rollouts of 50 env steps (without early termination). METRA ships such presets
// for its state-based HalfCheetah and Ant; ours are measured the same way on our own models at
// the start of a run, and stored in the checkpoint so a resumed run uses the same ones.
//
// The deployable graphs take raw observations: fold_into() moves the normalisation into the first
// Linear layer, so the exporter, the runtime and every consumer of graphs `policy` and `phi`
// never see it.
#pragma once

#include <cstdint>
#include <vector>

#include "envs/robot.h"
#include "nn/sequential.h"
#include "nn/tensor.h"

namespace dodont::dodont {

struct ObsNormalizer {
  // normalised = scale * obs + shift, per dimension (scale = 1 / std, shift = -mean / std).
  std::vector<float> scale, shift;

  bool active() const { return !scale.empty(); }
  // Normalises rows [0, scale.size()) of every column of x in place (no allocation).
  void apply(nn::MutRef x) const;
  // Rewrites the first layer of net (a Linear over [obs; rest]) so that net(raw) equals the
  // original net(normalised); the columns past the observation (skill, goal) are untouched.
  // Throws std::logic_error when the first layer is not a Linear at least obs-wide.
  void fold_into(nn::Sequential& net) const;
};

// mean and std over every observation of `rollouts` episodes of `steps` uniform random actions
// from the robot's reset distribution (episode k resets with a seed drawn from `seed`). A
// dimension that never varies (std below 1e-6) keeps scale 1.
ObsNormalizer measure_random_rollouts(envs::Robot robot, int rollouts, int steps, uint64_t seed);

}  // namespace dodont::dodont
