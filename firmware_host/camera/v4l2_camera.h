// V4l2Camera: a real camera through the kernel's V4L2 capture API, mmap streaming I/O.
//
// configure() opens the device (O_RDWR | O_NONBLOCK), requires a single-planar video capture
// device with streaming I/O, sets the requested format with VIDIOC_S_FMT and refuses, in one line
// naming both, any other size or pixel format the driver answers with. It also refuses:
//   - interlaced frames (field order other than V4L2_FIELD_NONE);
//   - rows with padding (bytesperline != width * bytes per pixel): Frame promises none and a copy
//     per frame would only serve cameras we do not use (UVC webcams never pad);
//   - a YUYV encoding other than BT.601 limited range, an RGB24 quantisation other than full
//     range: FrameConverter implements those only (pixel_convert.h), and another would change
//     the colours the network sees without a word;
//   - buffers whose timestamps are not CLOCK_MONOTONIC (V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC; every
//     videobuf2 driver sets it): stamp_ns must be comparable with the CAN receive stamps.
// It sets the fastest frame interval the driver lists for the format (frame_period_ns()).
// It then allocates kBuffers mmap buffers (VIDIOC_REQBUFS; the driver may grant more, at least 2
// are needed) and maps them.
//
// activate() queues every buffer and starts streaming. read() never blocks and never allocates:
// it dequeues every buffer that is ready (at most as many as there are buffers), keeps the newest
// one out of the driver's queue, so Frame::data points at its mapping until the next read() or
// deactivate(), and gives back the older ones and the one the previous read() returned. Buffers
// the driver flags V4L2_BUF_FLAG_ERROR or fills short are given back unread and counted
// (skipped()). stamp_ns is the buffer's timestamp (microseconds, as V4L2 delivers it; usually the
// end of the frame, V4L2_BUF_FLAG_TSTAMP_SRC_EOF), sequence the driver's frame counter (widened
// past its 32-bit wrap; restarts at each activate(), as the driver's does). deactivate() stops
// streaming. The destructor unmaps and closes. Every error is one line: the source's name, the
// ioctl and strerror.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "camera/frame_source.h"

namespace dodont::camera {

class V4l2Camera final : public FrameSource {
 public:
  static constexpr unsigned kBuffers = 4;

  // Nothing is opened before configure().
  V4l2Camera(std::string device, FrameFormat requested);
  ~V4l2Camera() override;
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  bool configure(std::string* error) override;
  bool activate(std::string* error) override;
  ReadResult read(Frame* out) override;
  void deactivate() override;

  FrameFormat format() const override { return format_; }
  const char* name() const override { return name_.c_str(); }
  const char* last_error() const override { return error_; }

  // For poll(POLLIN) when a caller wants to wait for a frame; -1 before configure().
  int fd() const { return fd_; }
  // The driver's name (VIDIOC_QUERYCAP), e.g. "vivid", "uvcvideo"; empty before configure().
  const char* driver() const { return driver_; }
  unsigned buffer_count() const { return static_cast<unsigned>(maps_.size()); }
  // Buffers the driver returned flagged as erroneous or short, given back unread.
  uint64_t skipped() const { return skipped_; }
  // The frame interval in effect after configure() (the fastest the driver lists); 0 when the
  // driver does not say.
  int64_t frame_period_ns() const { return frame_period_ns_; }

 private:
  struct Mapping {
    const uint8_t* data = nullptr;
    size_t length = 0;
  };

  bool fail(std::string* error, const std::string& message);
  bool fail_errno(std::string* error, const char* what, int err);
  void set_error(const char* what, int err);
  bool queue(unsigned index);
  void choose_fastest_interval(const FrameFormat& f);
  void release();

  std::string device_;
  std::string name_;
  FrameFormat format_;
  int fd_ = -1;
  bool streaming_ = false;
  std::vector<Mapping> maps_;
  int held_ = -1;  // the buffer the last read() returned, out of the driver's queue
  uint32_t last_sequence_ = 0;
  uint64_t sequence_high_ = 0;
  bool have_sequence_ = false;
  uint64_t skipped_ = 0;
  int64_t frame_period_ns_ = 0;
  char driver_[16] = {};
  char error_[256] = {};
};

}  // namespace dodont::camera
