// FrameConverter (firmware_host/camera/pixel_convert.h): BT.601 YUYV -> RGB, area averaging and
// centre crop against values computed by hand, an exact reference on random sizes, identity,
// refusals, and no allocation in convert().
#include "camera/pixel_convert.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#if defined(DODONT_COUNT_ALLOCATIONS)
#include "support/allocation_counter.h"
#endif

namespace dodont::camera {
namespace {

struct Rgb {
  int r, g, b;
  bool operator==(const Rgb&) const = default;
};

std::ostream& operator<<(std::ostream& os, const Rgb& c) {
  return os << "(" << c.r << ", " << c.g << ", " << c.b << ")";
}

Frame frame_of(const std::vector<uint8_t>& bytes, int width, int height, PixelFormat pixel) {
  Frame f;
  f.data = bytes.data();
  f.format = {width, height, pixel};
  return f;
}

// Converts and returns the output as pixels; fails the test on a refusal.
std::vector<Rgb> convert(const std::vector<uint8_t>& in, FrameFormat format, int out_w, int out_h) {
  FrameConverter c;
  std::string error;
  EXPECT_TRUE(c.configure(format, out_w, out_h, &error)) << error;
  std::vector<uint8_t> out(c.out_bytes(), 0xEE);
  Frame f = frame_of(in, format.width, format.height, format.pixel);
  EXPECT_TRUE(c.convert(f, out.data()));
  std::vector<Rgb> px;
  for (size_t i = 0; i + 2 < out.size(); i += 3) px.push_back({out[i], out[i + 1], out[i + 2]});
  return px;
}

// One YUYV pair (two pixels) converted at its own size.
std::vector<Rgb> yuyv_pair(uint8_t y0, uint8_t u, uint8_t y1, uint8_t v) {
  return convert({y0, u, y1, v}, {2, 1, PixelFormat::kYuyv}, 2, 1);
}

// ---- YUYV -> RGB, BT.601 limited range ----

TEST(PixelConvert, YuyvBlackAndWhite) {
  // Y 16 is black and Y 235 white whatever the rounding: 255/219 * 219 = 255 exactly.
  EXPECT_EQ(yuyv_pair(16, 128, 16, 128), (std::vector<Rgb>{{0, 0, 0}, {0, 0, 0}}));
  EXPECT_EQ(yuyv_pair(235, 128, 235, 128), (std::vector<Rgb>{{255, 255, 255}, {255, 255, 255}}));
  // Grey: 255/219 * (126 - 16) = 128.08 -> 128. Codes outside 16..235 clamp.
  EXPECT_EQ(yuyv_pair(126, 128, 0, 128), (std::vector<Rgb>{{128, 128, 128}, {0, 0, 0}}));
  EXPECT_EQ(yuyv_pair(255, 128, 240, 128), (std::vector<Rgb>{{255, 255, 255}, {255, 255, 255}}));
}

TEST(PixelConvert, YuyvSaturatedColoursShareTheirPairsChroma) {
  // Full red (255, 0, 0) encodes as Y 81, U 90, V 240 (Y = 16 + 219 * 0.299 = 81.5 truncated by
  // the encoder, U = 128 - 224 * 0.1687 = 90.2, V = 240). Back, in Q16:
  //   R = (76309 * 65 + 104597 * 112 + 32768) >> 16 = 16707717 >> 16 = 254
  //   G = (76309 * 65 + 25675 * 38 - 53279 * 112 + 32768) >> 16 = 1255 >> 16 = 0
  //   B = (76309 * 65 - 132201 * 38 + 32768) >> 16 = -30785 >> 16 = -1 -> clamped to 0
  // The second pixel (Y 16) keeps the pair's U, V: R = (104597 * 112 + 32768) >> 16 = 179.
  EXPECT_EQ(yuyv_pair(81, 90, 16, 240), (std::vector<Rgb>{{254, 0, 0}, {179, 0, 0}}));
  // Full green (145, 54, 34) and full blue (41, 240, 110), worked the same way.
  EXPECT_EQ(yuyv_pair(145, 54, 145, 34), (std::vector<Rgb>{{0, 255, 1}, {0, 255, 1}}));
  EXPECT_EQ(yuyv_pair(41, 240, 41, 110), (std::vector<Rgb>{{0, 0, 255}, {0, 0, 255}}));
}

// ---- area averaging ----

TEST(PixelConvert, AreaAveragingWithANonIntegerRatio) {
  // 5x3 -> 2x1: the aspect ratios differ, but round(5 * 1 / 2) = round(2.5) = 3 rows (halves up),
  // so nothing is cut. Output column 0 covers input x in [0, 2.5), column 1 [2.5, 5): in half
  // pixels the weights are 2, 2, 1 and 1, 2, 2, every row weighs 1, and each sum divides by 15.
  const uint8_t R[3][5] = {{10, 20, 30, 40, 50}, {0, 0, 0, 0, 0}, {1, 2, 3, 4, 5}};
  const uint8_t G[3][5] = {{255, 255, 255, 255, 255}, {255, 0, 255, 0, 255}, {0, 0, 0, 0, 0}};
  const uint8_t B[3][5] = {{0, 0, 100, 0, 0}, {0, 0, 100, 0, 0}, {0, 0, 101, 0, 0}};
  std::vector<uint8_t> in;
  for (int y = 0; y < 3; ++y) {
    for (int x = 0; x < 5; ++x) in.insert(in.end(), {R[y][x], G[y][x], B[y][x]});
  }
  // R: (20 + 40 + 30 + 0 + 2 + 4 + 3) / 15 = 99 / 15 = 6.6 -> 7; (30 + 80 + 100 + 21) / 15 = 15.4
  // G: (1275 + 765 + 0) / 15 = 136 both;  B: (100 + 100 + 101) / 15 = 20.07 -> 20 both.
  EXPECT_EQ(convert(in, {5, 3, PixelFormat::kRgb24}, 2, 1),
            (std::vector<Rgb>{{7, 136, 20}, {15, 136, 20}}));
}

TEST(PixelConvert, AreaAveragingRoundsHalfUp) {
  // 2x2 -> 1x1: sums 2, 1 and 3 over 4 pixels are 0.5 -> 1, 0.25 -> 0, 0.75 -> 1.
  const std::vector<uint8_t> in = {0, 0, 0, 1, 0, 1, 1, 1, 1, 0, 0, 1};
  EXPECT_EQ(convert(in, {2, 2, PixelFormat::kRgb24}, 1, 1), (std::vector<Rgb>{{1, 0, 1}}));
}

// ---- centre crop ----

TEST(PixelConvert, CentreCropsAWideInput) {
  // 8x4 -> 2x2: round(4 * 2 / 2) = 4 columns from x = (8 - 4) / 2 = 2; the 255 columns are cut,
  // then 2x2 blocks: (0 + 10 + 40 + 50) / 4 = 25, (20 + 30 + 60 + 70) / 4 = 45,
  // (1 + 2 + 5 + 6) / 4 = 3.5 -> 4, (3 + 4 + 7 + 9) / 4 = 5.75 -> 6.
  const uint8_t v[4][8] = {{255, 255, 0, 10, 20, 30, 255, 255},
                           {255, 255, 40, 50, 60, 70, 255, 255},
                           {255, 255, 1, 2, 3, 4, 255, 255},
                           {255, 255, 5, 6, 7, 9, 255, 255}};
  std::vector<uint8_t> in;
  for (const auto& row : v) {
    for (uint8_t p : row) in.insert(in.end(), {p, p, p});
  }
  FrameConverter c;
  std::string error;
  ASSERT_TRUE(c.configure({8, 4, PixelFormat::kRgb24}, 2, 2, &error)) << error;
  EXPECT_EQ(c.crop_x(), 2);
  EXPECT_EQ(c.crop_width(), 4);
  EXPECT_EQ(c.crop_height(), 4);
  EXPECT_EQ(convert(in, {8, 4, PixelFormat::kRgb24}, 2, 2),
            (std::vector<Rgb>{{25, 25, 25}, {45, 45, 45}, {4, 4, 4}, {6, 6, 6}}));
}

TEST(PixelConvert, CentreCropsATallInputWithTheOddRowAtTheBottom) {
  // 3x7 -> 1x2: round(3 * 2 / 1) = 6 rows from y = floor((7 - 6) / 2) = 0, so the last row (255)
  // goes. Blocks of 3x3: 3 / 9 = 0.33 -> 0 and (8 * 9 + 8) / 9 = 8.9 -> 9 (from y = 1 the first
  // would be 30 / 9 -> 3).
  const uint8_t v[7][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 3},      {9, 9, 9},
                           {9, 9, 9}, {9, 9, 8}, {255, 255, 255}};
  std::vector<uint8_t> in;
  for (const auto& row : v) {
    for (uint8_t p : row) in.insert(in.end(), {p, p, p});
  }
  EXPECT_EQ(convert(in, {3, 7, PixelFormat::kRgb24}, 1, 2),
            (std::vector<Rgb>{{0, 0, 0}, {9, 9, 9}}));
}

// ---- exact reference on random sizes ----

// Straight from the header: the trainer's crop (to_target in trainer/video/video_io.cc, in
// doubles), then every output pixel as sum(overlap_x * overlap_y * value) / (Wc * Hc), overlaps in
// 1/w and 1/h of a pixel, rounded half up.
std::vector<uint8_t> reference(const std::vector<uint8_t>& rgb, int W, int H, int w, int h) {
  const double target = static_cast<double>(w) / h;
  int cw = W, ch = H;
  if (static_cast<double>(cw) / ch > target) {
    cw = std::max(1, static_cast<int>(ch * target + 0.5));
  } else {
    ch = std::max(1, static_cast<int>(cw / target + 0.5));
  }
  const int x0 = (W - cw) / 2, y0 = (H - ch) / 2;
  const auto overlap = [](int64_t a0, int64_t a1, int64_t b0, int64_t b1) {
    return std::max<int64_t>(0, std::min(a1, b1) - std::max(a0, b0));
  };
  std::vector<uint8_t> out(static_cast<size_t>(w) * h * 3);
  for (int k = 0; k < h; ++k) {
    for (int j = 0; j < w; ++j) {
      for (int c = 0; c < 3; ++c) {
        uint64_t sum = 0;
        for (int l = 0; l < ch; ++l) {
          const int64_t oy =
              overlap(int64_t{l} * h, int64_t{l + 1} * h, int64_t{k} * ch, int64_t{k + 1} * ch);
          if (oy == 0) continue;
          for (int i = 0; i < cw; ++i) {
            const int64_t ox =
                overlap(int64_t{i} * w, int64_t{i + 1} * w, int64_t{j} * cw, int64_t{j + 1} * cw);
            const size_t at = (static_cast<size_t>(y0 + l) * W + (x0 + i)) * 3 + c;
            sum += static_cast<uint64_t>(ox * oy) * rgb[at];
          }
        }
        const uint64_t area = static_cast<uint64_t>(cw) * ch;
        out[(static_cast<size_t>(k) * w + j) * 3 + c] =
            static_cast<uint8_t>((sum + area / 2) / area);
      }
    }
  }
  return out;
}

TEST(PixelConvert, MatchesTheExactReferenceOnRandomSizes) {
  std::mt19937 rng(20);
  const int sizes[][4] = {{640, 480, 64, 64}, {37, 23, 5, 3}, {23, 37, 5, 3}, {100, 100, 7, 7},
                          {64, 48, 64, 36},   {17, 5, 3, 1},  {9, 9, 9, 4},   {31, 29, 31, 29}};
  for (const auto& s : sizes) {
    std::vector<uint8_t> in(static_cast<size_t>(s[0]) * s[1] * 3);
    for (uint8_t& b : in) b = static_cast<uint8_t>(rng());
    FrameConverter c;
    std::string error;
    ASSERT_TRUE(c.configure({s[0], s[1], PixelFormat::kRgb24}, s[2], s[3], &error)) << error;
    std::vector<uint8_t> out(c.out_bytes());
    ASSERT_TRUE(c.convert(frame_of(in, s[0], s[1], PixelFormat::kRgb24), out.data()));
    EXPECT_EQ(out, reference(in, s[0], s[1], s[2], s[3]))
        << s[0] << "x" << s[1] << " -> " << s[2] << "x" << s[3];
    // Converting twice gives the same bytes (the accumulators are reset per frame).
    std::vector<uint8_t> again(c.out_bytes());
    ASSERT_TRUE(c.convert(frame_of(in, s[0], s[1], PixelFormat::kRgb24), again.data()));
    EXPECT_EQ(again, out);
  }
}

TEST(PixelConvert, YuyvIsConvertedPerPixelBeforeAveraging) {
  // YUYV -> 64x64 equals YUYV -> RGB at full size, then RGB -> 64x64.
  std::mt19937 rng(7);
  std::vector<uint8_t> yuyv(160 * 90 * 2);
  for (uint8_t& b : yuyv) b = static_cast<uint8_t>(rng());
  const FrameFormat f{160, 90, PixelFormat::kYuyv};
  FrameConverter full, small, rgb_small;
  std::string error;
  ASSERT_TRUE(full.configure(f, 160, 90, &error)) << error;
  ASSERT_TRUE(small.configure(f, 64, 64, &error)) << error;
  ASSERT_TRUE(rgb_small.configure({160, 90, PixelFormat::kRgb24}, 64, 64, &error)) << error;
  std::vector<uint8_t> rgb(full.out_bytes()), direct(small.out_bytes()), two_step(direct.size());
  ASSERT_TRUE(full.convert(frame_of(yuyv, 160, 90, PixelFormat::kYuyv), rgb.data()));
  ASSERT_TRUE(small.convert(frame_of(yuyv, 160, 90, PixelFormat::kYuyv), direct.data()));
  ASSERT_TRUE(rgb_small.convert(frame_of(rgb, 160, 90, PixelFormat::kRgb24), two_step.data()));
  EXPECT_EQ(direct, two_step);
}

// ---- identity ----

TEST(PixelConvert, EqualSizesAreTheIdentity) {
  std::mt19937 rng(3);
  std::vector<uint8_t> in(64 * 64 * 3);
  for (uint8_t& b : in) b = static_cast<uint8_t>(rng());
  FrameConverter c;
  std::string error;
  ASSERT_TRUE(c.configure({64, 64, PixelFormat::kRgb24}, 64, 64, &error)) << error;
  EXPECT_EQ(c.crop_width(), 64);
  EXPECT_EQ(c.crop_height(), 64);
  std::vector<uint8_t> out(c.out_bytes());
  ASSERT_TRUE(c.convert(frame_of(in, 64, 64, PixelFormat::kRgb24), out.data()));
  EXPECT_EQ(out, in);
}

// ---- refusals ----

void expect_refused(FrameFormat in, int w, int h, const std::string& part) {
  FrameConverter c;
  std::string error;
  EXPECT_FALSE(c.configure(in, w, h, &error));
  EXPECT_NE(error.find(part), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
}

TEST(PixelConvert, RefusesUpscalingAndBadSizes) {
  expect_refused({32, 32, PixelFormat::kRgb24}, 64, 64,
                 "frame converter 32x32 RGB24 -> 64x64 RGB24: the centre crop 32x32 is smaller "
                 "than the output (no upscaling)");
  // The crop decides: 640x48 is wide enough, but its 48x48 centre is not 64x64.
  expect_refused({640, 48, PixelFormat::kRgb24}, 64, 64, "the centre crop 48x48");
  expect_refused({0, 480, PixelFormat::kYuyv}, 64, 64, "0x480 YUYV -> 64x64 RGB24: every side");
  expect_refused({640, 480, PixelFormat::kYuyv}, 0, 64, "every side must be 1..8192");
  expect_refused({9000, 480, PixelFormat::kRgb24}, 64, 64, "every side must be 1..8192");
  expect_refused({641, 480, PixelFormat::kYuyv}, 64, 64,
                 "641x480 YUYV -> 64x64 RGB24: a YUYV width must be even");
  expect_refused({640, 480, static_cast<PixelFormat>(7)}, 64, 64, "unknown input pixel format 7");
}

TEST(PixelConvert, ConvertRefusesAnotherFormat) {
  FrameConverter c;
  std::vector<uint8_t> in(640 * 480 * 2), out(64 * 64 * 3, 0xEE);
  EXPECT_FALSE(c.convert(frame_of(in, 640, 480, PixelFormat::kYuyv), out.data()));  // unconfigured
  std::string error;
  ASSERT_TRUE(c.configure({640, 480, PixelFormat::kYuyv}, 64, 64, &error)) << error;
  EXPECT_FALSE(c.convert(frame_of(in, 640, 480, PixelFormat::kRgb24), out.data()));
  EXPECT_FALSE(c.convert(frame_of(in, 320, 240, PixelFormat::kYuyv), out.data()));
  Frame empty = frame_of(in, 640, 480, PixelFormat::kYuyv);
  empty.data = nullptr;
  EXPECT_FALSE(c.convert(empty, out.data()));
  EXPECT_TRUE(std::all_of(out.begin(), out.end(), [](uint8_t b) { return b == 0xEE; }));
}

TEST(PixelConvert, ConvertAllocatesNothing) {
#if !defined(DODONT_COUNT_ALLOCATIONS)
  GTEST_SKIP() << "allocation counting is off in sanitizer builds";
#else
  std::vector<uint8_t> yuyv(640 * 480 * 2, 128), rgb(640 * 480 * 3, 7), out(64 * 64 * 3);
  FrameConverter a, b, same;
  std::string error;
  ASSERT_TRUE(a.configure({640, 480, PixelFormat::kYuyv}, 64, 64, &error)) << error;
  ASSERT_TRUE(b.configure({640, 480, PixelFormat::kRgb24}, 64, 64, &error)) << error;
  ASSERT_TRUE(same.configure({64, 64, PixelFormat::kYuyv}, 64, 64, &error)) << error;
  const long before = testing::heap_allocations();
  ASSERT_TRUE(a.convert(frame_of(yuyv, 640, 480, PixelFormat::kYuyv), out.data()));
  ASSERT_TRUE(b.convert(frame_of(rgb, 640, 480, PixelFormat::kRgb24), out.data()));
  ASSERT_TRUE(same.convert(frame_of(yuyv, 64, 64, PixelFormat::kYuyv), out.data()));
  EXPECT_EQ(testing::heap_allocations(), before);
#endif
}

}  // namespace
}  // namespace dodont::camera
