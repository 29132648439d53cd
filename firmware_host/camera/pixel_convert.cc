// FrameConverter: centre crop, BT.601 YUYV -> RGB, exact integer area averaging (pixel_convert.h).
#include "camera/pixel_convert.h"

#include <algorithm>
#include <cstring>
#include <utility>

namespace dodont::camera {
namespace {

// BT.601 limited range in Q16 (derivation in pixel_convert.h).
constexpr int32_t kCy = 76309, kCrv = 104597, kCgu = 25675, kCgv = 53279, kCbu = 132201;

struct YuvTables {
  int32_t y[256], rv[256], gu[256], gv[256], bu[256];
};

constexpr YuvTables make_yuv_tables() {
  YuvTables t{};
  for (int i = 0; i < 256; ++i) {
    t.y[i] = kCy * (i - 16) + (1 << 15);  // + one half: the floor of >> 16 then rounds half up
    t.rv[i] = kCrv * (i - 128);
    t.gu[i] = -kCgu * (i - 128);
    t.gv[i] = -kCgv * (i - 128);
    t.bu[i] = kCbu * (i - 128);
  }
  return t;
}

constexpr YuvTables kYuv = make_yuv_tables();

// |v| < 2^26 for every table sum, so int32 holds it; >> on a negative value floors (C++20).
inline uint32_t to_byte(int32_t v) {
  v >>= 16;
  return static_cast<uint32_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
}

// Pixel x of a YUYV row: its own Y, the U and V of its pair.
inline void yuyv_pixel(const uint8_t* row, int x, uint32_t* r, uint32_t* g, uint32_t* b) {
  const uint8_t* pair = row + 4 * (x >> 1);
  const int32_t y = kYuv.y[pair[(x & 1) * 2]];
  const uint8_t u = pair[1], v = pair[3];
  *r = to_byte(y + kYuv.rv[v]);
  *g = to_byte(y + kYuv.gu[u] + kYuv.gv[v]);
  *b = to_byte(y + kYuv.bu[u]);
}

std::string describe(const FrameFormat& f) {
  return std::to_string(f.width) + "x" + std::to_string(f.height) + " " +
         pixel_format_name(f.pixel);
}

}  // namespace

// Crop pixel i covers [i*out, (i+1)*out) and output pixel j covers [j*crop, (j+1)*crop), both in
// units of 1/out of a crop pixel; out <= crop, so a crop pixel meets at most two output pixels.
std::vector<FrameConverter::Span> FrameConverter::make_spans(int crop, int out) {
  std::vector<Span> spans(static_cast<size_t>(crop));
  for (int i = 0; i < crop; ++i) {
    const int64_t begin = static_cast<int64_t>(i) * out, end = begin + out;
    const int64_t j = begin / crop, boundary = (j + 1) * crop;
    spans[static_cast<size_t>(i)] = {static_cast<int32_t>(j),
                                     static_cast<uint32_t>(std::min(end, boundary) - begin),
                                     end >= boundary};
  }
  return spans;
}

bool FrameConverter::configure(const FrameFormat& in, int out_width, int out_height,
                               std::string* error) {
  configured_ = false;
  const std::string what = "frame converter " + describe(in) + " -> " + std::to_string(out_width) +
                           "x" + std::to_string(out_height) + " RGB24";
  if (in.pixel != PixelFormat::kRgb24 && in.pixel != PixelFormat::kYuyv) {
    *error =
        "frame converter: unknown input pixel format " + std::to_string(static_cast<int>(in.pixel));
    return false;
  }
  const auto side_ok = [](int v) { return v >= 1 && v <= kMaxSide; };
  if (!side_ok(in.width) || !side_ok(in.height) || !side_ok(out_width) || !side_ok(out_height)) {
    *error = what + ": every side must be 1.." + std::to_string(kMaxSide);
    return false;
  }
  if (in.pixel == PixelFormat::kYuyv && in.width % 2 != 0) {
    *error = what + ": a YUYV width must be even (pixels come in pairs)";
    return false;
  }
  // Step 1, in integers: round(a / b) = (2a + b) / (2b) for positive a, b.
  const int64_t W = in.width, H = in.height, w = out_width, h = out_height;
  int64_t cw = W, ch = H;
  if (W * h > H * w) {
    cw = (2 * H * w + h) / (2 * h);
  } else {
    ch = (2 * W * h + w) / (2 * w);
  }
  if (cw < w || ch < h) {
    *error = what + ": the centre crop " + std::to_string(cw) + "x" + std::to_string(ch) +
             " is smaller than the output (no upscaling)";
    return false;
  }
  in_ = in;
  out_w_ = out_width;
  out_h_ = out_height;
  crop_w_ = static_cast<int>(cw);
  crop_h_ = static_cast<int>(ch);
  x0_ = static_cast<int>((W - cw) / 2);
  y0_ = static_cast<int>((H - ch) / 2);
  identity_ = in.width == out_width && in.height == out_height;
  cols_ = make_spans(crop_w_, out_w_);
  rows_ = make_spans(crop_h_, out_h_);
  // One spare column: the last crop column's (zero) share of "out + 1" needs no branch.
  hsum_.assign(3 * (static_cast<size_t>(out_w_) + 1), 0);
  acc_.assign(3 * static_cast<size_t>(out_w_), 0);
  acc_next_.assign(3 * static_cast<size_t>(out_w_), 0);
  configured_ = true;
  return true;
}

// Step 2 and the horizontal half of step 3 for one input row: hsum_[3j + c] = the weighted sum
// of channel c over the crop columns in output column j.
void FrameConverter::sum_row(const uint8_t* row) {
  std::fill(hsum_.begin(), hsum_.end(), 0u);
  const uint32_t unit = static_cast<uint32_t>(out_w_);
  uint32_t r = 0, g = 0, b = 0;
  for (int i = 0; i < crop_w_; ++i) {
    const int x = x0_ + i;
    if (in_.pixel == PixelFormat::kYuyv) {
      yuyv_pixel(row, x, &r, &g, &b);
    } else {
      const uint8_t* p = row + 3 * static_cast<size_t>(x);
      r = p[0], g = p[1], b = p[2];
    }
    const Span& s = cols_[static_cast<size_t>(i)];
    const uint32_t w0 = s.w0, w1 = unit - s.w0;
    uint32_t* acc = &hsum_[3 * static_cast<size_t>(s.out)];
    acc[0] += w0 * r, acc[1] += w0 * g, acc[2] += w0 * b;
    acc[3] += w1 * r, acc[4] += w1 * g, acc[5] += w1 * b;
  }
}

bool FrameConverter::convert(const Frame& in, uint8_t* rgb_out) {
  if (!configured_ || in.data == nullptr || !(in.format == in_)) return false;
  const size_t in_stride = in_.pixel == PixelFormat::kRgb24 ? 3 * static_cast<size_t>(in_.width)
                                                            : 2 * static_cast<size_t>(in_.width);
  const size_t out_stride = 3 * static_cast<size_t>(out_w_);
  if (identity_) {
    if (in_.pixel == PixelFormat::kRgb24) {
      std::memcpy(rgb_out, in.data, frame_bytes(in_));
      return true;
    }
    for (int y = 0; y < in_.height; ++y) {
      const uint8_t* row = in.data + static_cast<size_t>(y) * in_stride;
      uint8_t* out = rgb_out + static_cast<size_t>(y) * out_stride;
      for (int x = 0; x < in_.width; ++x) {
        uint32_t r, g, b;
        yuyv_pixel(row, x, &r, &g, &b);
        out[3 * x] = static_cast<uint8_t>(r);
        out[3 * x + 1] = static_cast<uint8_t>(g);
        out[3 * x + 2] = static_cast<uint8_t>(b);
      }
    }
    return true;
  }
  // Vertical half of step 3: each crop row adds w0 x its sums to output row k, the rest to k + 1;
  // output row k is complete after the last crop row that reaches it.
  const uint64_t unit = static_cast<uint64_t>(out_h_);
  const uint64_t area = static_cast<uint64_t>(crop_w_) * static_cast<uint64_t>(crop_h_);
  const size_t n = out_stride;
  std::fill(acc_.begin(), acc_.end(), 0u);
  std::fill(acc_next_.begin(), acc_next_.end(), 0u);
  for (int l = 0; l < crop_h_; ++l) {
    sum_row(in.data + static_cast<size_t>(y0_ + l) * in_stride);
    const Span& s = rows_[static_cast<size_t>(l)];
    const uint64_t w0 = s.w0, w1 = unit - s.w0;
    for (size_t e = 0; e < n; ++e) {
      acc_[e] += w0 * hsum_[e];
      acc_next_[e] += w1 * hsum_[e];
    }
    if (!s.ends) continue;
    uint8_t* out = rgb_out + static_cast<size_t>(s.out) * out_stride;
    for (size_t e = 0; e < n; ++e) out[e] = static_cast<uint8_t>((acc_[e] + area / 2) / area);
    std::swap(acc_, acc_next_);
    std::fill(acc_next_.begin(), acc_next_.end(), 0u);
  }
  return true;
}

}  // namespace dodont::camera
