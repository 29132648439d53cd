// FrameConverter: what a frame source delivers -> the RGB24 frame the instruction network sees.
//
// The arithmetic below defines the network's input on the robot, so it is specified exactly
// (tests/firmware_host/pixel_convert_test.cc checks it with hand-computed cases). Input W x H,
// output w x h:
//
// 1. Centre crop to the output's aspect ratio, the crop the trainer applies to its videos
//    (to_target in trainer/video/video_io.cc): an input wider than the output (W*h > H*w) keeps
//    Wc = round(H*w/h) columns (halves up) starting at x0 = floor((W - Wc) / 2), all rows; any
//    other input keeps Hc = round(W*h/w) rows starting at y0 = floor((H - Hc) / 2), all columns.
//    Equal aspect ratios cut nothing.
// 2. Pixel conversion, per input pixel and before any averaging. RGB24 is taken as it is. YUYV is
//    BT.601 limited range ("studio swing": Y 16..235, Cb/Cr 16..240, what V4L2 YUYV from webcams
//    is); pixel x takes its own Y and the U, V of its pair (x rounded down to even), without
//    chroma interpolation:
//      R = 255/219 (Y-16)                               + 255/224 * 1.402    (V-128)
//      G = 255/219 (Y-16) - 255/224 * 0.344136 (U-128)  - 255/224 * 0.714136 (V-128)
//      B = 255/219 (Y-16) + 255/224 * 1.772    (U-128)
//    (Kr = 0.299, Kb = 0.114), each coefficient in Q16 (round(c * 65536): 76309, 104597, 25675,
//    53279, 132201), the sum rounded half up and clamped to 0..255.
// 3. Area averaging Wc x Hc -> w x h (the crop is never smaller than the output: no upscaling).
//    Output pixel (j, k) is the mean of the crop's pixels under the rectangle
//    [j*Wc/w, (j+1)*Wc/w) x [k*Hc/h, (k+1)*Hc/h), each weighted by the area it shares with it.
//    The weights are integers (overlaps counted in 1/w by 1/h of a pixel), so the mean is exact:
//    sum(weight * value) / (Wc * Hc) per channel, rounded half up once. That is OpenCV's
//    INTER_AREA for shrinking, which the trainer uses, except that OpenCV rounds a float sum
//    (they differ by at most 1 where the mean is within float error of a half).
//    Equal sizes are the identity (RGB24: a byte copy).
//
// configure() refuses, in one line: a side below 1 or above kMaxSide, an odd YUYV width, and a
// crop smaller than the output. It allocates the weight tables and the rows of sums; convert()
// allocates nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "camera/frame_source.h"

namespace dodont::camera {

class FrameConverter {
 public:
  // No camera delivers more; the bound keeps every sum far inside its integer type.
  static constexpr int kMaxSide = 8192;

  // Prepares the conversion of frames of format `in` to out_width x out_height RGB24. False with
  // one line in *error.
  bool configure(const FrameFormat& in, int out_width, int out_height, std::string* error);

  // Writes out_bytes() bytes of RGB24 (rows top first, no padding) to rgb_out. Integers only, no
  // allocation. False, writing nothing, when not configured or in.format is not the configured
  // input format (or in.data is null).
  bool convert(const Frame& in, uint8_t* rgb_out);

  const FrameFormat& input_format() const { return in_; }
  int out_width() const { return out_w_; }
  int out_height() const { return out_h_; }
  size_t out_bytes() const { return static_cast<size_t>(out_w_) * static_cast<size_t>(out_h_) * 3; }
  // The crop of step 1, in input pixels.
  int crop_x() const { return x0_; }
  int crop_y() const { return y0_; }
  int crop_width() const { return crop_w_; }
  int crop_height() const { return crop_h_; }

 private:
  // One crop column (or row) of step 3: its length is out_w (out_h) units; w0 of them lie in
  // output column (row) `out`, the rest in out + 1. `ends`: no later crop row reaches `out`.
  struct Span {
    int32_t out = 0;
    uint32_t w0 = 0;
    bool ends = false;
  };

  static std::vector<Span> make_spans(int crop, int out);
  void sum_row(const uint8_t* row);

  bool configured_ = false;
  bool identity_ = false;
  FrameFormat in_;
  int out_w_ = 0, out_h_ = 0;
  int x0_ = 0, y0_ = 0, crop_w_ = 0, crop_h_ = 0;
  std::vector<Span> cols_, rows_;         // crop_w_ and crop_h_ entries
  std::vector<uint32_t> hsum_;            // one crop row's sums per output column, 3 x (out_w_ + 1)
  std::vector<uint64_t> acc_, acc_next_;  // output rows k and k + 1, 3 x out_w_ each
};

}  // namespace dodont::camera
