// CAN transports: error-frame decoding (crafted frames, as SocketCAN delivers them), the
// in-process bus, and SocketCAN's one-line error when the device or the CAN stack is missing.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "can/can_frame.h"
#include "can/inproc_bus.h"
#include "can/socketcan.h"

namespace dodont::can {
namespace {

CanFrame error_frame(uint32_t cls, std::initializer_list<uint8_t> data) {
  CanFrame f;
  f.id = kErrFlag | cls;
  f.len = 8;
  int i = 0;
  for (uint8_t b : data) f.data[i++] = b;
  return f;
}

TEST(ErrorFrame, DecodesBusStates) {
  EXPECT_EQ(decode_error_frame(error_frame(0x40, {})).events, kEventBusOff);
  EXPECT_EQ(decode_error_frame(error_frame(0x100, {})).events, kEventRestarted);
  EXPECT_EQ(decode_error_frame(error_frame(0x04, {0, 0x10})).events, kEventErrorPassive);  // RX
  EXPECT_EQ(decode_error_frame(error_frame(0x04, {0, 0x20})).events, kEventErrorPassive);  // TX
  EXPECT_EQ(decode_error_frame(error_frame(0x04, {0, 0x08})).events, kEventErrorWarning);
  EXPECT_EQ(decode_error_frame(error_frame(0x04, {0, 0x40})).events, kEventErrorActive);
  EXPECT_EQ(decode_error_frame(error_frame(0x04, {0, 0x01})).events, kEventOverflow);
  EXPECT_EQ(decode_error_frame(error_frame(0x20, {})).events, kEventNoAck);
  EXPECT_EQ(decode_error_frame(error_frame(0x01, {})).events, kEventTxTimeout);
  // canerrsim-style combination: bus-off with counters.
  const ErrorFrameInfo i =
      decode_error_frame(error_frame(0x40 | 0x200, {0, 0, 0, 0, 0, 0, 248, 7}));
  EXPECT_EQ(i.events, kEventBusOff);
  EXPECT_TRUE(i.has_counters);
  EXPECT_EQ(i.tx_errors, 248);
  EXPECT_EQ(i.rx_errors, 7);
  CanFrame data;
  data.id = 0x40;  // a data frame with the same bits is not an error frame
  EXPECT_EQ(decode_error_frame(data).events, kEventNone);
  EXPECT_STREQ(bus_event_name(kEventBusOff), "bus-off");
}

TEST(InprocBus, DeliversToOthersWithTimestampsAndCountsDrops) {
  InprocBus bus("inproc0");
  InprocPort* a = bus.add_port("a", 2);
  InprocPort* b = bus.add_port("b", 2);
  bus.set_time_ns(5000);
  CanFrame f;
  f.id = 0x10;
  f.len = 1;
  EXPECT_EQ(a->send(f), SendResult::kSent);
  EXPECT_EQ(a->pending(), 0u);  // never to itself
  CanFrame got;
  ErrorFrameInfo info;
  ASSERT_EQ(b->receive(&got, &info, 0), ReceiveResult::kFrame);
  EXPECT_EQ(got.mono_ns, 5000);
  EXPECT_EQ(got.wall_ns, 5000 + InprocBus::kWallEpochNs);
  EXPECT_EQ(b->receive(&got, &info, 0), ReceiveResult::kEmpty);
  // Bounded queue: the third undrained frame is lost and counted.
  for (int k = 0; k < 3; ++k) a->send(f);
  EXPECT_EQ(b->pending(), 2u);
  EXPECT_EQ(b->overflowed(), 1u);
  // ENOBUFS emulation: dropped, counted, nothing on the bus.
  a->drop_next_sends(2);
  EXPECT_EQ(a->send(f), SendResult::kDropped);
  EXPECT_EQ(a->send(f), SendResult::kDropped);
  EXPECT_EQ(a->counters().dropped, 2u);
  EXPECT_EQ(a->counters().sent, 4u);
  a->fail_sends(true);
  EXPECT_EQ(a->send(f), SendResult::kError);
  EXPECT_NE(std::string(a->last_error()).find("inproc a"), std::string::npos);
  // Error frames reach every port decoded.
  while (b->pending() > 0) b->receive(&got, &info, 0);
  const uint8_t d[8] = {};
  bus.inject_error_frame(0x40, d);
  ASSERT_EQ(b->receive(&got, &info, 0), ReceiveResult::kBusEvent);
  EXPECT_EQ(info.events, kEventBusOff);
  EXPECT_EQ(b->counters().error_frames, 1u);
}

TEST(SocketCan, MissingDeviceGivesOneClearError) {
  SocketCanOptions o;
  o.interface = "dodontnope0";
  std::string error;
  auto s = SocketCan::open(o, &error);
  EXPECT_EQ(s, nullptr);
  // Either the kernel has no CAN (this build machine) or the device does not exist (the VM).
  EXPECT_EQ(error.rfind("socketcan dodontnope0: ", 0), 0u) << error;
  const bool no_can = error.find("Address family not supported") != std::string::npos;
  const bool no_dev = error.find("No such device") != std::string::npos;
  EXPECT_TRUE(no_can || no_dev) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);
}

// The shared opener of dodont-bridge, dodont-run and dodont-simbus: the first bad interface is
// named, and nothing stays open.
TEST(SocketCan, OpenBusesNamesTheFailingInterface) {
  std::vector<std::unique_ptr<SocketCan>> sockets;
  std::vector<CanTransport*> transports;
  std::string error;
  SocketCanOptions o;
  o.interface = "ignored";
  EXPECT_FALSE(open_buses({"dodontnope0", "dodontnope1"}, o, &sockets, &transports, &error));
  EXPECT_EQ(error.rfind("socketcan dodontnope0: ", 0), 0u) << error;
  EXPECT_TRUE(sockets.empty());
  EXPECT_TRUE(transports.empty());
  EXPECT_FALSE(open_buses({"", "dodontnope1"}, o, &sockets, &transports, &error));
  EXPECT_NE(error.find("interface name"), std::string::npos) << error;
}

TEST(SocketCan, RejectsBadInterfaceNames) {
  SocketCanOptions o;
  std::string error;
  o.interface = "";
  EXPECT_EQ(SocketCan::open(o, &error), nullptr);
  EXPECT_NE(error.find("interface name"), std::string::npos);
  o.interface = "a_very_long_interface_name";
  EXPECT_EQ(SocketCan::open(o, &error), nullptr);
  EXPECT_NE(error.find("1..15 characters"), std::string::npos) << error;
}

TEST(SocketCan, ExactFilterMatchesOnlyThatStandardId) {
  const CanFilter f = exact_sff_filter(0x000);
  EXPECT_EQ(f.id, 0u);
  EXPECT_EQ(f.mask, kEffFlag | kRtrFlag | kSffMask);
  const auto passes = [&](uint32_t id) { return (id & f.mask) == (f.id & f.mask); };
  EXPECT_TRUE(passes(0x000));
  EXPECT_FALSE(passes(0x001));
  EXPECT_FALSE(passes(kEffFlag | 0x800));  // extended id with the same low bits
  EXPECT_FALSE(passes(kRtrFlag));
}

}  // namespace
}  // namespace dodont::can
