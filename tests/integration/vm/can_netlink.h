// Creates SocketCAN virtual links (vcan, vxcan pairs) and netem qdiscs through rtnetlink, for the
// VM harness, whose busybox `ip` cannot name a vxcan peer and whose busybox `tc` cannot configure
// netem.
#pragma once

#include <cstdint>
#include <string>

namespace dodont::vm {

// Each call returns "" on success, else one line naming the link and strerror of the kernel's
// answer.

// A vcan link `name` with the given MTU (72 = CAN FD capable, 16 = classic only), set up.
std::string create_vcan(const std::string& name, uint32_t mtu);

// A vxcan pair `a` <-> `b`, both ends with `mtu`, both set up. The pair is created down and set up
// afterwards: an end created with IFF_UP fails with ENOTCONN because its peer is not linked yet.
std::string create_vxcan(const std::string& a, const std::string& b, uint32_t mtu);

// Replaces the root qdisc of `name` by netem holding every frame for `delay_us` and dropping new
// frames once `limit` are queued. A full qdisc is what a real CAN driver's stopped tx queue looks
// like to the sender: the write fails with ENOBUFS (dev_queue_xmit answers NET_XMIT_DROP).
std::string set_netem(const std::string& name, uint32_t delay_us, uint32_t limit);

// Replaces the root qdisc of `name` by plug, which holds every frame until release_plug() and drops
// new ones beyond `limit_bytes` of queued frames (16 bytes per classic frame). Unlike netem it
// keeps the held frames charged to the sender's socket, so a small SO_SNDBUF fills and writes get
// EAGAIN: a bus on which nothing can be transmitted (no ACK, bus-off) as seen from a real driver's
// queue.
std::string set_plug(const std::string& name, uint32_t limit_bytes);

// Lets a plug qdisc on `name` pass every held and future frame.
std::string release_plug(const std::string& name);

// Removes the root qdisc of `name` (back to the default noqueue of a virtual CAN link).
std::string clear_qdisc(const std::string& name);

}  // namespace dodont::vm
