// Camera frames for the robot host: the frame a source hands out, and the source interface with
// the same lifecycle as the command bridge (configure, activate, read, deactivate).
//
// Implementations: V4l2Camera (v4l2_camera.h, a real camera through the kernel's V4L2 API),
// FrameSocketReceiver (frame_socket.h, frames rendered by dodont-simbus over a local socket) and
// FrameLogReader (frame_log.h, the frames a live run recorded, for replay). The runner scores
// pairs of frames at the instruction network's size in RGB; FrameConverter (pixel_convert.h)
// turns what a source delivers into that.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace dodont::camera {

enum class PixelFormat : uint8_t {
  kRgb24,  // 3 bytes per pixel, R G B, rows top first, no padding
  kYuyv,   // 4:2:2 packed, Y0 U Y1 V per two pixels (V4L2_PIX_FMT_YUYV), no padding
};

struct FrameFormat {
  int width = 0, height = 0;
  PixelFormat pixel = PixelFormat::kRgb24;
  bool operator==(const FrameFormat&) const = default;
};

// "RGB24", "YUYV": for messages.
constexpr const char* pixel_format_name(PixelFormat p) {
  return p == PixelFormat::kRgb24 ? "RGB24" : "YUYV";
}

// Bytes of one frame of format f (no row padding).
constexpr size_t frame_bytes(const FrameFormat& f) {
  return static_cast<size_t>(f.width) * static_cast<size_t>(f.height) *
         (f.pixel == PixelFormat::kRgb24 ? 3u : 2u);
}

// One frame. data points into the source's own buffers and stays valid until the next read() or
// deactivate() of that source.
struct Frame {
  const uint8_t* data = nullptr;
  FrameFormat format;
  int64_t stamp_ns = 0;   // capture time on CLOCK_MONOTONIC (simulation: bus time)
  uint64_t sequence = 0;  // the source's frame counter; a gap means frames were dropped
};

enum class ReadResult {
  kFrame,  // *out holds the newest frame since the last read (older ones are skipped)
  kNone,   // no new frame since the last read
  kError,  // the source failed; last_error() says what
};

// One camera. Single-threaded: the control thread calls it. read() never blocks and never
// allocates; buffers are allocated in configure().
class FrameSource {
 public:
  virtual ~FrameSource() = default;

  // Opens the device or file, agrees the format and allocates the buffers. False with one line in
  // *error naming the source.
  virtual bool configure(std::string* error) = 0;
  // Starts streaming. False with one line in *error.
  virtual bool activate(std::string* error) = 0;
  // The newest frame since the last read, without waiting.
  virtual ReadResult read(Frame* out) = 0;
  // Stops streaming (buffers are kept until the source is destroyed).
  virtual void deactivate() = 0;

  // The format read() delivers (valid after configure()).
  virtual FrameFormat format() const = 0;
  // For messages and logs: "v4l2:/dev/video0", "simbus:/tmp/cam.sock", "log:frames.ddfl".
  virtual const char* name() const = 0;
  // Last failure as one line: source name, operation and cause.
  virtual const char* last_error() const = 0;
};

}  // namespace dodont::camera
