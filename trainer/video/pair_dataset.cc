// Labelled videos to frame pairs, the video-level split and the shifted, stacked network input.
#include "video/pair_dataset.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

namespace dodont::video {

void PairDataset::add(Video v, float label) {
  if (!videos_.empty() && (v.height != height() || v.width != width())) {
    throw VideoError(v.path + ": frames are " + std::to_string(v.width) + "x" +
                     std::to_string(v.height) + ", the dataset's are " + std::to_string(width()) +
                     "x" + std::to_string(height()));
  }
  if (v.frames() < 2) throw VideoError(v.path + ": fewer than 2 frames, no frame pair");
  videos_.push_back(std::move(v));
  labels_.push_back(label);
}

std::vector<FramePair> PairDataset::pairs(const std::vector<size_t>& video_ids) const {
  std::vector<FramePair> out;
  for (const size_t id : video_ids) {
    const size_t n = videos_.at(id).frames();
    for (size_t f = 0; f + 1 < n; ++f) {
      out.push_back({static_cast<uint32_t>(id), static_cast<uint32_t>(f)});
    }
  }
  return out;
}

VideoSplit split_by_video(const PairDataset& data, double val_fraction, uint64_t seed) {
  VideoSplit split;
  // mt19937_64 is specified by the standard: the same seed picks the same videos everywhere
  // (the shuffle below is ours, not std::shuffle, whose algorithm is unspecified).
  std::mt19937_64 rng(seed);
  for (const float label : {1.0f, 0.0f}) {
    std::vector<size_t> ids;
    for (size_t i = 0; i < data.videos(); ++i) {
      if (data.label(i) == label) ids.push_back(i);
    }
    for (size_t i = ids.size(); i > 1; --i) std::swap(ids[i - 1], ids[rng() % i]);
    size_t held = static_cast<size_t>(std::lround(val_fraction * static_cast<double>(ids.size())));
    if (val_fraction > 0 && ids.size() >= 2) held = std::clamp<size_t>(held, 1, ids.size() - 1);
    if (ids.size() < 2) held = 0;
    split.validation.insert(split.validation.end(), ids.begin(), ids.begin() + held);
    split.train.insert(split.train.end(), ids.begin() + held, ids.end());
  }
  std::sort(split.train.begin(), split.train.end());
  std::sort(split.validation.begin(), split.validation.end());
  return split;
}

void stack_pair(const uint8_t* s, const uint8_t* s_next, int height, int width, int dy, int dx,
                float* out) {
  constexpr float kScale = 1.0f / 255.0f;
  for (int y = 0; y < height; ++y) {
    const int sy = std::clamp(y - dy, 0, height - 1);
    for (int x = 0; x < width; ++x) {
      const int sx = std::clamp(x - dx, 0, width - 1);
      const size_t src = (static_cast<size_t>(sy) * width + sx) * 3;
      float* o = out + (static_cast<size_t>(y) * width + x) * 6;
      o[0] = s[src] * kScale;
      o[1] = s[src + 1] * kScale;
      o[2] = s[src + 2] * kScale;
      o[3] = s_next[src] * kScale;
      o[4] = s_next[src + 1] * kScale;
      o[5] = s_next[src + 2] * kScale;
    }
  }
}

}  // namespace dodont::video
