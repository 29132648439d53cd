// Shared helpers of the in-VM SocketCAN test programs: named checks with a summary, raw CAN
// sockets, receives with a timeout. Each program runs as PID-1's child in the VM, so failures are
// printed.
#pragma once

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <string>

namespace dodont::vmtest {

// Counts named checks; each prints one line so the console log reads as a checklist.
class Checks {
 public:
  explicit Checks(const char* program) : program_(program) {}

  // Records `ok`; on failure prints `detail` (callers put errno text there when it matters).
  bool check(const std::string& name, bool ok, const std::string& detail = "") {
    if (ok) {
      ++passed_;
      std::printf("ok   %s\n", name.c_str());
    } else {
      ++failed_;
      std::printf("FAIL %s%s%s\n", name.c_str(), detail.empty() ? "" : ": ", detail.c_str());
    }
    std::fflush(stdout);
    return ok;
  }

  // Prints the summary; the process exit status.
  int finish() const {
    std::printf("%s: %d passed, %d failed\n", program_, passed_, failed_);
    return failed_ == 0 && passed_ > 0 ? 0 : 1;
  }

 private:
  const char* program_;
  int passed_ = 0;
  int failed_ = 0;
};

inline std::string errno_text(int e) {
  return std::string("errno ") + std::strerror(e);
}

// Owns one socket descriptor; -1 when opening failed (the error was printed).
class Fd {
 public:
  explicit Fd(int fd = -1) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  Fd(Fd&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  ~Fd() {
    if (fd_ >= 0) close(fd_);
  }
  int get() const { return fd_; }
  bool ok() const { return fd_ >= 0; }

 private:
  int fd_;
};

// A CAN_RAW socket bound to `ifname`; `fd_frames` enables CAN_RAW_FD_FRAMES before the bind.
inline Fd open_raw(const char* ifname, bool fd_frames, int type_flags = 0) {
  Fd s(socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC | type_flags, CAN_RAW));
  if (!s.ok()) {
    std::printf("socket(PF_CAN): %s\n", std::strerror(errno));
    return s;
  }
  const int on = 1;
  if (fd_frames && setsockopt(s.get(), SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) != 0) {
    std::printf("%s: CAN_RAW_FD_FRAMES: %s\n", ifname, std::strerror(errno));
    return Fd();
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(if_nametoindex(ifname));
  if (addr.can_ifindex == 0) {
    std::printf("%s: no such interface\n", ifname);
    return Fd();
  }
  if (bind(s.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    std::printf("%s: bind: %s\n", ifname, std::strerror(errno));
    return Fd();
  }
  return s;
}

// read() after poll() with a timeout; -1 with errno ETIMEDOUT when nothing arrived.
inline ssize_t recv_within(int fd, void* buf, size_t bytes, int timeout_ms) {
  pollfd p{fd, POLLIN, 0};
  const int r = poll(&p, 1, timeout_ms);
  if (r == 0) errno = ETIMEDOUT;
  if (r <= 0) return -1;
  return read(fd, buf, bytes);
}

inline bool same_frame(const canfd_frame& a, const canfd_frame& b) {
  return a.can_id == b.can_id && a.len == b.len && std::memcmp(a.data, b.data, a.len) == 0;
}

inline canfd_frame frame(canid_t id, std::initializer_list<uint8_t> bytes) {
  canfd_frame f{};
  f.can_id = id;
  for (uint8_t b : bytes) f.data[f.len++] = b;
  return f;
}

// Receives one frame and compares it with `want` (flags compared under `flag_mask`: the kernel adds
// CANFD_FDF to received FD frames).
inline bool receives(int fd, const canfd_frame& want, ssize_t want_bytes, uint8_t flag_mask = 0) {
  canfd_frame got{};
  const ssize_t n = recv_within(fd, &got, sizeof got, 1000);
  return n == want_bytes && same_frame(want, got) &&
         (got.flags & flag_mask) == (want.flags & flag_mask);
}

inline bool silent(int fd, int ms) {
  canfd_frame got{};
  return recv_within(fd, &got, sizeof got, ms) < 0 && errno == ETIMEDOUT;
}

}  // namespace dodont::vmtest
