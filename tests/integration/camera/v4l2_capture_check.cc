// v4l2_capture_check: V4l2Camera and FrameConverter on a real V4L2 driver, vivid's webcam in the
// VM (prepare.sh loads it with one capture node and one webcam input). Prints what the driver
// offers, then checks: a size the driver does not have is refused in one line; 30 frames of
// 640x480 YUYV come with increasing sequence numbers and CLOCK_MONOTONIC stamps that advance at
// the driver's frame rate; a late read() returns the newest frame and skips the older ones; a busy
// device and a read after deactivate() are one-line errors; a second activate() streams again; the
// frames converted to 64x64 RGB show vivid's 75% colour bars (YUYV within the driver's rounding,
// RGB24 exactly, area-averaged columns included).
//   v4l2_capture_check DEVICE [OUT_DIR]     (OUT_DIR: the 64x64 frames as PPM)
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "camera/pixel_convert.h"
#include "camera/v4l2_camera.h"
#include "can_check.h"  // Checks: the VM programs' checklist output

namespace {

using dodont::camera::Frame;
using dodont::camera::FrameConverter;
using dodont::camera::FrameFormat;
using dodont::camera::PixelFormat;
using dodont::camera::ReadResult;
using dodont::camera::V4l2Camera;
using dodont::vmtest::Checks;
using dodont::vmtest::Fd;

Checks checks("v4l2_capture_check");

constexpr int kOut = 64;  // the instruction network's input side

int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// The four characters of a pixel format code, '?' for the big-endian flag and unprintable ones.
std::string fourcc(uint32_t c) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char ch = static_cast<char>((c >> (8 * i)) & 0xff);
    s += ch >= 0x20 && ch < 0x7f ? ch : '?';
  }
  return s;
}

// ---- what the driver offers (printed for the log) ----

void print_driver(int fd) {
  v4l2_capability cap{};
  if (ioctl(fd, VIDIOC_QUERYCAP, &cap) == 0) {
    std::printf("info driver %s, card '%s', bus %s, kernel %u.%u.%u\n", cap.driver, cap.card,
                cap.bus_info, cap.version >> 16, (cap.version >> 8) & 0xff, cap.version & 0xff);
  }
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (ioctl(fd, VIDIOC_G_FMT, &f) == 0) {
    std::printf("info default format %ux%u %s, colorspace %u, ycbcr_enc %u, quantization %u\n",
                f.fmt.pix.width, f.fmt.pix.height, fourcc(f.fmt.pix.pixelformat).c_str(),
                f.fmt.pix.colorspace, f.fmt.pix.ycbcr_enc, f.fmt.pix.quantization);
  }
  std::string formats;
  v4l2_fmtdesc d{};
  d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  for (d.index = 0; ioctl(fd, VIDIOC_ENUM_FMT, &d) == 0; ++d.index) {
    formats += ' ';
    formats += fourcc(d.pixelformat);
  }
  std::printf("info %u capture formats:%s\n", d.index, formats.c_str());
  std::string sizes;
  v4l2_frmsizeenum s{};
  s.pixel_format = V4L2_PIX_FMT_YUYV;
  for (s.index = 0; ioctl(fd, VIDIOC_ENUM_FRAMESIZES, &s) == 0; ++s.index) {
    if (s.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
      sizes += ' ';
      sizes += std::to_string(s.discrete.width) + "x" + std::to_string(s.discrete.height);
    }
  }
  std::printf("info YUYV frame sizes:%s\n", sizes.c_str());
}

// vivid's own controls have driver-private ids: found by name, menu items too.
bool set_menu_control(int fd, const char* name, const char* item) {
  v4l2_queryctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
  while (ioctl(fd, VIDIOC_QUERYCTRL, &q) == 0) {
    if (std::strcmp(reinterpret_cast<const char*>(q.name), name) == 0) {
      for (int i = q.minimum; i <= q.maximum; ++i) {
        v4l2_querymenu m{};
        m.id = q.id;
        m.index = static_cast<uint32_t>(i);
        if (ioctl(fd, VIDIOC_QUERYMENU, &m) != 0) continue;
        if (std::strcmp(reinterpret_cast<const char*>(m.name), item) != 0) continue;
        v4l2_control c{q.id, i};
        return ioctl(fd, VIDIOC_S_CTRL, &c) == 0;
      }
      return false;
    }
    q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
  }
  return false;
}

// ---- the expected picture ----

struct Rgb {
  int r, g, b;
};

// vivid's 75% colour bars (v4l2-tpg: tpg_colors, the ITU-R sequence), each width / 8 wide.
constexpr Rgb kBars[8] = {{191, 191, 191}, {191, 191, 0}, {0, 191, 191}, {0, 191, 0},
                          {191, 0, 191},   {191, 0, 0},   {0, 0, 191},   {0, 0, 0}};
const char* const kBarNames[8] = {"white",   "yellow", "cyan", "green",
                                  "magenta", "red",    "blue", "black"};

int bar_of(int x, int width) {
  return x * 8 / width;
}

// The converter's output row for exact bars: per output column the area-weighted mean of the
// crop's columns (every row is the same), rounded half up.
std::vector<Rgb> expected_row(const FrameConverter& c, int width) {
  std::vector<Rgb> row;
  const int64_t w = c.out_width(), cw = c.crop_width();
  for (int64_t j = 0; j < w; ++j) {
    int64_t sum[3] = {0, 0, 0};
    for (int64_t i = 0; i < cw; ++i) {
      const int64_t o =
          std::max<int64_t>(0, std::min((i + 1) * w, (j + 1) * cw) - std::max(i * w, j * cw));
      if (o == 0) continue;
      const Rgb& bar = kBars[bar_of(c.crop_x() + static_cast<int>(i), width)];
      sum[0] += o * bar.r, sum[1] += o * bar.g, sum[2] += o * bar.b;
    }
    row.push_back({static_cast<int>((sum[0] + cw / 2) / cw),
                   static_cast<int>((sum[1] + cw / 2) / cw),
                   static_cast<int>((sum[2] + cw / 2) / cw)});
  }
  return row;
}

// Largest channel difference between the converted frame and the expected bars, over all rows.
int worst_difference(const std::vector<uint8_t>& rgb, const std::vector<Rgb>& want) {
  int worst = 0;
  for (int y = 0; y < kOut; ++y) {
    for (int x = 0; x < kOut; ++x) {
      const uint8_t* p = &rgb[(static_cast<size_t>(y) * kOut + x) * 3];
      const Rgb& e = want[static_cast<size_t>(x)];
      worst = std::max({worst, std::abs(p[0] - e.r), std::abs(p[1] - e.g), std::abs(p[2] - e.b)});
    }
  }
  return worst;
}

// The first column inside each bar, as converted (for the log).
void print_bars(const char* what, const std::vector<uint8_t>& rgb, const FrameConverter& c,
                int width) {
  std::string s;
  int printed = -1;
  for (int x = 0; x < kOut; ++x) {
    const int first = c.crop_x() + x * c.crop_width() / kOut;
    const int last = c.crop_x() + ((x + 1) * c.crop_width() + kOut - 1) / kOut - 1;
    const int bar = bar_of(first, width);
    if (bar != bar_of(last, width) || bar == printed) continue;
    printed = bar;
    const uint8_t* p = &rgb[static_cast<size_t>(x) * 3];
    s += std::string(" ") + kBarNames[bar] + " " + std::to_string(p[0]) + "," +
         std::to_string(p[1]) + "," + std::to_string(p[2]);
  }
  std::printf("info %s bars after conversion:%s\n", what, s.c_str());
}

void write_ppm(const std::string& dir, const char* name, const std::vector<uint8_t>& rgb) {
  if (dir.empty()) return;
  const std::string path = dir + "/" + name;
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fprintf(f, "P6\n%d %d\n255\n", kOut, kOut);
    std::fwrite(rgb.data(), 1, rgb.size(), f);
    std::fclose(f);
  }
}

// ---- capture ----

// Waits up to timeout_ms for a frame: poll on the camera's fd, then the non-blocking read. vivid
// writes a buffer's timestamp just after handing it back (vivid-kthread-cap.c), so a reader woken
// at once could see the buffer's previous stamp: the read waits 2 ms after the wake-up.
ReadResult wait_frame(V4l2Camera& cam, Frame* f, int timeout_ms) {
  const int64_t end = now_ns() + int64_t{timeout_ms} * 1000000;
  for (;;) {
    const int64_t left = end - now_ns();
    if (left <= 0) return ReadResult::kNone;
    pollfd p{cam.fd(), POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left / 1000000) + 1) > 0) usleep(2000);
    const ReadResult r = cam.read(f);
    if (r != ReadResult::kNone) return r;
  }
}

struct Period {
  int64_t ns = 0;
  uint32_t num = 0, den = 0;
};

// Sets the fastest frame interval the driver offers for 640x480 YUYV (vivid's webcam starts at
// 5 fps) and returns the one in effect; vivid stamps frame n at start + n * period.
Period fastest_period(int fd) {
  v4l2_frmivalenum e{};
  e.pixel_format = V4L2_PIX_FMT_YUYV;
  e.width = 640;
  e.height = 480;
  v4l2_fract best{0, 0};
  std::string list;
  for (e.index = 0; ioctl(fd, VIDIOC_ENUM_FRAMEINTERVALS, &e) == 0; ++e.index) {
    if (e.type != V4L2_FRMIVAL_TYPE_DISCRETE) break;
    const v4l2_fract& d = e.discrete;
    list += ' ';
    list += std::to_string(d.numerator) + "/" + std::to_string(d.denominator);
    if (best.denominator == 0 ||
        uint64_t{d.numerator} * best.denominator < uint64_t{best.numerator} * d.denominator) {
      best = d;
    }
  }
  std::printf("info 640x480 YUYV frame intervals (s):%s\n", list.c_str());
  v4l2_streamparm p{};
  p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  p.parm.capture.timeperframe = best;
  if (ioctl(fd, VIDIOC_S_PARM, &p) != 0) std::printf("S_PARM: %s\n", std::strerror(errno));
  p = {};
  p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (ioctl(fd, VIDIOC_G_PARM, &p) != 0) std::printf("G_PARM: %s\n", std::strerror(errno));
  Period out;
  out.num = p.parm.capture.timeperframe.numerator;
  out.den = p.parm.capture.timeperframe.denominator;
  if (out.den != 0) out.ns = static_cast<int64_t>(out.num) * 1000000000 / out.den;
  checks.check("the fastest interval " + std::to_string(best.numerator) + "/" +
                   std::to_string(best.denominator) + " s is in effect",
               best.denominator != 0 && out.num == best.numerator && out.den == best.denominator);
  return out;
}

void check_refusal(const char* device) {
  V4l2Camera cam(device, {800, 600, PixelFormat::kYuyv});
  std::string error;
  const bool ok = cam.configure(&error);
  std::printf("info refusal: %s\n", error.c_str());
  checks.check(
      "800x600 YUYV (no such vivid webcam size) is refused in one line naming both",
      !ok && error.find('\n') == std::string::npos &&
          error.find(std::string("v4l2:") + device + ": VIDIOC_S_FMT: the driver gives ") == 0 &&
          error.find("for the requested 800x600 YUYV") != std::string::npos,
      error);
}

void capture_yuyv(const char* device, int control_fd, const std::string& out_dir) {
  const FrameFormat vga{640, 480, PixelFormat::kYuyv};
  V4l2Camera cam(device, vga);
  std::string error;
  if (!checks.check("V4l2Camera 640x480 YUYV configures", cam.configure(&error), error)) return;
  std::printf("info %s: driver %s, %u mmap buffers\n", cam.name(), cam.driver(),
              cam.buffer_count());
  const Period period = fastest_period(control_fd);
  if (period.ns <= 0) return;
  FrameConverter conv;
  if (!checks.check("FrameConverter 640x480 YUYV -> 64x64", conv.configure(vga, kOut, kOut, &error),
                    error)) {
    return;
  }
  checks.check("the centre crop is 480x480 from x = 80",
               conv.crop_x() == 80 && conv.crop_y() == 0 && conv.crop_width() == 480 &&
                   conv.crop_height() == 480);
  const std::vector<Rgb> want = expected_row(conv, vga.width);

  const int64_t before = now_ns();
  if (!checks.check("activate", cam.activate(&error), error)) return;

  // 30 frames as they come (the driver's rate).
  std::vector<uint8_t> rgb(conv.out_bytes());
  Frame f;
  uint64_t first_seq = 0, last_seq = 0;
  int64_t first_stamp = 0, last_stamp = 0, max_lead = INT64_MIN, max_lag = INT64_MIN;
  int64_t max_jitter = 0;
  int got = 0, seq_bad = 0, stamp_bad = 0, worst = 0;
  for (int n = 0; n < 30; ++n) {
    if (wait_frame(cam, &f, 2000) != ReadResult::kFrame) break;
    const int64_t now = now_ns();
    if (got == 0) {
      first_seq = f.sequence;
      first_stamp = f.stamp_ns;
      checks.check("the first stamp is after activate() and not ahead of now by a frame",
                   f.stamp_ns > before && f.stamp_ns - now <= period.ns,
                   std::to_string(f.stamp_ns - before) + " ns after activate");
    } else {
      seq_bad += f.sequence <= last_seq;
      stamp_bad += f.stamp_ns <= last_stamp;
      // vivid stamps the time it fills a buffer (plus 0.9 periods: the frame's end), so a step is
      // the sequence step times the period plus the kernel thread's wake-up jitter.
      const int64_t drift =
          (f.stamp_ns - last_stamp) - static_cast<int64_t>(f.sequence - last_seq) * period.ns;
      max_jitter = std::max(max_jitter, std::abs(drift));
    }
    max_lead = std::max(max_lead, f.stamp_ns - now);
    max_lag = std::max(max_lag, now - f.stamp_ns);
    last_seq = f.sequence;
    last_stamp = f.stamp_ns;
    if (!conv.convert(f, rgb.data())) break;
    worst = std::max(worst, worst_difference(rgb, want));
    if (got == 0) {
      print_bars("YUYV", rgb, conv, vga.width);
      write_ppm(out_dir, "yuyv_64x64.ppm", rgb);
    }
    ++got;
  }
  const int64_t mean_step =
      last_seq > first_seq ? (last_stamp - first_stamp) / static_cast<int64_t>(last_seq - first_seq)
                           : 0;
  std::printf(
      "info 30 frames: sequence %llu..%llu, stamp - now max %+lld us, now - stamp max %lld "
      "us, mean stamp step %lld ns per frame for a %lld ns period, steps off by at most %lld "
      "ns, skipped %llu\n",
      static_cast<unsigned long long>(first_seq), static_cast<unsigned long long>(last_seq),
      static_cast<long long>(max_lead / 1000), static_cast<long long>(max_lag / 1000),
      static_cast<long long>(mean_step), static_cast<long long>(period.ns),
      static_cast<long long>(max_jitter), static_cast<unsigned long long>(cam.skipped()));
  checks.check("30 frames captured", got == 30, cam.last_error());
  checks.check("the sequence starts near 0 and increases", first_seq < 30 && seq_bad == 0);
  checks.check("stamps increase", stamp_bad == 0);
  checks.check("stamps advance at the frame period (mean within 5 %, each step within one period)",
               std::abs(mean_step - period.ns) * 20 <= period.ns && max_jitter < period.ns,
               std::to_string(mean_step) + " ns mean, " + std::to_string(max_jitter) + " ns off");
  // vivid's stamp is the fill time plus 0.9 periods (the end of the frame it emulates).
  checks.check("stamps are CLOCK_MONOTONIC: at most one period ahead of now, under 1 s behind",
               max_lead <= period.ns && max_lag < 1000000000);
  // Tolerance: vivid encodes the bars from R'G'B' 191 / 0 with BT.601 limited-range integer
  // coefficients and truncates Y, Cb, Cr to whole codes (up to 1 code low each). One Y code is
  // 255/219 = 1.16 RGB codes, one Cb code 2.02 in B, one Cr code 1.60 in R (G: 0.39 + 0.81):
  // under 3.2 codes plus our rounding, so 4. Area-averaged columns stay within it too.
  checks.check("YUYV frames show the 75% colour bars (every pixel within 4 codes)", worst <= 4,
               "worst " + std::to_string(worst));
  checks.check("no buffer came back flagged or short", cam.skipped() == 0);

  // A late read() returns the newest frame: the older ones in the queue are skipped.
  int jumps = 0, late_reads = 0;
  for (int n = 0; n < 5; ++n) {
    usleep(150000);  // 3.75 periods at 25 fps: 3 buffers filled while the host holds one
    const int64_t t = now_ns();
    const ReadResult r = cam.read(&f);
    if (r != ReadResult::kFrame) continue;
    ++late_reads;
    jumps += f.sequence >= last_seq + 2;
    checks.check("late read " + std::to_string(n) + ": sequence +" +
                     std::to_string(f.sequence - last_seq) + ", " +
                     std::to_string((t - f.stamp_ns) / 1000) + " us old",
                 f.sequence > last_seq && t - f.stamp_ns < 4 * period.ns);
    last_seq = f.sequence;
  }
  checks.check("every late read had a frame and skipped to the newest (sequence +2 or more)",
               late_reads == 5 && jumps == 5);

  // Back-to-back reads never block and never repeat a frame.
  int none = 0, frames = 0, repeat = 0;
  int64_t slowest = 0;
  for (int n = 0; n < 300; ++n) {
    const int64_t t = now_ns();
    const ReadResult r = cam.read(&f);
    slowest = std::max(slowest, now_ns() - t);
    if (r == ReadResult::kNone) ++none;
    if (r == ReadResult::kFrame) {
      ++frames;
      repeat += f.sequence <= last_seq;
      last_seq = f.sequence;
    }
  }
  std::printf("info 300 back-to-back reads: %d none, %d frames, slowest %lld us\n", none, frames,
              static_cast<long long>(slowest / 1000));
  // A read that waited would return a frame, never kNone. The time is the VM's, only shown.
  checks.check("back-to-back reads return kNone instead of waiting, never a frame twice",
               none > 0 && repeat == 0);

  // The device belongs to this camera while it streams.
  {
    V4l2Camera other(device, vga);
    const bool ok = other.configure(&error);
    std::printf("info busy: %s\n", error.c_str());
    checks.check("a second camera on the streaming device is refused in one line",
                 !ok && error.find('\n') == std::string::npos &&
                     error.find("Device or resource busy") != std::string::npos,
                 error);
  }

  cam.deactivate();
  checks.check(
      "read after deactivate() is an error naming the device",
      cam.read(&f) == ReadResult::kError && std::string(cam.last_error()).find(cam.name()) == 0,
      cam.last_error());
  const int64_t again = now_ns();
  checks.check("activate again", cam.activate(&error), error);
  const ReadResult r = wait_frame(cam, &f, 2000);
  checks.check(
      "frames again after a second activate(), sequence restarted",
      r == ReadResult::kFrame && f.sequence < 30 && f.stamp_ns > again,
      r == ReadResult::kFrame ? "sequence " + std::to_string(f.sequence) : cam.last_error());
  cam.deactivate();
}

void capture_rgb24(const char* device, const std::string& out_dir) {
  const FrameFormat vga{640, 480, PixelFormat::kRgb24};
  V4l2Camera cam(device, vga);
  std::string error;
  if (!checks.check("V4l2Camera 640x480 RGB24 configures", cam.configure(&error), error)) return;
  FrameConverter conv;
  if (!checks.check("FrameConverter 640x480 RGB24 -> 64x64",
                    conv.configure(vga, kOut, kOut, &error), error)) {
    return;
  }
  if (!checks.check("activate RGB24", cam.activate(&error), error)) return;
  const std::vector<Rgb> want = expected_row(conv, vga.width);
  std::vector<uint8_t> rgb(conv.out_bytes());
  Frame f;
  int got = 0, worst = 0;
  for (int n = 0; n < 5; ++n) {
    if (wait_frame(cam, &f, 2000) != ReadResult::kFrame || !conv.convert(f, rgb.data())) break;
    worst = std::max(worst, worst_difference(rgb, want));
    ++got;
  }
  print_bars("RGB24", rgb, conv, vga.width);
  write_ppm(out_dir, "rgb24_64x64.ppm", rgb);
  // Column 10 covers crop x 75..82.5: 5 pixels of yellow, 2.5 of cyan.
  std::printf("info RGB24 column 10 (yellow|cyan): %d,%d,%d, expected %d,%d,%d\n", rgb[30], rgb[31],
              rgb[32], want[10].r, want[10].g, want[10].b);
  checks.check("5 RGB24 frames captured", got == 5, cam.last_error());
  checks.check("RGB24 frames give the bars exactly, area-averaged columns included", worst == 0,
               "worst " + std::to_string(worst));
  cam.deactivate();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::fprintf(stderr, "usage: v4l2_capture_check DEVICE [OUT_DIR]\n");
    return 2;
  }
  const char* device = argv[1];
  const std::string out_dir = argc == 3 ? argv[2] : "";
  // A second descriptor for what V4l2Camera does not do: list formats, set vivid's pattern, the
  // frame rate. Controls and the rate belong to the device, not to a descriptor.
  Fd control(open(device, O_RDWR | O_NONBLOCK | O_CLOEXEC));
  const int open_errno = errno;
  if (!checks.check(std::string("open ") + device, control.ok(),
                    dodont::vmtest::errno_text(open_errno))) {
    return checks.finish();
  }
  print_driver(control.get());
  checks.check("vivid: test pattern 75% colour bars",
               set_menu_control(control.get(), "Test Pattern", "75% Colorbar"));
  checks.check("vivid: no text over the picture",
               set_menu_control(control.get(), "OSD Text Mode", "None"));
  check_refusal(device);
  capture_yuyv(device, control.get(), out_dir);
  capture_rgb24(device, out_dir);
  return checks.finish();
}
