// METRA's replay buffer: a FIFO ring of transitions (obs, action, next obs, skill, done, and the
// DoDont instruction score computed at collection), sampled uniformly with replacement
// (garagei/replay_buffer/path_buffer_ex.py; docs/facts/metra-dmc.md §1.5).
#pragma once

#include <cstdint>

#include "nn/rng.h"
#include "nn/tensor.h"

namespace dodont::metra {

// One minibatch, column-major [features, batch]; sized once, reused by every sample().
struct Minibatch {
  nn::Matrix obs, next_obs, action, skill;
  nn::Matrix done;   // [1, B]: 1 on the last step of a path (no bootstrap)
  nn::Matrix score;  // [1, B]: p_hat(s, s') stored at collection time (1 without a scorer)
  void resize(int obs_dim, int action_dim, int skill_dim, int batch);
};

class ReplayBuffer {
 public:
  // Reserves capacity transitions up front (virtual memory; pages are touched as they fill).
  ReplayBuffer(int obs_dim, int action_dim, int skill_dim, int64_t capacity);

  // Appends one transition; the oldest is overwritten when full.
  void add(const float* obs, const float* action, const float* next_obs, const float* skill,
           bool done, float score);
  // Fills every column of batch (already resized) with uniform draws, with replacement.
  void sample(nn::Rng& rng, Minibatch* batch) const;

  int64_t size() const { return size_; }
  int64_t capacity() const { return capacity_; }
  int64_t next() const { return next_; }  // ring write position
  int obs_dim() const { return obs_dim_; }
  int action_dim() const { return action_dim_; }
  int skill_dim() const { return skill_dim_; }

  // Storage, column i = transition i (for checkpoints).
  nn::Matrix obs, next_obs, action, skill, done, score;
  // Restores the ring after its columns were written back (resume).
  void set_fill(int64_t size, int64_t next);

 private:
  int obs_dim_, action_dim_, skill_dim_;
  int64_t capacity_, size_ = 0, next_ = 0;
};

}  // namespace dodont::metra
