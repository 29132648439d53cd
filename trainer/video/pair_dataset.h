// Frame-pair datasets of DoDont's instruction network: labelled videos, adjacent frame pairs
// (s, s'), a held-out split by whole videos, and the stacked network input with random shift.
#pragma once

#include <cstdint>
#include <vector>

#include "video/video_io.h"

namespace dodont::video {

// Pair (frame, frame + 1) of one video.
struct FramePair {
  uint32_t video;
  uint32_t frame;
};

class PairDataset {
 public:
  // label: 1 for a Do video, 0 for a Don't video. All videos must share one frame size.
  void add(Video v, float label);

  size_t videos() const { return videos_.size(); }
  const Video& video(size_t i) const { return videos_[i]; }
  float label(size_t i) const { return labels_[i]; }
  float label(const FramePair& p) const { return labels_[p.video]; }
  int height() const { return videos_.empty() ? 0 : videos_[0].height; }
  int width() const { return videos_.empty() ? 0 : videos_[0].width; }

  // Every adjacent pair of the given videos (frames() - 1 per video), in order.
  std::vector<FramePair> pairs(const std::vector<size_t>& video_ids) const;

 private:
  std::vector<Video> videos_;
  std::vector<float> labels_;
};

// Which videos train and which are held out for validation.
struct VideoSplit {
  std::vector<size_t> train, validation;
};

// Holds out round(val_fraction x n) whole videos of each class (at least 1 when the class has 2 or
// more videos, never all of them), chosen by a seeded shuffle, so validation measures frames of
// videos the network never saw. val_fraction = 0 holds out nothing.
VideoSplit split_by_video(const PairDataset& data, double val_fraction, uint64_t seed);

// Writes one network input: the pair's two frames stacked on channels, H x W x 6 floats (s's RGB
// then s''s RGB per pixel, the instruction graph's input), scaled to [0, 1]. Random shift (DrQ,
// as DoDont uses): the image is shifted by (dy, dx) pixels with edge pixels repeated, the same
// shift for both frames, so the motion between them is kept. dy = dx = 0 is the plain input.
void stack_pair(const uint8_t* s, const uint8_t* s_next, int height, int width, int dy, int dx,
                float* out);

}  // namespace dodont::video
