// Frames over a local socket: how dodont-simbus hands the frames it renders of the simulated
// robot to dodont-run, as a camera would (AF_UNIX, SOCK_SEQPACKET: one message per frame, so a
// frame is never torn and the receiver can skip to the newest).
//
// Messages (little-endian):
//   camera record  "DDCAMREC" | the renderer's camera record as JSON (instruction.camera's form)
//   frame          "DDFRAME0" | u32 width | u32 height | u32 pixel (0 RGB24, 1 YUYV) | u32 0
//                  | u64 sequence | i64 stamp_ns | width * height * bytes-per-pixel of pixels
// The sender sends the record once, first; the receiver keeps it (camera_record()) so that the
// robot host can refuse a view the instruction network was not trained on.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "camera/frame_source.h"

namespace dodont::camera {

inline constexpr size_t kFrameMessageHeader = 40;
inline constexpr int kMaxMessagesPerRead = 64;  // FrameSocketReceiver::read() reads at most these

// The robot host's side.
class FrameSocketReceiver final : public FrameSource {
 public:
  // Connects to the simbus's socket at `path` in configure(). Expects frames of `format`.
  FrameSocketReceiver(std::string path, FrameFormat format);
  // An already connected socket (socketpair in tests); takes ownership of fd.
  FrameSocketReceiver(int fd, FrameFormat format);
  FrameSocketReceiver(const FrameSocketReceiver&) = delete;
  FrameSocketReceiver& operator=(const FrameSocketReceiver&) = delete;
  ~FrameSocketReceiver() override;

  bool configure(std::string* error) override;
  bool activate(std::string* error) override;
  ReadResult read(Frame* out) override;
  void deactivate() override {}
  FrameFormat format() const override { return format_; }
  const char* name() const override { return name_.c_str(); }
  const char* last_error() const override { return error_; }

  // The sender's camera record (JSON), "" until it arrived.
  const std::string& camera_record() const { return record_; }
  uint64_t frames() const { return frames_; }

 private:
  bool fail(const char* what, const char* cause);

  std::string path_, name_, record_;
  FrameFormat format_;
  int fd_ = -1;
  std::vector<uint8_t> buf_, msg_;
  Frame last_{};
  uint64_t frames_ = 0;
  char error_[256] = "";
};

// The simulated robot's side.
class FrameSocketSender {
 public:
  FrameSocketSender() = default;
  FrameSocketSender(const FrameSocketSender&) = delete;
  FrameSocketSender& operator=(const FrameSocketSender&) = delete;
  ~FrameSocketSender();

  // Binds `path` (replacing a stale socket file) and listens; accept() waits for the host.
  bool listen(const std::string& path, std::string* error);
  bool accept(std::string* error);
  // Uses an already connected socket (socketpair in tests); takes ownership of fd.
  void adopt(int fd);

  bool send_record(const std::string& json, std::string* error);
  // Sends one frame without blocking: a full socket drops it (counted), as a camera drops
  // frames nobody reads. False only when the peer is gone.
  bool send(const Frame& f, std::string* error);
  uint64_t sent() const { return sent_; }
  uint64_t dropped() const { return dropped_; }

 private:
  int listen_fd_ = -1, fd_ = -1;
  std::string path_;
  std::vector<uint8_t> msg_;
  uint64_t sent_ = 0, dropped_ = 0;
};

}  // namespace dodont::camera
