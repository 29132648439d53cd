// socketcan_smoke: SocketCAN behaviour the transport relies on, checked on real vcan/vxcan links in
// the VM: classic and FD frames, MTU rules, own-message echo, filters, receive timestamps, and
// interoperation with can-utils (cansend, candump) as independent encoder and decoder.
//   socketcan_smoke FD_IF CLASSIC_IF VXCAN_A VXCAN_B      (the VM: vcan0 vcan1 vxcan0 vxcan1)
#include <spawn.h>
#include <sys/ioctl.h>
#include <sys/wait.h>
#include <time.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "can_check.h"

extern char** environ;

namespace {

using namespace dodont::vmtest;

Checks checks("socketcan_smoke");

bool send_classic(int fd, const canfd_frame& f) {
  return write(fd, &f, CAN_MTU) == CAN_MTU;
}
bool send_fd(int fd, const canfd_frame& f) {
  return write(fd, &f, CANFD_MTU) == CANFD_MTU;
}

int mtu_of(const char* ifname) {
  Fd s(socket(PF_CAN, SOCK_RAW, CAN_RAW));
  ifreq req{};
  std::snprintf(req.ifr_name, sizeof req.ifr_name, "%s", ifname);
  return s.ok() && ioctl(s.get(), SIOCGIFMTU, &req) == 0 ? req.ifr_mtu : -1;
}

void check_links(const char* fd_if, const char* classic_if) {
  checks.check(std::string(fd_if) + " has the CAN FD MTU 72", mtu_of(fd_if) == CANFD_MTU);
  checks.check(std::string(classic_if) + " has the classic MTU 16", mtu_of(classic_if) == CAN_MTU);
}

void check_classic(const char* ifname) {
  Fd tx = open_raw(ifname, false), rx = open_raw(ifname, false);
  if (!checks.check("two CAN_RAW sockets bound", tx.ok() && rx.ok())) return;
  const canfd_frame std_frame = frame(0x123, {0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88});
  checks.check("classic write returns CAN_MTU", send_classic(tx.get(), std_frame));
  checks.check("classic frame received intact", receives(rx.get(), std_frame, CAN_MTU));
  checks.check("sender does not receive its own frame by default", silent(tx.get(), 100));

  const canfd_frame eff = frame(0x1ABCDE0 | CAN_EFF_FLAG, {1, 2, 3});
  checks.check("29-bit frame sent", send_classic(tx.get(), eff));
  checks.check("29-bit frame received with CAN_EFF_FLAG", receives(rx.get(), eff, CAN_MTU));
  canfd_frame rtr = frame(0x7FF | CAN_RTR_FLAG, {});
  checks.check("RTR frame sent", send_classic(tx.get(), rtr));
  checks.check("RTR frame received with CAN_RTR_FLAG", receives(rx.get(), rtr, CAN_MTU));

  // CAN_RAW_RECV_OWN_MSGS: the transport's tx confirmation; MSG_CONFIRM marks the echo.
  Fd own = open_raw(ifname, false);
  const int on = 1;
  checks.check(
      "CAN_RAW_RECV_OWN_MSGS accepted",
      own.ok() && setsockopt(own.get(), SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &on, sizeof on) == 0);
  const canfd_frame mine = frame(0x42, {0xAA});
  send_classic(own.get(), mine);
  canfd_frame got{};
  iovec iov{&got, sizeof got};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  pollfd p{own.get(), POLLIN, 0};
  const ssize_t n = poll(&p, 1, 1000) == 1 ? recvmsg(own.get(), &msg, 0) : -1;
  checks.check("own frame echoed, flagged MSG_CONFIRM",
               n == CAN_MTU && same_frame(mine, got) && (msg.msg_flags & MSG_CONFIRM) != 0);
  checks.check("other socket's copy is not flagged MSG_CONFIRM", receives(rx.get(), mine, CAN_MTU));
}

void check_fd(const char* fd_if, const char* classic_if) {
  Fd tx = open_raw(fd_if, true), rx = open_raw(fd_if, true), rx_classic = open_raw(fd_if, false);
  if (!checks.check("CAN FD sockets bound", tx.ok() && rx.ok() && rx_classic.ok())) return;
  canfd_frame f{};
  f.can_id = 0x456;
  f.len = CANFD_MAX_DLEN;
  f.flags = CANFD_BRS;
  for (int i = 0; i < CANFD_MAX_DLEN; ++i) f.data[i] = static_cast<uint8_t>(i * 7 + 1);
  checks.check("64-byte FD write returns CANFD_MTU", send_fd(tx.get(), f));
  checks.check("FD frame received intact with BRS",
               receives(rx.get(), f, CANFD_MTU, CANFD_BRS | CANFD_ESI));
  checks.check("classic-only socket does not see the FD frame", silent(rx_classic.get(), 150));
  const canfd_frame classic = frame(0x11, {9, 8});
  checks.check("FD socket writes a classic frame", send_classic(tx.get(), classic));
  checks.check("FD socket reads a classic frame as CAN_MTU bytes",
               receives(rx.get(), classic, CAN_MTU));
  checks.check("classic socket sees the classic frame",
               receives(rx_classic.get(), classic, CAN_MTU));

  Fd nofd = open_raw(classic_if, true);
  errno = 0;
  const bool refused = nofd.ok() && write(nofd.get(), &f, CANFD_MTU) < 0 && errno == EINVAL;
  checks.check("FD frame on a classic-MTU link is refused with EINVAL", refused, errno_text(errno));
}

std::vector<canid_t> ids_received(int fd, int idle_ms) {
  std::vector<canid_t> ids;
  canfd_frame g{};
  while (ids.size() < 16 && recv_within(fd, &g, sizeof g, idle_ms) > 0) ids.push_back(g.can_id);
  return ids;
}

void check_filters(const char* ifname) {
  Fd tx = open_raw(ifname, false), rx = open_raw(ifname, false);
  // 0x200 exactly (standard frames only), and the range 0x300..0x3FF.
  const can_filter two[2] = {{0x200, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG}, {0x300, 0x700}};
  checks.check("CAN_RAW_FILTER with two filters accepted",
               tx.ok() && rx.ok() &&
                   setsockopt(rx.get(), SOL_CAN_RAW, CAN_RAW_FILTER, two, sizeof two) == 0);
  for (canid_t id : {0x100u, 0x200u, 0x201u, 0x3ABu, 0x200u | CAN_EFF_FLAG, 0x7FFu}) {
    send_classic(tx.get(), frame(id, {1}));
  }
  checks.check("filters pass exactly 0x200 and 0x3AB, in order",
               ids_received(rx.get(), 200) == std::vector<canid_t>{0x200, 0x3AB});

  Fd inv = open_raw(ifname, false);
  const can_filter not_100 = {0x100 | CAN_INV_FILTER, CAN_SFF_MASK};
  setsockopt(inv.get(), SOL_CAN_RAW, CAN_RAW_FILTER, &not_100, sizeof not_100);
  send_classic(tx.get(), frame(0x100, {}));
  send_classic(tx.get(), frame(0x101, {}));
  checks.check("inverted filter drops 0x100 and passes 0x101",
               ids_received(inv.get(), 200) == std::vector<canid_t>{0x101});

  Fd none = open_raw(ifname, false);
  setsockopt(none.get(), SOL_CAN_RAW, CAN_RAW_FILTER, nullptr, 0);
  send_classic(tx.get(), frame(0x101, {}));
  checks.check("empty filter list receives nothing", silent(none.get(), 150));
}

int64_t realtime_ns() {
  timespec t{};
  clock_gettime(CLOCK_REALTIME, &t);
  return int64_t{t.tv_sec} * 1000000000 + t.tv_nsec;
}

// Receives one frame with its SO_TIMESTAMPNS / SO_TIMESTAMP control message; -1 when absent.
int64_t receive_stamp_ns(int fd, bool nanoseconds) {
  canfd_frame got{};
  iovec iov{&got, sizeof got};
  alignas(cmsghdr) char control[128];
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  pollfd p{fd, POLLIN, 0};
  if (poll(&p, 1, 1000) != 1 || recvmsg(fd, &msg, 0) < 0) return -1;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (nanoseconds && c->cmsg_type == SCM_TIMESTAMPNS) {
      timespec t{};
      std::memcpy(&t, CMSG_DATA(c), sizeof t);
      return int64_t{t.tv_sec} * 1000000000 + t.tv_nsec;
    }
    if (!nanoseconds && c->cmsg_type == SCM_TIMESTAMP) {
      timeval t{};
      std::memcpy(&t, CMSG_DATA(c), sizeof t);
      return int64_t{t.tv_sec} * 1000000000 + int64_t{t.tv_usec} * 1000;
    }
  }
  return -1;
}

void check_timestamps(const char* ifname) {
  Fd tx = open_raw(ifname, false), ns = open_raw(ifname, false), us = open_raw(ifname, false);
  Fd plain = open_raw(ifname, false);
  const int on = 1;
  checks.check("SO_TIMESTAMPNS and SO_TIMESTAMP accepted",
               tx.ok() && ns.ok() && us.ok() && plain.ok() &&
                   setsockopt(ns.get(), SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) == 0 &&
                   setsockopt(us.get(), SOL_SOCKET, SO_TIMESTAMP, &on, sizeof on) == 0);
  // Two frames 50 ms apart: each stamp lies within its write's wall-clock window, and their
  // difference shows the gap (the guest clock is the emulated RTC: compare only within the guest).
  constexpr int64_t kGapNs = 50'000'000, kSlackNs = 2'000'000;
  const int64_t before1 = realtime_ns();
  send_classic(tx.get(), frame(0x10, {1}));
  const int64_t after1 = realtime_ns();
  std::this_thread::sleep_for(std::chrono::nanoseconds(kGapNs));
  const int64_t before2 = realtime_ns();
  send_classic(tx.get(), frame(0x10, {2}));
  const int64_t after2 = realtime_ns();
  const int64_t t1 = receive_stamp_ns(ns.get(), true), t2 = receive_stamp_ns(ns.get(), true);
  checks.check("SCM_TIMESTAMPNS present on both frames", t1 > 0 && t2 > 0);
  checks.check("timestamp lies within the write's wall-clock window",
               t1 >= before1 - kSlackNs && t1 <= after1 + kSlackNs && t2 >= before2 - kSlackNs &&
                   t2 <= after2 + kSlackNs,
               "t1-before1 " + std::to_string(t1 - before1) + " ns, t2-before2 " +
                   std::to_string(t2 - before2) + " ns");
  checks.check(
      "timestamps differ by the 50 ms gap",
      t2 - t1 >= kGapNs - kSlackNs && t2 - t1 <= before2 - before1 + (after2 - before2) + kSlackNs,
      "difference " + std::to_string(t2 - t1) + " ns");
  const int64_t u1 = receive_stamp_ns(us.get(), false), u2 = receive_stamp_ns(us.get(), false);
  checks.check("SCM_TIMESTAMP (microseconds) agrees with SCM_TIMESTAMPNS",
               u1 > 0 && u2 > 0 && u1 / 1000 == t1 / 1000 && u2 / 1000 == t2 / 1000);
  checks.check("no timestamp without the socket option", receive_stamp_ns(plain.get(), true) == -1);
}

void check_vxcan(const char* a, const char* b) {
  Fd ta = open_raw(a, true), rb = open_raw(b, true), ra = open_raw(a, true);
  if (!checks.check("sockets on both vxcan ends", ta.ok() && rb.ok() && ra.ok())) return;
  canfd_frame f =
      frame(0x321, {0xF0, 0xF1, 0xF2, 0xF3, 0xF4, 0xF5, 0xF6, 0xF7, 0xF8, 0xF9, 0xFA, 0xFB});
  f.flags = CANFD_BRS;
  checks.check("FD frame written on vxcan end A", send_fd(ta.get(), f));
  checks.check("peer end B receives it", receives(rb.get(), f, CANFD_MTU, CANFD_BRS));
  // vxcan has no IFF_ECHO: the CAN core loops the frame back to the other sockets on end A.
  checks.check("another socket on end A sees it (local loopback)",
               receives(ra.get(), f, CANFD_MTU, CANFD_BRS));
  const canfd_frame back = frame(0x55, {5});
  checks.check("classic frame B -> A",
               send_classic(rb.get(), back) && receives(ra.get(), back, CAN_MTU));
}

// ---- interoperation with can-utils --------------------------------------------------------

// Runs argv to completion; its exit status, or -1 when it could not be started.
int run(std::vector<std::string> args, int* stdout_fd = nullptr, pid_t* pid_out = nullptr) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  int pipe_fds[2] = {-1, -1};
  if (stdout_fd) {
    if (pipe(pipe_fds) != 0) return -1;
    posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, pipe_fds[0]);
  }
  pid_t pid = -1;
  const int err = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (stdout_fd) {
    close(pipe_fds[1]);
    *stdout_fd = pipe_fds[0];
  }
  if (err != 0) {
    std::printf("cannot start %s: %s\n", argv[0], std::strerror(err));
    return -1;
  }
  if (pid_out) {
    *pid_out = pid;
    return 0;
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Receive-list entries bound to `ifname`, over all of /proc/net/can/rcvlist_*: a peer has bound
// its socket when the count grows (sleeping instead loses frames under TCG).
int receive_entries(const std::string& ifname) {
  int count = 0;
  for (const char* list : {"all", "fil", "inv", "sff", "eff", "err"}) {
    std::ifstream in(std::string("/proc/net/can/rcvlist_") + list);
    std::string line, dev, id;
    while (std::getline(in, line)) {
      std::istringstream words(line);
      if (words >> dev >> id && dev == ifname &&
          id.find_first_not_of("0123456789abcdefABCDEF") == std::string::npos) {
        ++count;
      }
    }
  }
  return count;
}

std::string read_all(int fd) {
  std::string text;
  char buf[512];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 6000) != 1) break;  // candump's own -T bounds this further
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0) break;
    text.append(buf, static_cast<size_t>(n));
  }
  close(fd);
  return text;
}

// The frame part ("123#DEADBEEF") of each `candump -L` line "(time) iface frame".
std::vector<std::string> logged_frames(const std::string& text, const std::string& ifname) {
  std::vector<std::string> frames;
  std::istringstream lines(text);
  std::string line, stamp, dev, f;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    if (words >> stamp >> dev >> f && dev == ifname) frames.push_back(f);
  }
  return frames;
}

void check_can_utils(const char* ifname) {
  // cansend encodes, we decode: classic, 29-bit, RTR and FD with BRS.
  {
    Fd rx = open_raw(ifname, true);
    canfd_frame fd_frame{};
    fd_frame.can_id = 0x456;
    fd_frame.len = 12;
    fd_frame.flags = CANFD_BRS;
    for (uint8_t i = 0; i < 12; ++i) fd_frame.data[i] = static_cast<uint8_t>(0xA0 + i);
    checks.check("cansend 123#DEADBEEF", run({"cansend", ifname, "123#DEADBEEF"}) == 0);
    checks.check("  received as 0x123 [4] de ad be ef",
                 receives(rx.get(), frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF}), CAN_MTU));
    checks.check("cansend 1ABCDE00#0102", run({"cansend", ifname, "1ABCDE00#0102"}) == 0);
    checks.check("  received as 29-bit 0x1ABCDE00 [2]",
                 receives(rx.get(), frame(0x1ABCDE00 | CAN_EFF_FLAG, {1, 2}), CAN_MTU));
    checks.check("cansend 7FF#R", run({"cansend", ifname, "7FF#R"}) == 0);
    checks.check("  received as RTR 0x7FF",
                 receives(rx.get(), frame(0x7FF | CAN_RTR_FLAG, {}), CAN_MTU));
    checks.check("cansend 456##1A0A1A2A3A4A5A6A7A8A9AAAB",
                 run({"cansend", ifname, "456##1A0A1A2A3A4A5A6A7A8A9AAAB"}) == 0);
    checks.check("  received as FD 0x456 [12] with BRS",
                 receives(rx.get(), fd_frame, CANFD_MTU, CANFD_BRS | CANFD_ESI));
  }
  // We encode, candump decodes; its filter drops 0x124 exactly like CAN_RAW_FILTER would.
  const int bound_before = receive_entries(ifname);
  int out_fd = -1;
  pid_t pid = -1;
  const std::string spec = std::string(ifname) + ",123:7FF,456:7FF";
  if (!checks.check("candump started",
                    run({"candump", "-L", "-n", "3", "-T", "5000", spec}, &out_fd, &pid) == 0)) {
    return;
  }
  bool bound = false;
  for (int i = 0; i < 100 && !bound; ++i) {
    bound = receive_entries(ifname) > bound_before;
    if (!bound) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  checks.check("candump bound its filters", bound);
  Fd tx = open_raw(ifname, true);
  canfd_frame fd_frame = frame(0x456, {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12});
  fd_frame.flags = CANFD_BRS;
  send_classic(tx.get(), frame(0x123, {0xCA, 0xFE}));
  send_classic(tx.get(), frame(0x124, {0x99}));
  send_fd(tx.get(), fd_frame);
  send_classic(tx.get(), frame(0x123 | CAN_RTR_FLAG, {}));
  const std::vector<std::string> got = logged_frames(read_all(out_fd), ifname);
  int status = 0;
  waitpid(pid, &status, 0);
  checks.check("candump exited 0 after 3 frames", WIFEXITED(status) && WEXITSTATUS(status) == 0);
  // The kernel sets CANFD_FDF (4) on FD frames it delivers: BRS (1) is logged as flags 5.
  const bool fd_ok = got.size() == 3 && (got[1] == "456##10102030405060708090A0B0C" ||
                                         got[1] == "456##50102030405060708090A0B0C");
  std::string joined;
  for (const auto& g : got) joined += g + " ";
  checks.check("candump logged 123#CAFE, 456##<BRS>0102..0C, 123#R and not 0x124",
               fd_ok && got[0] == "123#CAFE" && got[2] == "123#R", "logged: " + joined);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: socketcan_smoke FD_IF CLASSIC_IF VXCAN_A VXCAN_B\n");
    return 2;
  }
  check_links(argv[1], argv[2]);
  check_classic(argv[1]);
  check_fd(argv[1], argv[2]);
  check_filters(argv[1]);
  check_timestamps(argv[1]);
  check_vxcan(argv[3], argv[4]);
  check_can_utils(argv[1]);
  return checks.finish();
}
