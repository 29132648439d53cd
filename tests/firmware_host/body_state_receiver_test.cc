// The host's receiving rules of models/BODY_STATE.md §7: every fault class, counter wrap, lost
// samples, frame order, staleness and the latch.
#include "protocol/body_state/receiver.h"

#include <gtest/gtest.h>

#include <functional>

namespace dodont::body_state {
namespace {

constexpr int64_t kMs = 1000000;

struct Node {
  Layout layout;
  Receiver rx;
  int64_t t = 100 * kMs;
  explicit Node(Transport tr = Transport::kClassic, int max_delta = 2) {
    layout.transport = tr;
    layout.base_id = 0x100;
    layout.data_id = 0x0D00;
    layout.field_count = 8;  // classic: 3 frames, the last with one zero pad field
    rx.configure(layout, max_delta, 6 * kMs);
  }
  Sample sample(uint8_t counter) const {
    Sample s;
    s.counter = counter;
    for (int i = 0; i < 8; ++i) s.value[i] = static_cast<int16_t>(counter * 10 + i);
    return s;
  }
  // Sends a sample's frames (order: frame indices; edit may change them first); returns the
  // result of the last frame handled.
  FrameResult send(const Sample& s, std::vector<int> order = {},
                   const std::function<void(can::CanFrame*)>& edit = {}) {
    can::CanFrame f[kMaxClassicFrames];
    const int n = pack(layout, s, f);
    if (edit) edit(f);
    if (order.empty()) {
      for (int k = 0; k < n; ++k) order.push_back(k);
    }
    FrameResult r = FrameResult::kNotOurs;
    for (int k : order) r = rx.handle(f[k], t);
    return r;
  }
};

TEST(BodyStateReceiver, AcceptsSamplesInAnyFrameOrderAndWraps) {
  Node n;
  EXPECT_EQ(n.rx.health(n.t), Fault::kMissing);
  EXPECT_EQ(n.send(n.sample(12)), FrameResult::kSample);  // the first: any counter
  EXPECT_EQ(n.rx.latest().value[7], 127);
  EXPECT_EQ(n.rx.latest().counter, 12);
  EXPECT_EQ(n.send(n.sample(13), {2, 0, 1}), FrameResult::kSample);
  EXPECT_EQ(n.send(n.sample(14)), FrameResult::kSample);
  EXPECT_EQ(n.send(n.sample(0)), FrameResult::kSample);  // 14 -> 0: one step
  can::CanFrame f[3];
  pack(n.layout, n.sample(1), f);
  EXPECT_EQ(n.rx.handle(f[0], n.t), FrameResult::kPart);
  EXPECT_EQ(n.rx.handle(f[1], n.t), FrameResult::kPart);
  EXPECT_EQ(n.rx.latest().counter, 0);  // not before the last frame
  EXPECT_EQ(n.rx.handle(f[2], n.t), FrameResult::kSample);
  EXPECT_EQ(n.rx.counters().samples, 5u);
  EXPECT_EQ(n.rx.counters().frames, 15u);
  EXPECT_EQ(n.rx.counters().lost, 0u);
  EXPECT_EQ(n.rx.health(n.t), Fault::kNone);
  // Other ids are not the receiver's business.
  can::CanFrame other;
  other.id = 0x103;
  other.len = 8;
  EXPECT_EQ(n.rx.handle(other, n.t), FrameResult::kNotOurs);
  other.id = 0x000;
  EXPECT_EQ(n.rx.handle(other, n.t), FrameResult::kNotOurs);
}

TEST(BodyStateReceiver, LostSamplesWithinMaxDeltaAreCountedNotFaults) {
  Node n(Transport::kClassic, 2);
  n.send(n.sample(3));
  EXPECT_EQ(n.send(n.sample(5)), FrameResult::kSample);  // one lost
  EXPECT_EQ(n.rx.counters().lost, 1u);
  EXPECT_EQ(n.rx.health(n.t), Fault::kNone);
  EXPECT_EQ(n.send(n.sample(8)), FrameResult::kFault);  // two lost: more than max_delta 2
  EXPECT_EQ(n.rx.latched(), Fault::kOutOfOrder);
  EXPECT_EQ(n.rx.latest().counter, 5);  // not accepted
  // The receiver follows the new sequence, but the fault stays until cleared.
  EXPECT_EQ(n.send(n.sample(9)), FrameResult::kSample);
  EXPECT_EQ(n.rx.health(n.t), Fault::kOutOfOrder);
  n.rx.clear_fault();
  EXPECT_EQ(n.rx.health(n.t), Fault::kNone);
  Node strict(Transport::kClassic, 1);
  strict.send(strict.sample(3));
  EXPECT_EQ(strict.send(strict.sample(5)), FrameResult::kFault);
  EXPECT_EQ(strict.rx.latched(), Fault::kOutOfOrder);
}

TEST(BodyStateReceiver, EveryFaultClassIsDetected) {
  struct Case {
    const char* name;
    std::function<FrameResult(Node&)> inject;
    Fault fault;
    std::function<uint64_t(const ReceiverCounters&)> count;
  };
  const auto recrc = [](const Layout& l, can::CanFrame* f, int k) {
    f[k].data[0] = crc8_p01(frame_data_id(l, k), &f[k].data[1], 7);
  };
  const std::vector<Case> cases = {
      {"repeated", [](Node& n) { return n.send(n.sample(4)); }, Fault::kRepeated,
       [](const ReceiverCounters& c) { return c.repeated; }},
      {"backwards", [](Node& n) { return n.send(n.sample(3)); }, Fault::kOutOfOrder,
       [](const ReceiverCounters& c) { return c.out_of_order; }},
      {"torn",
       [&](Node& n) {
         return n.send(n.sample(5), {}, [&](can::CanFrame* f) {
           f[2].data[1] = 0x26;  // frame 2 claims counter 6
           recrc(n.layout, f, 2);
         });
       },
       Fault::kTorn, [](const ReceiverCounters& c) { return c.torn; }},
      {"one frame twice",
       [](Node& n) {
         return n.send(n.sample(5), {0, 1, 1});
       },
       Fault::kTorn, [](const ReceiverCounters& c) { return c.torn; }},
      {"crc",
       [](Node& n) {
         return n.send(n.sample(5), {}, [](can::CanFrame* f) { f[1].data[3] ^= 0x80; });
       },
       Fault::kCrc, [](const ReceiverCounters& c) { return c.crc; }},
      {"length",
       [](Node& n) { return n.send(n.sample(5), {}, [](can::CanFrame* f) { f[2].len = 4; }); },
       Fault::kLength, [](const ReceiverCounters& c) { return c.length; }},
      {"counter 15",
       [&](Node& n) {
         return n.send(n.sample(5), {}, [&](can::CanFrame* f) {
           f[0].data[1] = 0x0F;
           recrc(n.layout, f, 0);
         });
       },
       Fault::kCounter, [](const ReceiverCounters& c) { return c.counter; }},
      {"index",
       [&](Node& n) {
         return n.send(n.sample(5), {}, [&](can::CanFrame* f) {
           f[1].data[1] = 0x25;
           recrc(n.layout, f, 1);
         });
       },
       Fault::kIndex, [](const ReceiverCounters& c) { return c.index; }},
      {"padding",
       [&](Node& n) {
         return n.send(n.sample(5), {}, [&](can::CanFrame* f) {
           f[2].data[7] = 1;
           recrc(n.layout, f, 2);
         });
       },
       Fault::kPadding, [](const ReceiverCounters& c) { return c.padding; }},
      {"no estimate",
       [](Node& n) {
         Sample s = n.sample(5);
         s.value[6] = kInvalidValue;
         return n.send(s);
       },
       Fault::kNoEstimate, [](const ReceiverCounters& c) { return c.no_estimate; }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    Node n;
    ASSERT_EQ(n.send(n.sample(4)), FrameResult::kSample);
    const Sample before = n.rx.latest();
    c.inject(n);
    EXPECT_EQ(n.rx.latched(), c.fault);
    EXPECT_EQ(n.rx.health(n.t), c.fault);
    EXPECT_EQ(c.count(n.rx.counters()), 1u);
    EXPECT_EQ(n.rx.counters().faults(), 1u);
    EXPECT_EQ(n.rx.counters().samples, 1u);  // nothing of the bad sample was accepted
    EXPECT_EQ(n.rx.latest().value, before.value);
  }
}

TEST(BodyStateReceiver, StaleAfterTheTimeout) {
  Node n;
  n.send(n.sample(0));
  n.t += 6 * kMs;
  EXPECT_EQ(n.rx.health(n.t), Fault::kNone);  // exactly the timeout: still fresh
  EXPECT_EQ(n.rx.health(n.t + 1), Fault::kStale);
  n.send(n.sample(1));  // in time
  EXPECT_EQ(n.rx.health(n.t), Fault::kNone);
  // A sample after a longer silence: the silence is latched as stale even if nobody polled
  // during it, and the counter is not compared across it (16 samples later it reads 2 again).
  n.t += 6 * kMs + 1;
  EXPECT_EQ(n.send(n.sample(2)), FrameResult::kFault);
  EXPECT_EQ(n.rx.latched(), Fault::kStale);
  EXPECT_EQ(n.rx.counters().gaps, 1u);
  EXPECT_EQ(n.rx.latest().counter, 2);  // taken: fresh data, new sequence
  n.rx.clear_fault();
  EXPECT_EQ(n.rx.health(n.t), Fault::kNone);
  EXPECT_EQ(n.send(n.sample(3)), FrameResult::kSample);
  n.rx.reset();
  EXPECT_EQ(n.rx.health(n.t), Fault::kMissing);
  EXPECT_EQ(n.rx.counters().samples, 0u);
}

TEST(BodyStateReceiver, FdSample) {
  Node n(Transport::kFd);
  EXPECT_EQ(n.send(n.sample(7)), FrameResult::kSample);
  EXPECT_EQ(n.rx.latest().value[7], 77);
  EXPECT_EQ(n.send(n.sample(7)), FrameResult::kFault);
  EXPECT_EQ(n.rx.latched(), Fault::kRepeated);
}

}  // namespace
}  // namespace dodont::body_state
