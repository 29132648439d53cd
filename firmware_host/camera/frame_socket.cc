// Frames over an AF_UNIX SOCK_SEQPACKET socket (see frame_socket.h for the messages).
#include "camera/frame_socket.h"

#include <sys/socket.h>
#include <sys/time.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "dodont/model_file.h"

namespace dodont::camera {
namespace {

constexpr char kRecordMagic[8] = {'D', 'D', 'C', 'A', 'M', 'R', 'E', 'C'};
constexpr char kFrameMagic[8] = {'D', 'D', 'F', 'R', 'A', 'M', 'E', '0'};
constexpr size_t kMaxRecord = 4096;

using format::load_u32;
using format::load_u64;
using format::store_u32;
using format::store_u64;

bool unix_address(const std::string& path, sockaddr_un* a, std::string* error) {
  *a = {};
  a->sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof a->sun_path) {
    *error = "camera socket path '" + path + "' is empty or longer than " +
             std::to_string(sizeof a->sun_path - 1) + " bytes";
    return false;
  }
  std::memcpy(a->sun_path, path.c_str(), path.size() + 1);
  return true;
}

}  // namespace

FrameSocketReceiver::FrameSocketReceiver(std::string path, FrameFormat format)
    : path_(std::move(path)), name_("simbus:" + path_), format_(format) {}

FrameSocketReceiver::FrameSocketReceiver(int fd, FrameFormat format)
    : name_("simbus:socketpair"), format_(format), fd_(fd) {}

FrameSocketReceiver::~FrameSocketReceiver() {
  if (fd_ >= 0) ::close(fd_);
}

bool FrameSocketReceiver::fail(const char* what, const char* cause) {
  std::snprintf(error_, sizeof error_, "%s: %s: %s", name_.c_str(), what, cause);
  return false;
}

bool FrameSocketReceiver::configure(std::string* error) {
  if (format_.width < 1 || format_.height < 1 || format_.width > 4096 || format_.height > 4096) {
    *error = name_ + ": frame size " + std::to_string(format_.width) + "x" +
             std::to_string(format_.height) + " out of range";
    return false;
  }
  const size_t bytes = frame_bytes(format_);
  buf_.assign(bytes, 0);
  msg_.assign(kFrameMessageHeader + bytes + 1, 0);  // + 1: a longer message shows as truncated
  if (fd_ < 0) {
    sockaddr_un a;
    if (!unix_address(path_, &a, error)) return false;
    fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
    if (fd_ < 0 || ::connect(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
      *error =
          name_ + ": connect: " + std::strerror(errno) + " (is dodont-simbus --camera running?)";
      return false;
    }
  }
  // The sender's first message is its camera record: wait for it (up to 2 s) so that the host
  // can check the view before the loop starts.
  timeval tv{2, 0};
  ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  const ssize_t n = ::recv(fd_, msg_.data(), msg_.size(), 0);
  tv = {0, 0};
  ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  if (n < 8 || std::memcmp(msg_.data(), kRecordMagic, 8) != 0 ||
      n > static_cast<ssize_t>(kMaxRecord)) {
    *error = name_ + ": no camera record from the sender within 2 s" +
             (n < 0 ? std::string(" (") + std::strerror(errno) + ")" : std::string());
    return false;
  }
  record_.assign(reinterpret_cast<const char*>(msg_.data()) + 8, static_cast<size_t>(n) - 8);
  return true;
}

bool FrameSocketReceiver::activate(std::string* error) {
  (void)error;
  return true;
}

ReadResult FrameSocketReceiver::read(Frame* out) {
  bool got = false;
  // Bounded work per control step: a sender far ahead is drained over several reads.
  for (int k = 0; k < kMaxMessagesPerRead; ++k) {
    const ssize_t n = ::recv(fd_, msg_.data(), msg_.size(), MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;
      if (errno == EINTR) continue;
      fail("recv", std::strerror(errno));
      return ReadResult::kError;
    }
    if (n == 0) {
      fail("recv", "the sender closed the socket");
      return ReadResult::kError;
    }
    const auto len = static_cast<size_t>(n);
    if (len >= 8 && std::memcmp(msg_.data(), kRecordMagic, 8) == 0) {
      if (len > kMaxRecord) {
        fail("camera record", "longer than 4096 bytes");
        return ReadResult::kError;
      }
      record_.assign(reinterpret_cast<const char*>(msg_.data()) + 8, len - 8);
      continue;
    }
    if (len < kFrameMessageHeader || std::memcmp(msg_.data(), kFrameMagic, 8) != 0) {
      fail("recv", "a message that is neither a frame nor a camera record");
      return ReadResult::kError;
    }
    const uint8_t* h = msg_.data();
    const FrameFormat f{static_cast<int>(load_u32(h + 8)), static_cast<int>(load_u32(h + 12)),
                        load_u32(h + 16) == 1 ? PixelFormat::kYuyv : PixelFormat::kRgb24};
    if (load_u32(h + 16) > 1 || !(f == format_) || len != kFrameMessageHeader + buf_.size()) {
      char why[160];
      std::snprintf(why, sizeof why, "a %ux%u frame (pixel format %u, %zu bytes), expected %dx%d",
                    load_u32(h + 8), load_u32(h + 12), load_u32(h + 16), len, format_.width,
                    format_.height);
      fail("frame", why);
      return ReadResult::kError;
    }
    std::memcpy(buf_.data(), h + kFrameMessageHeader, buf_.size());
    last_.data = buf_.data();
    last_.format = format_;
    last_.sequence = load_u64(h + 24);
    last_.stamp_ns = static_cast<int64_t>(load_u64(h + 32));
    ++frames_;
    got = true;
  }
  if (!got) return ReadResult::kNone;
  *out = last_;
  return ReadResult::kFrame;
}

FrameSocketSender::~FrameSocketSender() {
  if (fd_ >= 0) ::close(fd_);
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    ::unlink(path_.c_str());
  }
}

bool FrameSocketSender::listen(const std::string& path, std::string* error) {
  sockaddr_un a;
  if (!unix_address(path, &a, error)) return false;
  ::unlink(path.c_str());
  listen_fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0 || ::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 ||
      ::listen(listen_fd_, 1) != 0) {
    *error = "camera socket " + path + ": " + std::strerror(errno);
    return false;
  }
  path_ = path;
  return true;
}

bool FrameSocketSender::accept(std::string* error) {
  const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
  if (fd < 0) {
    *error = "camera socket " + path_ + ": accept: " + std::strerror(errno);
    return false;
  }
  adopt(fd);
  return true;
}

void FrameSocketSender::adopt(int fd) {
  fd_ = fd;
  // A frame is one message: room for a few of the largest (640x480 YUYV is 600 kB).
  const int bytes = 4 << 20;
  ::setsockopt(fd_, SOL_SOCKET, SO_SNDBUF, &bytes, sizeof bytes);
}

bool FrameSocketSender::send_record(const std::string& json, std::string* error) {
  std::vector<uint8_t> m(kRecordMagic, kRecordMagic + 8);
  m.insert(m.end(), json.begin(), json.end());
  if (::send(fd_, m.data(), m.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(m.size())) {
    *error = std::string("camera socket: send: ") + std::strerror(errno);
    return false;
  }
  return true;
}

bool FrameSocketSender::send(const Frame& f, std::string* error) {
  const size_t bytes = frame_bytes(f.format);
  msg_.resize(kFrameMessageHeader + bytes);
  std::memcpy(msg_.data(), kFrameMagic, 8);
  store_u32(&msg_[8], static_cast<uint32_t>(f.format.width));
  store_u32(&msg_[12], static_cast<uint32_t>(f.format.height));
  store_u32(&msg_[16], f.format.pixel == PixelFormat::kYuyv ? 1u : 0u);
  store_u32(&msg_[20], 0);
  store_u64(&msg_[24], f.sequence);
  store_u64(&msg_[32], static_cast<uint64_t>(f.stamp_ns));
  std::memcpy(&msg_[kFrameMessageHeader], f.data, bytes);
  const ssize_t n = ::send(fd_, msg_.data(), msg_.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(msg_.size())) {
    ++sent_;
    return true;
  }
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
    ++dropped_;
    return true;
  }
  *error = std::string("camera socket: send: ") + (n < 0 ? std::strerror(errno) : "short write");
  return false;
}

}  // namespace dodont::camera
