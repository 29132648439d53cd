// SocketCAN transport: CAN_RAW socket setup, non-blocking send with drop counting, timestamped
// receive with error frames decoded into bus events.
#include "can/socketcan.h"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <utility>

namespace dodont::can {
namespace {

static_assert(sizeof(can_frame) == CAN_MTU && sizeof(canfd_frame) == CANFD_MTU);
static_assert(CAN_EFF_FLAG == kEffFlag && CAN_RTR_FLAG == kRtrFlag);

int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

std::string open_error(const std::string& iface, const char* what, int err) {
  std::string msg = "socketcan " + iface + ": " + what + ": " + std::strerror(err);
  if (err == EAFNOSUPPORT) msg += " (kernel without CAN; try: modprobe can-raw)";
  if (err == ENODEV) msg += " (no such CAN interface; see: ip link show)";
  return msg;
}

}  // namespace

std::unique_ptr<SocketCan> SocketCan::open(const SocketCanOptions& o, std::string* error) {
  if (o.interface.empty() || o.interface.size() >= IFNAMSIZ) {
    *error = "socketcan '" + o.interface + "': interface name must be 1.." +
             std::to_string(IFNAMSIZ - 1) + " characters";
    return nullptr;
  }
  std::unique_ptr<SocketCan> s(new SocketCan());
  std::snprintf(s->name_, sizeof s->name_, "%s", o.interface.c_str());
  s->fd_frames_ = o.fd_frames;
  s->fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (s->fd_ < 0) {
    *error = open_error(o.interface, "socket(PF_CAN, CAN_RAW)", errno);
    return nullptr;
  }
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, o.interface.c_str(), o.interface.size());
  if (::ioctl(s->fd_, SIOCGIFINDEX, &ifr) < 0) {
    *error = open_error(o.interface, "SIOCGIFINDEX", errno);
    return nullptr;
  }
  const int ifindex = ifr.ifr_ifindex;
  const auto opt = [&](int level, int name, const void* v, socklen_t n, const char* what) {
    if (::setsockopt(s->fd_, level, name, v, n) == 0) return true;
    *error = open_error(o.interface, what, errno);
    return false;
  };
  const int one = 1;
  const int loop = o.loopback ? 1 : 0;
  const int own = o.receive_own ? 1 : 0;
  const can_err_mask_t err_mask = o.error_mask;
  if (!opt(SOL_CAN_RAW, CAN_RAW_LOOPBACK, &loop, sizeof loop, "CAN_RAW_LOOPBACK")) return nullptr;
  if (!opt(SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof own, "CAN_RAW_RECV_OWN_MSGS")) {
    return nullptr;
  }
  if (!opt(SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask, "CAN_RAW_ERR_FILTER")) {
    return nullptr;
  }
  if (!o.filters.empty()) {
    if (o.filters.size() > CAN_RAW_FILTER_MAX) {
      *error = "socketcan " + o.interface + ": " + std::to_string(o.filters.size()) +
               " filters, at most " + std::to_string(CAN_RAW_FILTER_MAX);
      return nullptr;
    }
    std::vector<can_filter> f(o.filters.size());
    for (size_t i = 0; i < f.size(); ++i) f[i] = {o.filters[i].id, o.filters[i].mask};
    const auto bytes = static_cast<socklen_t>(f.size() * sizeof(can_filter));
    if (!opt(SOL_CAN_RAW, CAN_RAW_FILTER, f.data(), bytes, "CAN_RAW_FILTER")) return nullptr;
  }
  if (o.fd_frames) {
    if (::ioctl(s->fd_, SIOCGIFMTU, &ifr) < 0) {
      *error = open_error(o.interface, "SIOCGIFMTU", errno);
      return nullptr;
    }
    if (ifr.ifr_mtu != CANFD_MTU) {
      *error = "socketcan " + o.interface + ": CAN FD requested but the interface mtu is " +
               std::to_string(ifr.ifr_mtu) + " (need 72: ip link set " + o.interface + " mtu 72)";
      return nullptr;
    }
    if (!opt(SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &one, sizeof one, "CAN_RAW_FD_FRAMES")) return nullptr;
  }
  if (!opt(SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one, "SO_TIMESTAMPNS")) return nullptr;
  if (!opt(SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one, "SO_RXQ_OVFL")) return nullptr;
  if (o.receive_buffer > 0 &&
      !opt(SOL_SOCKET, SO_RCVBUF, &o.receive_buffer, sizeof(int), "SO_RCVBUF")) {
    return nullptr;
  }
  if (o.send_buffer > 0 && !opt(SOL_SOCKET, SO_SNDBUF, &o.send_buffer, sizeof(int), "SO_SNDBUF")) {
    return nullptr;
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifindex;
  if (::bind(s->fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    *error = open_error(o.interface, "bind", errno);
    return nullptr;
  }
  return s;
}

SocketCan::~SocketCan() {
  if (fd_ >= 0) ::close(fd_);
}

SocketCan::SocketCan(SocketCan&& other) noexcept {
  *this = std::move(other);
}

SocketCan& SocketCan::operator=(SocketCan&& other) noexcept {
  if (this == &other) return *this;
  if (fd_ >= 0) ::close(fd_);
  fd_ = std::exchange(other.fd_, -1);
  fd_frames_ = other.fd_frames_;
  rx_drops_ = other.rx_drops_;
  std::memcpy(name_, other.name_, sizeof name_);
  std::memcpy(error_, other.error_, sizeof error_);
  counters_ = other.counters_;
  return *this;
}

void SocketCan::set_error(const char* what, int err) {
  std::snprintf(error_, sizeof error_, "socketcan %s: %s: %s", name_, what, std::strerror(err));
}

SendResult SocketCan::send(const CanFrame& frame) {
  if (frame.fd && !fd_frames_) {
    set_error("send: CAN FD frame on a classic socket", EINVAL);
    ++counters_.send_errors;
    return SendResult::kError;
  }
  const int max_len = frame.fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN;
  if (frame.len > max_len) {
    set_error("send: payload too long", EMSGSIZE);
    ++counters_.send_errors;
    return SendResult::kError;
  }
  canfd_frame raw{};
  raw.can_id = frame.id;
  raw.len = frame.len;
  raw.flags = frame.fd ? frame.flags : 0;
  std::memcpy(raw.data, frame.data, frame.len);
  const size_t bytes = frame.fd ? CANFD_MTU : CAN_MTU;  // can_frame is a prefix of canfd_frame
  const ssize_t n = ::send(fd_, &raw, bytes, MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(bytes)) {
    ++counters_.sent;
    return SendResult::kSent;
  }
  if (n < 0 && (errno == ENOBUFS || errno == EAGAIN)) {
    // Queue full: drop. A resend would put a stale setpoint on the wire later.
    ++counters_.dropped;
    return SendResult::kDropped;
  }
  set_error("send", n < 0 ? errno : EIO);
  ++counters_.send_errors;
  return SendResult::kError;
}

ReceiveResult SocketCan::receive(CanFrame* out, ErrorFrameInfo* info, int64_t timeout_ns) {
  if (timeout_ns > 0) {
    pollfd p{fd_, POLLIN, 0};
    const int ms = static_cast<int>((timeout_ns + 999999) / 1000000);
    const int r = ::poll(&p, 1, ms);
    if (r == 0) return ReceiveResult::kEmpty;
    if (r < 0) {
      if (errno == EINTR) return ReceiveResult::kEmpty;  // a signal: let the caller check its flag
      set_error("poll", errno);
      ++counters_.receive_errors;
      return ReceiveResult::kError;
    }
  }
  canfd_frame raw{};
  iovec iov{&raw, sizeof raw};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(uint32_t))];
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
  if (n < 0) {
    if (errno == EAGAIN || errno == EINTR) return ReceiveResult::kEmpty;
    set_error("recvmsg", errno);
    ++counters_.receive_errors;
    return ReceiveResult::kError;
  }
  if (n != CAN_MTU && n != CANFD_MTU) {
    set_error("recvmsg: unexpected frame size", EPROTO);
    ++counters_.receive_errors;
    return ReceiveResult::kError;
  }
  // Map the kernel's CLOCK_REALTIME stamp onto CLOCK_MONOTONIC with the current offset, so the
  // watchdogs are immune to wall-clock steps except during the microseconds of this call.
  const int64_t mono_now = clock_ns(CLOCK_MONOTONIC);
  const int64_t wall_now = clock_ns(CLOCK_REALTIME);
  int64_t wall_rx = wall_now;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SCM_TIMESTAMPNS) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      wall_rx = static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
    } else if (c->cmsg_type == SO_RXQ_OVFL) {
      std::memcpy(&rx_drops_, CMSG_DATA(c), sizeof rx_drops_);
    }
  }
  *out = CanFrame{};
  out->id = raw.can_id;
  out->fd = n == CANFD_MTU;
  out->len = raw.len > (out->fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN) ? 0 : raw.len;
  out->flags = out->fd ? raw.flags : 0;
  std::memcpy(out->data, raw.data, out->len);
  out->wall_ns = wall_rx;
  const int64_t age = wall_now - wall_rx;
  out->mono_ns = mono_now - (age > 0 ? age : 0);
  if (out->error()) {
    ++counters_.error_frames;
    *info = decode_error_frame(*out);
    return ReceiveResult::kBusEvent;
  }
  ++counters_.received;
  return ReceiveResult::kFrame;
}

bool open_buses(const std::vector<std::string>& interfaces, const SocketCanOptions& options,
                std::vector<std::unique_ptr<SocketCan>>* sockets,
                std::vector<CanTransport*>* transports, std::string* error) {
  sockets->clear();
  transports->clear();
  for (const std::string& name : interfaces) {
    SocketCanOptions o = options;
    o.interface = name;
    auto s = SocketCan::open(o, error);
    if (!s) {
      sockets->clear();
      transports->clear();
      return false;
    }
    transports->push_back(s.get());
    sockets->push_back(std::move(s));
  }
  return true;
}

}  // namespace dodont::can
