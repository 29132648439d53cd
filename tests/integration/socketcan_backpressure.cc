// socketcan_backpressure: how a full transmit path and a full receive buffer are reported on real
// SocketCAN, checked in the VM, plus what vcan/vxcan can and cannot do with error frames.
//   socketcan_backpressure VXCAN_A VXCAN_B     (creates its own link bpcan0; the VM: vxcan0 vxcan1)
// vcan has no transmit queue and delivers in the send call, so it never pushes back by itself. A
// netem root qdisc that holds frames stands in for a real controller's stopped queue.
#include <linux/can/error.h>
#include <time.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "can_check.h"
#include "vm/can_netlink.h"

namespace {

using namespace dodont::vmtest;
using dodont::vm::clear_qdisc;
using dodont::vm::create_vcan;
using dodont::vm::release_plug;
using dodont::vm::set_netem;
using dodont::vm::set_plug;

Checks checks("socketcan_backpressure");
constexpr const char kLink[] = "bpcan0";

canfd_frame numbered(uint32_t seq) {
  canfd_frame f = frame(0x100, {});
  f.len = 4;
  std::memcpy(f.data, &seq, sizeof seq);
  return f;
}

// Writes numbered frames until a write fails; the count written and the failing errno.
struct Burst {
  uint32_t written = 0;
  int error = 0;
};
Burst write_until_refused(int fd, uint32_t max_frames, uint32_t first_seq = 0) {
  Burst b;
  while (b.written < max_frames) {
    const canfd_frame f = numbered(first_seq + b.written);
    if (write(fd, &f, CAN_MTU) != CAN_MTU) {
      b.error = errno;
      break;
    }
    ++b.written;
  }
  return b;
}

bool writable_now(int fd, int timeout_ms) {
  pollfd p{fd, POLLOUT, 0};
  return poll(&p, 1, timeout_ms) == 1 && (p.revents & POLLOUT) != 0;
}

int64_t monotonic_ms() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return int64_t{t.tv_sec} * 1000 + t.tv_nsec / 1000000;
}

// The qdisc is full: the write fails with ENOBUFS, the refused frame is never delivered later, and
// poll() still says POLLOUT (it watches the socket buffer, not the queue), so a transport must
// count ENOBUFS and drop or back off on a timer, never spin on poll().
void check_enobufs() {
  constexpr uint32_t kLimit = 8, kDelayUs = 300000;
  checks.check("netem qdisc (300 ms, limit 8) on bpcan0",
               set_netem(kLink, kDelayUs, kLimit).empty());
  Fd tx = open_raw(kLink, false, SOCK_NONBLOCK), rx = open_raw(kLink, false);
  if (!checks.check("non-blocking sender and a receiver bound", tx.ok() && rx.ok())) return;
  const Burst b = write_until_refused(tx.get(), 1000);
  checks.check("write fails with ENOBUFS once the queue is full", b.error == ENOBUFS,
               errno_text(b.error));
  checks.check("exactly the queue limit was accepted before", b.written == kLimit,
               std::to_string(b.written) + " accepted");
  std::printf("info ENOBUFS after %u accepted frames (netem limit %u)\n", b.written, kLimit);
  checks.check("poll() reports POLLOUT although the queue is full", writable_now(tx.get(), 0));
  const canfd_frame again = numbered(999);
  errno = 0;
  checks.check("an immediate retry fails with ENOBUFS again",
               write(tx.get(), &again, CAN_MTU) < 0 && errno == ENOBUFS, errno_text(errno));

  // vcan's local echo happens at write time, so the receiver sees the accepted frames at once.
  std::vector<uint32_t> seqs;
  canfd_frame g{};
  while (recv_within(rx.get(), &g, sizeof g, 200) == CAN_MTU) {
    uint32_t seq = 0;
    std::memcpy(&seq, g.data, sizeof seq);
    seqs.push_back(seq);
  }
  bool in_order = seqs.size() == b.written;
  for (uint32_t i = 0; in_order && i < seqs.size(); ++i) in_order = seqs[i] == i;
  checks.check("receiver got exactly the accepted frames, in order, none of the refused", in_order,
               std::to_string(seqs.size()) + " received");

  // Once netem releases the held frames, writes succeed again.
  std::this_thread::sleep_for(std::chrono::microseconds(kDelayUs + 200000));
  const canfd_frame later = numbered(1000);
  checks.check("write succeeds after the queue drained",
               write(tx.get(), &later, CAN_MTU) == CAN_MTU, errno_text(errno));
}

// Nothing leaves the queue (plug qdisc: a bus where no frame gets out) and the socket's own send
// buffer fills: a non-blocking write fails with EAGAIN, and here poll() does work: POLLOUT stays
// off until the queue moves, then comes back.
void check_eagain() {
  checks.check("plug qdisc (hold everything, 1 MiB) on bpcan0", set_plug(kLink, 1u << 20).empty());
  Fd tx = open_raw(kLink, false, SOCK_NONBLOCK);
  const int tiny = 0;  // the kernel raises it to its minimum (SOCK_MIN_SNDBUF)
  checks.check("non-blocking sender with the smallest SO_SNDBUF",
               tx.ok() && setsockopt(tx.get(), SOL_SOCKET, SO_SNDBUF, &tiny, sizeof tiny) == 0);
  const Burst b = write_until_refused(tx.get(), 10000);
  checks.check("write fails with EAGAIN once the send buffer is full",
               b.error == EAGAIN && b.written > 0 && b.written < 10000,
               errno_text(b.error) + " after " + std::to_string(b.written));
  int sndbuf = 0;
  socklen_t len = sizeof sndbuf;
  getsockopt(tx.get(), SOL_SOCKET, SO_SNDBUF, &sndbuf, &len);
  std::printf("info EAGAIN after %u frames with SO_SNDBUF %d bytes\n", b.written, sndbuf);
  checks.check("poll() gives no POLLOUT while the queue is stuck (200 ms)",
               !writable_now(tx.get(), 200));
  checks.check("plug released", release_plug(kLink).empty());
  const int64_t t0 = monotonic_ms();
  const bool woke = writable_now(tx.get(), 2000);
  checks.check("poll() reports POLLOUT once the queue moves", woke,
               "after " + std::to_string(monotonic_ms() - t0) + " ms");
  const canfd_frame f = numbered(5);
  checks.check("write succeeds after POLLOUT", write(tx.get(), &f, CAN_MTU) == CAN_MTU,
               errno_text(errno));

  // A blocking socket with SO_SNDTIMEO gives the same EAGAIN after its timeout instead of hanging,
  // and MSG_DONTWAIT makes a single send() non-blocking.
  checks.check("fresh plug qdisc on bpcan0",
               clear_qdisc(kLink).empty() && set_plug(kLink, 1u << 20).empty());
  Fd blocking = open_raw(kLink, false);
  const timeval timeout{0, 100000};
  setsockopt(blocking.get(), SOL_SOCKET, SO_SNDBUF, &tiny, sizeof tiny);
  setsockopt(blocking.get(), SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof timeout);
  uint32_t n = 0;
  const canfd_frame h = numbered(6);
  errno = 0;
  while (n < 10000 && send(blocking.get(), &h, CAN_MTU, MSG_DONTWAIT) == CAN_MTU) ++n;
  checks.check("send(MSG_DONTWAIT) on a blocking socket fails with EAGAIN",
               errno == EAGAIN && n > 0 && n < 10000,
               errno_text(errno) + " after " + std::to_string(n));
  const int64_t t1 = monotonic_ms();
  errno = 0;
  const bool timed_out = write(blocking.get(), &h, CAN_MTU) < 0 && errno == EAGAIN;
  const int64_t blocked = monotonic_ms() - t1;
  checks.check("blocking write gives EAGAIN after SO_SNDTIMEO (100 ms)",
               timed_out && blocked >= 90 && blocked < 1000,
               errno_text(errno) + " after " + std::to_string(blocked) + " ms");
  checks.check("qdisc removed from bpcan0", clear_qdisc(kLink).empty());
}

// A reader that falls behind loses frames silently unless SO_RXQ_OVFL is on: then each received
// frame carries the socket's drop count as of its own arrival, so the first frame queued after the
// loss reports it, and received + dropped == sent.
void check_receive_overflow() {
  Fd tx = open_raw(kLink, false), rx = open_raw(kLink, false);
  const int on = 1, small = 0;
  checks.check("receiver with SO_RXQ_OVFL and the smallest SO_RCVBUF",
               tx.ok() && rx.ok() &&
                   setsockopt(rx.get(), SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on) == 0 &&
                   setsockopt(rx.get(), SOL_SOCKET, SO_RCVBUF, &small, sizeof small) == 0);
  constexpr uint32_t kSent = 200;
  for (uint32_t i = 0; i < kSent; ++i) {
    const canfd_frame f = numbered(i);
    if (write(tx.get(), &f, CAN_MTU) != CAN_MTU) break;
  }
  uint32_t received = 0, dropped = 0;
  bool marker_sent = false;
  for (;;) {
    canfd_frame g{};
    iovec iov{&g, sizeof g};
    alignas(cmsghdr) char control[64];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    pollfd p{rx.get(), POLLIN, 0};
    if (poll(&p, 1, 200) != 1 || recvmsg(rx.get(), &msg, 0) != CAN_MTU) {
      if (marker_sent) break;
      // Drained: one more frame, queued after the drops, brings the final count.
      const canfd_frame marker = numbered(kSent);
      marker_sent = write(tx.get(), &marker, CAN_MTU) == CAN_MTU;
      if (!marker_sent) break;
      continue;
    }
    ++received;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL)
        std::memcpy(&dropped, CMSG_DATA(c), 4);
    }
  }
  std::printf("info receive overflow: %u of %u frames received, %u dropped\n", received, kSent + 1,
              dropped);
  checks.check("receive buffer overflowed (frames dropped)", dropped > 0 && received < kSent + 1,
               std::to_string(received) + " received, " + std::to_string(dropped) + " dropped");
  checks.check("received + SO_RXQ_OVFL drop count == frames sent", received + dropped == kSent + 1,
               std::to_string(received) + " + " + std::to_string(dropped));
}

// vcan and vxcan have no CAN controller, so the kernel never raises error frames on them (no
// bus-off, error-passive, ACK or bit errors, no restart-ms). What does work: error frames written
// by a process reach exactly the sockets whose CAN_RAW_ERR_FILTER selects their class, so a
// transport's error-frame decoding can be tested on real sockets with injected frames.
void check_error_frames(const char* ifname, const char* peer) {
  Fd tx = open_raw(ifname, false), all = open_raw(ifname, false), crtl = open_raw(ifname, false);
  Fd none = open_raw(ifname, false), far = open_raw(peer, false);
  const can_err_mask_t every = CAN_ERR_MASK, controller = CAN_ERR_CRTL;
  const bool set =
      tx.ok() && all.ok() && crtl.ok() && none.ok() && far.ok() &&
      setsockopt(all.get(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &every, sizeof every) == 0 &&
      setsockopt(crtl.get(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &controller, sizeof controller) ==
          0 &&
      setsockopt(far.get(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &every, sizeof every) == 0;
  checks.check("CAN_RAW_ERR_FILTER accepted", set);
  canfd_frame bus_off = frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0});
  canfd_frame passive =
      frame(CAN_ERR_FLAG | CAN_ERR_CRTL, {0, CAN_ERR_CRTL_TX_PASSIVE, 0, 0, 0, 0, 0, 0});
  errno = 0;
  checks.check("a process may write an error frame (bus-off)",
               write(tx.get(), &bus_off, CAN_MTU) == CAN_MTU, errno_text(errno));
  checks.check("  delivered to an all-classes error filter", receives(all.get(), bus_off, CAN_MTU));
  checks.check("  not to a controller-only error filter", silent(crtl.get(), 150));
  checks.check("  not to a socket without an error filter", silent(none.get(), 150));
  checks.check("  carried across vxcan to the peer's error filter",
               receives(far.get(), bus_off, CAN_MTU));
  checks.check("controller error frame (tx error-passive) written",
               write(tx.get(), &passive, CAN_MTU) == CAN_MTU);
  checks.check("  delivered to the controller-only filter with its data",
               receives(crtl.get(), passive, CAN_MTU));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: socketcan_backpressure VXCAN_A VXCAN_B\n");
    return 2;
  }
  if (!checks.check("create vcan bpcan0", create_vcan(kLink, CANFD_MTU).empty()))
    return checks.finish();
  check_enobufs();
  check_eagain();
  check_receive_overflow();
  check_error_frames(argv[1], argv[2]);
  return checks.finish();
}
