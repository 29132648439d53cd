// FrameConverter against what the trainer does to its videos (to_target in
// trainer/video/video_io.cc: centre crop, cv::resize INTER_AREA): the robot's network must see
// the frames it was trained on. OpenCV rounds a float sum, so a mean within float error of a half
// may come out 1 apart; nothing may differ by more.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "camera/pixel_convert.h"

namespace dodont::camera {
namespace {

// The trainer's to_target on an RGB image (it converts BGR -> RGB after resizing, which commutes).
cv::Mat trainer_resize(const cv::Mat& rgb, int width, int height) {
  const double target = static_cast<double>(width) / height;
  int cw = rgb.cols, ch = rgb.rows;
  if (static_cast<double>(cw) / ch > target) {
    cw = std::max(1, static_cast<int>(ch * target + 0.5));
  } else {
    ch = std::max(1, static_cast<int>(cw / target + 0.5));
  }
  const cv::Mat crop = rgb(cv::Rect((rgb.cols - cw) / 2, (rgb.rows - ch) / 2, cw, ch));
  if (cw == width && ch == height) return crop.clone();
  cv::Mat out;
  cv::resize(crop, out, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  return out;
}

TEST(PixelConvertOpenCv, MatchesTheTrainersCropAndInterArea) {
  std::mt19937 rng(11);
  const int sizes[][4] = {{640, 480, 64, 64}, {1280, 720, 64, 64}, {320, 240, 64, 64},
                          {640, 360, 64, 64}, {128, 128, 64, 64},  {101, 37, 13, 7}};
  for (const auto& s : sizes) {
    // Smooth content with noise: random bytes alone never sit near a half often enough to matter.
    cv::Mat img(s[1], s[0], CV_8UC3);
    for (int y = 0; y < s[1]; ++y) {
      for (int x = 0; x < s[0]; ++x) {
        const int n = static_cast<int>(rng() % 9) - 4;
        img.at<cv::Vec3b>(y, x) = {cv::saturate_cast<uint8_t>(x * 255 / s[0] + n),
                                   cv::saturate_cast<uint8_t>(y * 255 / s[1] - n),
                                   static_cast<uint8_t>(rng())};
      }
    }
    const cv::Mat want = trainer_resize(img, s[2], s[3]);
    FrameConverter c;
    std::string error;
    ASSERT_TRUE(c.configure({s[0], s[1], PixelFormat::kRgb24}, s[2], s[3], &error)) << error;
    Frame f;
    f.data = img.data;
    f.format = {s[0], s[1], PixelFormat::kRgb24};
    std::vector<uint8_t> got(c.out_bytes());
    ASSERT_TRUE(c.convert(f, got.data()));
    ASSERT_EQ(want.total() * 3, got.size());
    int worst = 0;
    size_t differ = 0;
    for (size_t i = 0; i < got.size(); ++i) {
      const int d = std::abs(int{got[i]} - int{want.data[i]});
      worst = std::max(worst, d);
      differ += d != 0;
    }
    EXPECT_LE(worst, 1) << s[0] << "x" << s[1] << " -> " << s[2] << "x" << s[3];
    EXPECT_LE(differ, got.size() / 100) << s[0] << "x" << s[1] << ": " << differ << " bytes";
  }
}

}  // namespace
}  // namespace dodont::camera
