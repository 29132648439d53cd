// What the skills trainer needs from a frozen scorer p_hat(s, s'): one value per transition of an
// episode, computed once at collection time. A state scorer (graph `safety`) reads the (s, s')
// observation pairs; a pixel scorer (graph `instruction`, trainer/instruction) renders the
// simulator states it was shown through observe() and ignores the pairs. Header-only so that
// trainer/dodont need not link the renderer: the pixel scorer comes in through a ScorerFactory.
#pragma once

#include <mujoco/mujoco.h>

#include <functional>
#include <memory>
#include <string>

#include "envs/env.h"
#include "nn/tensor.h"

namespace dodont::dodont {

class TransitionScorer {
 public:
  virtual ~TransitionScorer() = default;
  // The simulator state right after reset (first = true), then after every env step, in order.
  virtual void observe(const mjData* d, bool first) {
    (void)d;
    (void)first;
  }
  // p_hat in [0, 1] of the episode's n transitions into out [1, n]; pairs [2 obs_dim, n] are
  // concat(s, s'). Forgets the observed states.
  virtual void score(const nn::ConstRef& pairs, nn::MutRef out) = 0;
  // The checkpoint graph it runs ("instruction" or "safety").
  virtual const std::string& graph() const = 0;
};

// Makes the scorer of a checkpoint for env, or returns nullptr when the checkpoint is not of the
// kind it knows (the trainer then tries the state scorer). Throws std::runtime_error (one line) for
// a checkpoint of its kind that cannot be used with env.
using ScorerFactory =
    std::function<std::unique_ptr<TransitionScorer>(const std::string& path, const envs::Env& env)>;

}  // namespace dodont::dodont
