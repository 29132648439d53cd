// rtnetlink requests for the VM harness: vcan and vxcan links, netem root qdiscs (see
// can_netlink.h).
#include "can_netlink.h"

// <net/if.h> before the linux/ headers: their libc-compat guard then skips the clashing
// definitions.
#include <net/if.h>

#include <linux/can/vxcan.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/pkt_sched.h>
#include <linux/rtnetlink.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace dodont::vm {
namespace {

// One request in a fixed buffer: a vxcan pair with names and MTUs needs under 200 bytes.
class Request {
 public:
  Request(uint16_t type, uint16_t flags, const void* header, size_t header_bytes) {
    hdr()->nlmsg_type = type;
    hdr()->nlmsg_flags = static_cast<uint16_t>(NLM_F_REQUEST | NLM_F_ACK | flags);
    hdr()->nlmsg_len = static_cast<uint32_t>(NLMSG_LENGTH(header_bytes));
    std::memcpy(NLMSG_DATA(hdr()), header, header_bytes);
  }

  // Appends attribute `type` with `bytes` of payload; returns its offset for end_nest().
  size_t put(uint16_t type, const void* data, size_t bytes) {
    const size_t at = NLMSG_ALIGN(hdr()->nlmsg_len);
    if (at + RTA_SPACE(bytes) > sizeof buf_) {
      overflow_ = true;
      return at;
    }
    auto* a = reinterpret_cast<rtattr*>(buf_ + at);
    a->rta_type = type;
    a->rta_len = static_cast<uint16_t>(RTA_LENGTH(bytes));
    if (bytes) std::memcpy(RTA_DATA(a), data, bytes);
    hdr()->nlmsg_len = static_cast<uint32_t>(at + RTA_ALIGN(a->rta_len));
    return at;
  }
  size_t put_string(uint16_t type, const std::string& s) {
    return put(type, s.c_str(), s.size() + 1);
  }
  size_t put_u32(uint16_t type, uint32_t v) { return put(type, &v, sizeof v); }

  // Raw bytes inside an attribute (the peer's ifinfomsg in VXCAN_INFO_PEER is not an attribute).
  void put_raw(const void* data, size_t bytes) {
    const size_t at = NLMSG_ALIGN(hdr()->nlmsg_len);
    if (at + NLMSG_ALIGN(bytes) > sizeof buf_) {
      overflow_ = true;
      return;
    }
    std::memcpy(buf_ + at, data, bytes);
    hdr()->nlmsg_len = static_cast<uint32_t>(at + NLMSG_ALIGN(bytes));
  }

  // Closes a nest opened with put(type, nullptr, 0): its length covers everything appended since.
  void end_nest(size_t at) {
    reinterpret_cast<rtattr*>(buf_ + at)->rta_len = static_cast<uint16_t>(hdr()->nlmsg_len - at);
  }

  // Sends the request and waits for the kernel's acknowledgement.
  std::string send(const std::string& what) {
    if (overflow_) return what + ": netlink request too long";
    const int fd = socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_ROUTE);
    if (fd < 0) return what + ": socket(AF_NETLINK): " + std::strerror(errno);
    sockaddr_nl kernel{};
    kernel.nl_family = AF_NETLINK;
    std::string result;
    if (sendto(fd, buf_, hdr()->nlmsg_len, 0, reinterpret_cast<sockaddr*>(&kernel), sizeof kernel) <
        0) {
      result = what + ": sendto(netlink): " + std::strerror(errno);
    } else {
      alignas(nlmsghdr) char reply[1024];
      const ssize_t n = recv(fd, reply, sizeof reply, 0);
      const auto* r = reinterpret_cast<const nlmsghdr*>(reply);
      if (n < 0) {
        result = what + ": recv(netlink): " + std::strerror(errno);
      } else if (static_cast<size_t>(n) < NLMSG_LENGTH(sizeof(nlmsgerr)) ||
                 r->nlmsg_type != NLMSG_ERROR) {
        result = what + ": unexpected netlink reply";
      } else if (const int err = static_cast<const nlmsgerr*>(NLMSG_DATA(r))->error; err != 0) {
        result = what + ": " + std::strerror(-err);
      }
    }
    close(fd);
    return result;
  }

 private:
  nlmsghdr* hdr() { return reinterpret_cast<nlmsghdr*>(buf_); }

  alignas(nlmsghdr) char buf_[512] = {};
  bool overflow_ = false;
};

ifinfomsg link_header() {
  ifinfomsg ifi{};
  ifi.ifi_family = AF_UNSPEC;
  return ifi;
}

std::string set_up(const std::string& name) {
  ifinfomsg ifi = link_header();
  ifi.ifi_flags = IFF_UP;
  ifi.ifi_change = IFF_UP;
  Request req(RTM_NEWLINK, 0, &ifi, sizeof ifi);
  req.put_string(IFLA_IFNAME, name);
  return req.send("set " + name + " up");
}

std::string qdisc_request(const std::string& name, uint16_t type, uint16_t flags, const char* kind,
                          const void* options, size_t option_bytes) {
  const unsigned index = if_nametoindex(name.c_str());
  if (index == 0) return "qdisc on " + name + ": no such interface";
  tcmsg tc{};
  tc.tcm_family = AF_UNSPEC;
  tc.tcm_ifindex = static_cast<int>(index);
  tc.tcm_parent = TC_H_ROOT;
  Request req(type, flags, &tc, sizeof tc);
  if (kind) req.put(TCA_KIND, kind, std::strlen(kind) + 1);
  if (options) req.put(TCA_OPTIONS, options, option_bytes);
  return req.send(std::string(kind ? kind : "qdisc") + " on " + name);
}

}  // namespace

std::string create_vcan(const std::string& name, uint32_t mtu) {
  ifinfomsg ifi = link_header();
  Request req(RTM_NEWLINK, NLM_F_CREATE | NLM_F_EXCL, &ifi, sizeof ifi);
  req.put_string(IFLA_IFNAME, name);
  req.put_u32(IFLA_MTU, mtu);
  const size_t info = req.put(IFLA_LINKINFO, nullptr, 0);
  req.put(IFLA_INFO_KIND, "vcan", 4);
  req.end_nest(info);
  if (std::string e = req.send("create vcan " + name); !e.empty()) return e;
  return set_up(name);
}

std::string create_vxcan(const std::string& a, const std::string& b, uint32_t mtu) {
  ifinfomsg ifi = link_header();
  Request req(RTM_NEWLINK, NLM_F_CREATE | NLM_F_EXCL, &ifi, sizeof ifi);
  req.put_string(IFLA_IFNAME, a);
  req.put_u32(IFLA_MTU, mtu);
  const size_t info = req.put(IFLA_LINKINFO, nullptr, 0);
  req.put(IFLA_INFO_KIND, "vxcan", 5);
  const size_t data = req.put(IFLA_INFO_DATA, nullptr, 0);
  const size_t peer = req.put(VXCAN_INFO_PEER, nullptr, 0);
  const ifinfomsg peer_ifi = link_header();
  req.put_raw(&peer_ifi, sizeof peer_ifi);
  req.put_string(IFLA_IFNAME, b);
  req.put_u32(IFLA_MTU, mtu);
  req.end_nest(peer);
  req.end_nest(data);
  req.end_nest(info);
  if (std::string e = req.send("create vxcan " + a + "/" + b); !e.empty()) return e;
  if (std::string e = set_up(a); !e.empty()) return e;
  return set_up(b);
}

std::string set_netem(const std::string& name, uint32_t delay_us, uint32_t limit) {
  tc_netem_qopt q{};
  // netem takes its base latency in psched ticks of 64 ns (PSCHED_SHIFT 6,
  // include/net/pkt_sched.h).
  q.latency = static_cast<uint32_t>((static_cast<uint64_t>(delay_us) * 1000u) >> 6);
  q.limit = limit;
  return qdisc_request(name, RTM_NEWQDISC, NLM_F_CREATE | NLM_F_REPLACE, "netem", &q, sizeof q);
}

std::string set_plug(const std::string& name, uint32_t limit_bytes) {
  tc_plug_qopt q{};
  q.action = TCQ_PLUG_BUFFER;
  q.limit = limit_bytes;
  return qdisc_request(name, RTM_NEWQDISC, NLM_F_CREATE | NLM_F_REPLACE, "plug", &q, sizeof q);
}

std::string release_plug(const std::string& name) {
  tc_plug_qopt q{};
  q.action = TCQ_PLUG_RELEASE_INDEFINITE;
  // Same kind with CREATE|REPLACE changes the existing root qdisc instead of replacing it.
  return qdisc_request(name, RTM_NEWQDISC, NLM_F_CREATE | NLM_F_REPLACE, "plug", &q, sizeof q);
}

std::string clear_qdisc(const std::string& name) {
  return qdisc_request(name, RTM_DELQDISC, 0, nullptr, nullptr, 0);
}

}  // namespace dodont::vm
