// Video reading (files written here with OpenCV), frame pairs, labels, split by video, random
// shift, and the one-line errors for corrupt, empty, missing and too-short videos.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "video/pair_dataset.h"
#include "video/video_io.h"

namespace dodont::video {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir() {
  const fs::path d = fs::temp_directory_path() / ("dodont_video_test_" + std::to_string(getpid()));
  fs::create_directories(d);
  return d;
}

// A 96x128 (h x w) video whose frame k is a solid colour (10 k, 100, 200) with a white square.
void write_opencv_video(const fs::path& p, int fourcc, int frames) {
  cv::VideoWriter vw(p.string(), cv::CAP_FFMPEG, fourcc, 25, cv::Size(128, 96));
  ASSERT_TRUE(vw.isOpened()) << p;
  for (int k = 0; k < frames; ++k) {
    cv::Mat f(96, 128, CV_8UC3, cv::Scalar(200, 100, 10 * k));  // BGR
    cv::rectangle(f, cv::Rect(60, 40, 10, 10), cv::Scalar(255, 255, 255), cv::FILLED);
    vw.write(f);
  }
}

TEST(Video, ReadsFfv1MjpgAndH264ResizedTo64) {
  const fs::path d = temp_dir();
  const std::pair<const char*, int> cases[] = {
      {"a.mkv", cv::VideoWriter::fourcc('F', 'F', 'V', '1')},
      {"a.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G')},
      {"a.mp4", cv::VideoWriter::fourcc('a', 'v', 'c', '1')}};
  for (const auto& [name, fourcc] : cases) {
    write_opencv_video(d / name, fourcc, 12);
    const Video v = read_video(d / name);
    EXPECT_EQ(v.frames(), 12u) << name;
    EXPECT_EQ(v.height, 64);
    EXPECT_EQ(v.width, 64);
    // Frame 5's corner pixel in RGB: (10 * 5, 100, 200), lossy codecs within a few levels.
    const uint8_t* px = v.frame(5);
    EXPECT_NEAR(px[0], 50, 8) << name;
    EXPECT_NEAR(px[1], 100, 8) << name;
    EXPECT_NEAR(px[2], 200, 8) << name;
    // The white square stays near the centre after the centre crop (96x96 of 128 wide).
    const uint8_t* centre = v.frame(0) + (32 * 64 + 32) * 3;
    EXPECT_GT(centre[0] + centre[1] + centre[2], 600) << name;
  }
  fs::remove_all(d);
}

TEST(Video, WriteThenReadIsLosslessForMkv) {
  const fs::path d = temp_dir();
  std::vector<uint8_t> rgb(5 * 64 * 64 * 3);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<uint8_t>((i * 7919) % 251);
  write_video(d / "x.mkv", rgb.data(), 5, 64, 64);
  const Video v = read_video(d / "x.mkv");
  ASSERT_EQ(v.frames(), 5u);
  EXPECT_EQ(v.rgb, rgb);
  EXPECT_FALSE(fs::exists(d / "x.tmp-writing.mkv"));
  EXPECT_THROW(write_video(d / "x.gif", rgb.data(), 5, 64, 64), VideoError);
  fs::remove_all(d);
}

// The message names the file: one clear line for the user.
void expect_error_naming(const fs::path& p, const std::string& fragment) {
  try {
    read_video(p);
    FAIL() << "no error for " << p;
  } catch (const VideoError& e) {
    EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
}

TEST(Video, CorruptEmptyMissingAndTooShortAreErrorsNamingTheFile) {
  const fs::path d = temp_dir();
  std::ofstream(d / "empty.mp4").close();
  expect_error_naming(d / "empty.mp4", "empty");
  {
    std::ofstream f(d / "garbage.mkv", std::ios::binary);
    for (int i = 0; i < 5000; ++i) f.put(static_cast<char>((i * 37) & 0xff));
  }
  expect_error_naming(d / "garbage.mkv", "garbage.mkv");
  expect_error_naming(d / "missing.avi", "no such");
  write_opencv_video(d / "one.mkv", cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 1);
  expect_error_naming(d / "one.mkv", "at least 2");
  // A truncated file: the first 300 bytes of a good video.
  write_opencv_video(d / "good.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 20);
  {
    std::ifstream in(d / "good.avi", std::ios::binary);
    std::vector<char> head(300);
    in.read(head.data(), 300);
    std::ofstream(d / "cut.avi", std::ios::binary).write(head.data(), 300);
  }
  expect_error_naming(d / "cut.avi", "cut.avi");
  fs::remove_all(d);
}

TEST(Video, DirectoriesExpandToSortedVideos) {
  const fs::path d = temp_dir();
  fs::create_directories(d / "v");
  std::ofstream(d / "v" / "b.MP4").put('x');
  std::ofstream(d / "v" / "a.mkv").put('x');
  std::ofstream(d / "v" / "notes.txt").put('x');
  const auto paths = expand_video_paths({(d / "v").string()});
  ASSERT_EQ(paths.size(), 2u);
  EXPECT_EQ(paths[0].filename(), "a.mkv");
  EXPECT_EQ(paths[1].filename(), "b.MP4");
  fs::create_directories(d / "none");
  EXPECT_THROW(expand_video_paths({(d / "none").string()}), VideoError);
  EXPECT_THROW(expand_video_paths({(d / "nope").string()}), VideoError);
  fs::remove_all(d);
}

Video synthetic(const std::string& name, size_t frames, uint8_t base) {
  Video v;
  v.path = name;
  v.height = v.width = 8;
  v.rgb.resize(frames * v.frame_bytes());
  for (size_t f = 0; f < frames; ++f) {
    for (size_t i = 0; i < v.frame_bytes(); ++i) {
      v.rgb[f * v.frame_bytes() + i] = static_cast<uint8_t>(base + f);
    }
  }
  return v;
}

TEST(PairDataset, AdjacentPairsLabelsAndSplitByVideo) {
  PairDataset data;
  for (int i = 0; i < 4; ++i) data.add(synthetic("do" + std::to_string(i), 5, 0), 1.0f);
  for (int i = 0; i < 8; ++i) data.add(synthetic("dont" + std::to_string(i), 3, 100), 0.0f);
  const auto pairs = data.pairs({0, 4});
  ASSERT_EQ(pairs.size(), 4u + 2u);
  EXPECT_EQ(pairs[3].video, 0u);
  EXPECT_EQ(pairs[3].frame, 3u);
  EXPECT_EQ(data.label(pairs[0]), 1.0f);
  EXPECT_EQ(data.label(pairs[5]), 0.0f);
  const VideoSplit s = split_by_video(data, 0.25, 7);
  EXPECT_EQ(s.validation.size(), 1u + 2u);  // a quarter of each class
  EXPECT_EQ(s.train.size() + s.validation.size(), 12u);
  for (const size_t v : s.validation) {
    EXPECT_EQ(std::count(s.train.begin(), s.train.end(), v), 0) << "a video in both sets";
  }
  // Both classes are held out and trained on.
  int held_do = 0;
  for (const size_t v : s.validation) held_do += data.label(v) == 1.0f;
  EXPECT_EQ(held_do, 1);
  EXPECT_EQ(split_by_video(data, 0.25, 7).validation, s.validation) << "not deterministic";
  EXPECT_TRUE(split_by_video(data, 0.0, 7).validation.empty());
  EXPECT_THROW(data.add(synthetic("short", 1, 0), 1.0f), VideoError);
}

TEST(PairDataset, StackPairShiftsBothFramesTogether) {
  // 4x4 frames whose pixel value encodes its column: s has 10 x, s' has 10 x + 1.
  std::vector<uint8_t> s(4 * 4 * 3), t(4 * 4 * 3);
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 4; ++x) {
      for (int c = 0; c < 3; ++c) {
        s[(y * 4 + x) * 3 + c] = static_cast<uint8_t>(10 * x);
        t[(y * 4 + x) * 3 + c] = static_cast<uint8_t>(10 * x + 1);
      }
    }
  }
  std::vector<float> out(4 * 4 * 6);
  stack_pair(s.data(), t.data(), 4, 4, 0, 0, out.data());
  EXPECT_FLOAT_EQ(out[(1 * 4 + 2) * 6 + 0], 20 / 255.0f);
  EXPECT_FLOAT_EQ(out[(1 * 4 + 2) * 6 + 3], 21 / 255.0f);
  // Shift right by 1: column x shows source column x - 1, the first column repeats the edge.
  stack_pair(s.data(), t.data(), 4, 4, 0, 1, out.data());
  EXPECT_FLOAT_EQ(out[(1 * 4 + 2) * 6 + 0], 10 / 255.0f);
  EXPECT_FLOAT_EQ(out[(1 * 4 + 2) * 6 + 5], 11 / 255.0f);
  EXPECT_FLOAT_EQ(out[(1 * 4 + 0) * 6 + 0], 0.0f);
  EXPECT_FLOAT_EQ(out[(1 * 4 + 1) * 6 + 0], 0.0f);
  // Shift left by 2: the last columns repeat the right edge.
  stack_pair(s.data(), t.data(), 4, 4, 0, -2, out.data());
  EXPECT_FLOAT_EQ(out[(0 * 4 + 0) * 6 + 0], 20 / 255.0f);
  EXPECT_FLOAT_EQ(out[(0 * 4 + 3) * 6 + 3], 31 / 255.0f);
}

}  // namespace
}  // namespace dodont::video
