// canlink: creates the VM's CAN links and netem qdiscs from /init and payload scripts (static
// binary).
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "can_netlink.h"

namespace {

constexpr const char kUsage[] =
    "usage: canlink vcan NAME MTU          create vcan NAME (MTU 72 = CAN FD, 16 = classic), up\n"
    "       canlink vxcan NAME PEER MTU    create the vxcan pair NAME <-> PEER, both up\n"
    "       canlink netem NAME DELAY_US LIMIT   root qdisc: hold frames DELAY_US, queue at most "
    "LIMIT\n"
    "       canlink plug NAME LIMIT_BYTES  root qdisc: hold every frame (16 bytes each) until "
    "release\n"
    "       canlink release NAME           let a plug qdisc pass everything\n"
    "       canlink noqdisc NAME           remove the root qdisc\n"
    "examples: canlink vcan vcan0 72; canlink vxcan vxcan0 vxcan1 72; canlink netem vcan0 200000 "
    "10\n";

// Parses a decimal uint32 or exits with one line naming the argument.
uint32_t number(const char* what, const char* text) {
  char* end = nullptr;
  errno = 0;
  const unsigned long v = std::strtoul(text, &end, 10);
  if (errno != 0 || end == text || *end != '\0' || v > 0xFFFFFFFFul) {
    std::fprintf(stderr, "canlink: %s '%s' is not a number in [0, 4294967295]\n", what, text);
    std::exit(2);
  }
  return static_cast<uint32_t>(v);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace dodont::vm;
  const std::string cmd = argc > 1 ? argv[1] : "";
  std::string error;
  if (cmd == "vcan" && argc == 4) {
    error = create_vcan(argv[2], number("MTU", argv[3]));
  } else if (cmd == "vxcan" && argc == 5) {
    error = create_vxcan(argv[2], argv[3], number("MTU", argv[4]));
  } else if (cmd == "netem" && argc == 5) {
    error = set_netem(argv[2], number("DELAY_US", argv[3]), number("LIMIT", argv[4]));
  } else if (cmd == "plug" && argc == 4) {
    error = set_plug(argv[2], number("LIMIT_BYTES", argv[3]));
  } else if (cmd == "release" && argc == 3) {
    error = release_plug(argv[2]);
  } else if (cmd == "noqdisc" && argc == 3) {
    error = clear_qdisc(argv[2]);
  } else {
    std::fputs(kUsage, stderr);
    return 2;
  }
  if (!error.empty()) {
    std::fprintf(stderr, "canlink: %s\n", error.c_str());
    return 1;
  }
  return 0;
}
