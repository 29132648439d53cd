// METRA's observation normaliser for state-based runs (`--normalizer_type preset`, iod/utils.py):
// every network sees (obs - mean) / std, with mean and std per state dimension measured on
// random-action rollouts of 50 env steps (without early termination). METRA ships such presets
// for its state-based HalfCheetah and Ant; ours are measured the same way on our own models at
// the start of a run, and stored in the checkpoint so a resumed run uses the same ones.
//
// The deployable graphs take raw observations: prepend_to() writes the normalisation as a first
// fully_connected layer with a diagonal weight, so the exporter, the runtime and every consumer of
// graphs `policy` and `phi` see an ordinary MLP. It is kept as a layer of its own, not folded into
// the next one: folding multiplies weight columns by scales up to ~30 (the cheetah's rootz), and
// int8 weights quantised per output channel then lose the small columns (a METRA cheetah policy
// of 1600 epochs exported with a max action error of 46 % of the range folded, 6.9 % as a layer
// of its own).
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
  // A copy of net behind a Linear(in, in) with weight diag(scale, 1, ..., 1) and bias
  // (shift, 0, ..., 0): net(normalised) on raw inputs; the inputs past the observation (skill,
  // goal) pass through unchanged. Throws std::logic_error when net takes fewer inputs than the
  // observation. Without a normaliser, a plain copy.
  nn::Sequential prepend_to(const nn::Sequential& net) const;
};

// mean and std over every observation of `rollouts` episodes of `steps` uniform random actions
// from the robot's reset distribution (episode k resets with a seed drawn from `seed`). A
// dimension that never varies (std below 1e-6) keeps scale 1.
ObsNormalizer measure_random_rollouts(envs::Robot robot, int rollouts, int steps, uint64_t seed);

}  // namespace dodont::dodont
