// V4l2Camera: V4L2 capture with mmap streaming I/O, newest frame wins (v4l2_camera.h).
#include "camera/v4l2_camera.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <utility>

namespace dodont::camera {
namespace {

int xioctl(int fd, unsigned long request, void* arg) {
  int r;
  do {
    r = ::ioctl(fd, request, arg);
  } while (r < 0 && errno == EINTR);
  return r;
}

uint32_t fourcc_of(PixelFormat p) {
  return p == PixelFormat::kRgb24 ? V4L2_PIX_FMT_RGB24 : V4L2_PIX_FMT_YUYV;
}

unsigned bytes_per_pixel(PixelFormat p) {
  return p == PixelFormat::kRgb24 ? 3u : 2u;
}

// "YUYV", "MJPG", ...: the four characters of a pixel format code, '?' for unprintable ones.
std::string fourcc_text(uint32_t code) {
  std::string s(4, '?');
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((code >> (8 * i)) & 0xff);
    if (c >= 0x20 && c < 0x7f) s[static_cast<size_t>(i)] = c;
  }
  return s;
}

std::string size_text(uint32_t w, uint32_t h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

}  // namespace

V4l2Camera::V4l2Camera(std::string device, FrameFormat requested)
    : device_(std::move(device)), name_("v4l2:" + device_), format_(requested) {}

V4l2Camera::~V4l2Camera() {
  deactivate();
  release();
}

bool V4l2Camera::fail(std::string* error, const std::string& message) {
  *error = name_ + ": " + message;
  std::snprintf(error_, sizeof error_, "%s", error->c_str());
  release();
  return false;
}

bool V4l2Camera::fail_errno(std::string* error, const char* what, int err) {
  std::string message = std::string(what) + ": " + std::strerror(err);
  if (err == ENOTTY) message += " (not a V4L2 device)";
  return fail(error, message);
}

void V4l2Camera::set_error(const char* what, int err) {
  std::snprintf(error_, sizeof error_, "%s: %s: %s", name_.c_str(), what, std::strerror(err));
}

void V4l2Camera::release() {
  for (const Mapping& m : maps_) {
    ::munmap(const_cast<uint8_t*>(m.data), m.length);
  }
  maps_.clear();
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  streaming_ = false;
  held_ = -1;
}

// The fastest discrete frame interval the driver lists for this format (a stale frame trips the
// safety monitor, so fresh frames matter more than exposure time). Drivers without interval
// enumeration or VIDIOC_S_PARM keep their default; frame_period_ns() says what is in effect.
void V4l2Camera::choose_fastest_interval(const FrameFormat& f) {
  v4l2_frmivalenum e{};
  e.pixel_format = fourcc_of(f.pixel);
  e.width = static_cast<uint32_t>(f.width);
  e.height = static_cast<uint32_t>(f.height);
  v4l2_fract best{0, 0};
  for (e.index = 0; xioctl(fd_, VIDIOC_ENUM_FRAMEINTERVALS, &e) == 0; ++e.index) {
    const v4l2_fract d = e.type == V4L2_FRMIVAL_TYPE_DISCRETE ? e.discrete : e.stepwise.min;
    if (d.denominator != 0 &&
        (best.denominator == 0 ||
         uint64_t{d.numerator} * best.denominator < uint64_t{best.numerator} * d.denominator)) {
      best = d;
    }
    if (e.type != V4L2_FRMIVAL_TYPE_DISCRETE) break;
  }
  v4l2_streamparm p{};
  p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (best.denominator != 0) {
    p.parm.capture.timeperframe = best;
    xioctl(fd_, VIDIOC_S_PARM, &p);
    p = {};
    p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  }
  frame_period_ns_ = 0;
  if (xioctl(fd_, VIDIOC_G_PARM, &p) == 0 && p.parm.capture.timeperframe.denominator != 0) {
    frame_period_ns_ = static_cast<int64_t>(p.parm.capture.timeperframe.numerator) * 1000000000 /
                       p.parm.capture.timeperframe.denominator;
  }
}

bool V4l2Camera::configure(std::string* error) {
  if (fd_ >= 0) {
    *error = name_ + ": configure: already configured";
    std::snprintf(error_, sizeof error_, "%s", error->c_str());
    return false;
  }
  if (device_.empty()) return fail(error, "no device path given");
  const FrameFormat& f = format_;
  const std::string wanted =
      std::to_string(f.width) + "x" + std::to_string(f.height) + " " + pixel_format_name(f.pixel);
  if (f.pixel != PixelFormat::kRgb24 && f.pixel != PixelFormat::kYuyv) {
    return fail(error, "unknown pixel format " + std::to_string(static_cast<int>(f.pixel)));
  }
  if (f.width < 1 || f.height < 1) {
    return fail(error, "requested size " + wanted + ": each side must be at least 1");
  }
  if (f.pixel == PixelFormat::kYuyv && f.width % 2 != 0) {
    return fail(error, "requested " + wanted + ": a YUYV width must be even");
  }

  fd_ = ::open(device_.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) return fail_errno(error, "open", errno);
  struct stat st {};
  if (::fstat(fd_, &st) < 0) return fail_errno(error, "fstat", errno);
  if (!S_ISCHR(st.st_mode)) return fail(error, "not a video device (not a character device)");

  v4l2_capability cap{};
  if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0) return fail_errno(error, "VIDIOC_QUERYCAP", errno);
  std::snprintf(driver_, sizeof driver_, "%s", reinterpret_cast<const char*>(cap.driver));
  const uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) != 0 ? cap.device_caps : cap.capabilities;
  if ((caps & V4L2_CAP_VIDEO_CAPTURE) == 0) {
    return fail(
        error,
        std::string("not a single-planar video capture device (driver ") + driver_ +
            ((caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE) != 0 ? ", multi-planar capture only)" : ")"));
  }
  if ((caps & V4L2_CAP_STREAMING) == 0) {
    return fail(error, std::string("no streaming I/O (driver ") + driver_ + ")");
  }

  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = static_cast<uint32_t>(f.width);
  fmt.fmt.pix.height = static_cast<uint32_t>(f.height);
  fmt.fmt.pix.pixelformat = fourcc_of(f.pixel);
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (xioctl(fd_, VIDIOC_S_FMT, &fmt) < 0) return fail_errno(error, "VIDIOC_S_FMT", errno);
  const v4l2_pix_format& pix = fmt.fmt.pix;
  if (pix.width != static_cast<uint32_t>(f.width) ||
      pix.height != static_cast<uint32_t>(f.height) || pix.pixelformat != fourcc_of(f.pixel)) {
    return fail(error, "VIDIOC_S_FMT: the driver gives " + size_text(pix.width, pix.height) + " " +
                           fourcc_text(pix.pixelformat) + " for the requested " + wanted);
  }
  if (pix.field != V4L2_FIELD_NONE) {
    return fail(error, "VIDIOC_S_FMT: " + wanted + " comes interlaced (field order " +
                           std::to_string(pix.field) + "), only progressive frames are supported");
  }
  const uint32_t row_bytes = static_cast<uint32_t>(f.width) * bytes_per_pixel(f.pixel);
  if (pix.bytesperline != row_bytes) {
    return fail(error, "VIDIOC_S_FMT: rows of " + std::to_string(pix.bytesperline) + " bytes for " +
                           wanted + ", need " + std::to_string(row_bytes) +
                           " (padded rows are not supported)");
  }
  if (pix.sizeimage < frame_bytes(f)) {
    return fail(error, "VIDIOC_S_FMT: image size " + std::to_string(pix.sizeimage) + " bytes for " +
                           wanted + ", need " + std::to_string(frame_bytes(f)));
  }
  // The extended fields are defined only with the magic; otherwise they mean "default".
  const bool extended = pix.priv == V4L2_PIX_FMT_PRIV_MAGIC;
  const auto colorspace = static_cast<v4l2_colorspace>(pix.colorspace);
  if (f.pixel == PixelFormat::kYuyv) {
    uint32_t enc = extended ? pix.ycbcr_enc : uint32_t{V4L2_YCBCR_ENC_DEFAULT};
    if (enc == V4L2_YCBCR_ENC_DEFAULT) enc = V4L2_MAP_YCBCR_ENC_DEFAULT(colorspace);
    uint32_t q = extended ? pix.quantization : uint32_t{V4L2_QUANTIZATION_DEFAULT};
    if (q == V4L2_QUANTIZATION_DEFAULT) {
      q = V4L2_MAP_QUANTIZATION_DEFAULT(false, colorspace, static_cast<v4l2_ycbcr_encoding>(enc));
    }
    if (enc != V4L2_YCBCR_ENC_601 || q != V4L2_QUANTIZATION_LIM_RANGE) {
      return fail(error, "VIDIOC_S_FMT: YUYV with Y'CbCr encoding " + std::to_string(enc) +
                             " and quantization " + std::to_string(q) +
                             ", the converter implements BT.601 (1) limited range (2) only");
    }
  } else {
    uint32_t q = extended ? pix.quantization : uint32_t{V4L2_QUANTIZATION_DEFAULT};
    if (q == V4L2_QUANTIZATION_DEFAULT) {
      q = V4L2_MAP_QUANTIZATION_DEFAULT(true, colorspace, V4L2_YCBCR_ENC_DEFAULT);
    }
    if (q != V4L2_QUANTIZATION_FULL_RANGE) {
      return fail(error, "VIDIOC_S_FMT: RGB24 with quantization " + std::to_string(q) +
                             ", the converter takes full range (1) only");
    }
  }

  choose_fastest_interval(f);

  v4l2_requestbuffers req{};
  req.count = kBuffers;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (xioctl(fd_, VIDIOC_REQBUFS, &req) < 0) return fail_errno(error, "VIDIOC_REQBUFS", errno);
  // One buffer stays with the host between reads; the driver needs at least one to fill.
  if (req.count < 2) {
    return fail(error, "VIDIOC_REQBUFS: the driver grants " + std::to_string(req.count) +
                           " mmap buffers, need at least 2");
  }
  maps_.reserve(req.count);
  for (uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(fd_, VIDIOC_QUERYBUF, &b) < 0) return fail_errno(error, "VIDIOC_QUERYBUF", errno);
    if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) != V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
      return fail(error, "VIDIOC_QUERYBUF: the driver's timestamps are not CLOCK_MONOTONIC");
    }
    if (b.length < frame_bytes(f)) {
      return fail(error, "VIDIOC_QUERYBUF: buffer of " + std::to_string(b.length) +
                             " bytes, a frame needs " + std::to_string(frame_bytes(f)));
    }
    void* p = ::mmap(nullptr, b.length, PROT_READ, MAP_SHARED, fd_, b.m.offset);
    if (p == MAP_FAILED) return fail_errno(error, "mmap", errno);
    maps_.push_back({static_cast<const uint8_t*>(p), b.length});
  }
  error_[0] = '\0';
  return true;
}

bool V4l2Camera::queue(unsigned index) {
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  b.index = index;
  if (xioctl(fd_, VIDIOC_QBUF, &b) == 0) return true;
  set_error("VIDIOC_QBUF", errno);
  return false;
}

bool V4l2Camera::activate(std::string* error) {
  if (fd_ < 0 || maps_.empty()) {
    *error = name_ + ": activate: not configured";
    std::snprintf(error_, sizeof error_, "%s", error->c_str());
    return false;
  }
  if (streaming_) return true;
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  bool ok = true;
  for (unsigned i = 0; ok && i < maps_.size(); ++i) ok = queue(i);
  if (ok && xioctl(fd_, VIDIOC_STREAMON, &type) < 0) {
    set_error("VIDIOC_STREAMON", errno);
    ok = false;
  }
  if (!ok) {
    *error = error_;
    // STREAMOFF takes back whatever was queued, so a later activate() can queue it all again.
    xioctl(fd_, VIDIOC_STREAMOFF, &type);
    return false;
  }
  streaming_ = true;
  held_ = -1;
  have_sequence_ = false;
  sequence_high_ = 0;
  return true;
}

ReadResult V4l2Camera::read(Frame* out) {
  if (!streaming_) {
    std::snprintf(error_, sizeof error_, "%s: read: not streaming (activate() first)",
                  name_.c_str());
    return ReadResult::kError;
  }
  v4l2_buffer newest{};
  bool have = false;
  // Bounded by the buffer count: a driver refilling given-back buffers cannot keep read() busy.
  for (size_t n = 0; n < maps_.size(); ++n) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (xioctl(fd_, VIDIOC_DQBUF, &b) < 0) {
      if (errno == EAGAIN) break;
      const int err = errno;
      if (have) queue(newest.index);
      set_error("VIDIOC_DQBUF", err);
      return ReadResult::kError;
    }
    if (b.index >= maps_.size()) {
      std::snprintf(error_, sizeof error_, "%s: VIDIOC_DQBUF: buffer index %u of %zu",
                    name_.c_str(), b.index, maps_.size());
      return ReadResult::kError;
    }
    if ((b.flags & V4L2_BUF_FLAG_ERROR) != 0 || b.bytesused < frame_bytes(format_)) {
      ++skipped_;
      if (!queue(b.index)) return ReadResult::kError;
      continue;
    }
    if (have && !queue(newest.index)) return ReadResult::kError;
    newest = b;
    have = true;
  }
  if (!have) return ReadResult::kNone;
  if (held_ >= 0 && !queue(static_cast<unsigned>(held_))) {
    held_ = static_cast<int>(newest.index);
    return ReadResult::kError;
  }
  held_ = static_cast<int>(newest.index);

  // A step back by more than half the range is the 32-bit counter wrapping.
  const uint32_t s = newest.sequence;
  if (have_sequence_ && s < last_sequence_ && last_sequence_ - s > 0x80000000u) {
    sequence_high_ += uint64_t{1} << 32;
  }
  last_sequence_ = s;
  have_sequence_ = true;

  out->data = maps_[newest.index].data;
  out->format = format_;
  out->stamp_ns = static_cast<int64_t>(newest.timestamp.tv_sec) * 1000000000 +
                  static_cast<int64_t>(newest.timestamp.tv_usec) * 1000;
  out->sequence = sequence_high_ | s;
  return ReadResult::kFrame;
}

void V4l2Camera::deactivate() {
  if (!streaming_) return;
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(fd_, VIDIOC_STREAMOFF, &type) < 0) set_error("VIDIOC_STREAMOFF", errno);
  streaming_ = false;
  held_ = -1;
}

}  // namespace dodont::camera
