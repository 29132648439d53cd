// METRA's FIFO replay buffer of transitions.
#include "metra/replay_buffer.h"

#include <cstdio>
#include <cstdlib>

namespace dodont::metra {

void Minibatch::resize(int obs_dim, int action_dim, int skill_dim, int batch) {
  obs.resize(obs_dim, batch);
  next_obs.resize(obs_dim, batch);
  action.resize(action_dim, batch);
  skill.resize(skill_dim, batch);
  done.resize(1, batch);
  score.resize(1, batch);
}

ReplayBuffer::ReplayBuffer(int obs_dim, int action_dim, int skill_dim, int64_t capacity)
    : obs_dim_(obs_dim), action_dim_(action_dim), skill_dim_(skill_dim), capacity_(capacity) {
  if (capacity < 1) {
    std::fprintf(stderr, "metra::ReplayBuffer: capacity %lld < 1\n",
                 static_cast<long long>(capacity));
    std::abort();
  }
  obs.resize(obs_dim, capacity);
  next_obs.resize(obs_dim, capacity);
  action.resize(action_dim, capacity);
  skill.resize(skill_dim, capacity);
  done.resize(1, capacity);
  score.resize(1, capacity);
}

void ReplayBuffer::add(const float* o, const float* a, const float* next, const float* z, bool d,
                       float s) {
  const nn::Index i = next_;
  obs.col(i) = Eigen::Map<const nn::Vector>(o, obs_dim_);
  next_obs.col(i) = Eigen::Map<const nn::Vector>(next, obs_dim_);
  action.col(i) = Eigen::Map<const nn::Vector>(a, action_dim_);
  skill.col(i) = Eigen::Map<const nn::Vector>(z, skill_dim_);
  done(0, i) = d ? 1.0f : 0.0f;
  score(0, i) = s;
  next_ = (next_ + 1) % capacity_;
  if (size_ < capacity_) ++size_;
}

void ReplayBuffer::sample(nn::Rng& rng, Minibatch* batch) const {
  for (nn::Index b = 0; b < batch->obs.cols(); ++b) {
    const auto i = static_cast<nn::Index>(rng.below(static_cast<uint64_t>(size_)));
    batch->obs.col(b) = obs.col(i);
    batch->next_obs.col(b) = next_obs.col(i);
    batch->action.col(b) = action.col(i);
    batch->skill.col(b) = skill.col(i);
    batch->done(0, b) = done(0, i);
    batch->score(0, b) = score(0, i);
  }
}

void ReplayBuffer::set_fill(int64_t size, int64_t next) {
  size_ = size;
  next_ = next;
}

}  // namespace dodont::metra
