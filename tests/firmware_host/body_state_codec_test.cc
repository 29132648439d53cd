// Test vectors of models/BODY_STATE.md, byte by byte, and every frame check of the codec.
#include "protocol/body_state/codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

namespace dodont::body_state {
namespace {

std::vector<uint8_t> bytes(const can::CanFrame& f) {
  return {f.data, f.data + f.len};
}

// The spec's cheetah sample (BODY_STATE.md §6): six fields, ranges 200 m, 4 m, 50 rad, 30 m/s,
// 10 m/s, 60 rad/s; values 1.5 m, -0.0512 m, 0.3 rad, 2.25 m/s, -0.4 m/s, -3 rad/s.
constexpr double kRange[6] = {200, 4, 50, 30, 10, 60};
constexpr double kValue[6] = {1.5, -0.0512, 0.3, 2.25, -0.4, -3.0};

Layout cheetah(Transport t) {
  Layout l;
  l.transport = t;
  l.base_id = 0x100;
  l.data_id = 0x0D00;
  l.field_count = 6;
  return l;
}

Sample cheetah_sample(uint8_t counter) {
  Sample s;
  s.counter = counter;
  for (int i = 0; i < 6; ++i) s.value[i] = to_raw(kValue[i], kRange[i]);
  return s;
}

TEST(BodyStateCrc, CheckValues) {
  const uint8_t digits[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  // AUTOSAR Crc_CalculateCRC8 (SAE J1850: start 0xFF, final XOR 0xFF) and its library vectors.
  EXPECT_EQ(crc8_sae_j1850(digits, 9, 0xFF) ^ 0xFF, 0x4B);
  const uint8_t zeros[4] = {0, 0, 0, 0};
  EXPECT_EQ(crc8_sae_j1850(zeros, 4, 0xFF) ^ 0xFF, 0x59);
  const uint8_t v2[3] = {0xF2, 0x01, 0x83};
  EXPECT_EQ(crc8_sae_j1850(v2, 3, 0xFF) ^ 0xFF, 0x37);
  const uint8_t ones[4] = {0xFF, 0xFF, 0xFF, 0xFF};
  EXPECT_EQ(crc8_sae_j1850(ones, 4, 0xFF) ^ 0xFF, 0x74);
  // E2E P01 uses start and final XOR 0x00.
  EXPECT_EQ(crc8_sae_j1850(digits, 9, 0x00), 0x37);
}

TEST(BodyStateCrc, P01DataIdFirst) {
  // P01 frame with Data ID 0x0123 (mode both), counter in the low nibble of byte 1, payload
  // 11 22 33 44 55 66: the CRC byte for counters 0, 1 and 14 (BODY_STATE.md §6.1).
  for (auto [c, want] : {std::pair{0, 0xDD}, std::pair{1, 0x80}, std::pair{14, 0xDC}}) {
    const uint8_t payload[7] = {static_cast<uint8_t>(c), 0x11, 0x22, 0x33, 0x44, 0x55, 0x66};
    EXPECT_EQ(crc8_p01(0x0123, payload, 7), want) << "counter " << c;
  }
  // The Data ID is what the CRC starts from: a different one gives a different CRC.
  const uint8_t payload[7] = {0, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66};
  EXPECT_NE(crc8_p01(0x0124, payload, 7), crc8_p01(0x0123, payload, 7));
  EXPECT_NE(crc8_p01(0x2301, payload, 7), crc8_p01(0x0123, payload, 7));
}

TEST(BodyStateCodec, RawScaling) {
  EXPECT_EQ(to_raw(1.5, 200), 246);
  EXPECT_EQ(to_raw(-0.0512, 4), -419);
  EXPECT_EQ(to_raw(200, 200), 32767);
  EXPECT_EQ(to_raw(1e9, 200), 32767);
  EXPECT_EQ(to_raw(-1e9, 200), -32767);  // -32768 is reserved for "no estimate"
  EXPECT_EQ(to_raw(std::nan(""), 200), kInvalidValue);
  EXPECT_DOUBLE_EQ(to_real(32767, 4), 4.0);
  EXPECT_DOUBLE_EQ(to_real(-32767, 4), -4.0);
}

TEST(BodyStateCodec, ClassicGoldenFrames) {
  const Layout l = cheetah(Transport::kClassic);
  ASSERT_EQ(frame_count(l), 2);
  can::CanFrame f[2];
  ASSERT_EQ(pack(l, cheetah_sample(0), f), 2);
  EXPECT_EQ(f[0].id, 0x100u);
  EXPECT_EQ(f[1].id, 0x101u);
  EXPECT_FALSE(f[0].fd);
  EXPECT_EQ(bytes(f[0]), (std::vector<uint8_t>{0x94, 0x00, 0x00, 0xF6, 0xFE, 0x5D, 0x00, 0xC5}));
  EXPECT_EQ(bytes(f[1]), (std::vector<uint8_t>{0xA5, 0x10, 0x09, 0x9A, 0xFA, 0xE1, 0xF9, 0x9A}));
  ASSERT_EQ(pack(l, cheetah_sample(1), f), 2);
  EXPECT_EQ(bytes(f[0]), (std::vector<uint8_t>{0xC9, 0x01, 0x00, 0xF6, 0xFE, 0x5D, 0x00, 0xC5}));
  EXPECT_EQ(bytes(f[1]), (std::vector<uint8_t>{0xF8, 0x11, 0x09, 0x9A, 0xFA, 0xE1, 0xF9, 0x9A}));
  ASSERT_EQ(pack(l, cheetah_sample(14), f), 2);
  EXPECT_EQ(bytes(f[0]), (std::vector<uint8_t>{0x95, 0x0E, 0x00, 0xF6, 0xFE, 0x5D, 0x00, 0xC5}));
  EXPECT_EQ(bytes(f[1]), (std::vector<uint8_t>{0xA4, 0x1E, 0x09, 0x9A, 0xFA, 0xE1, 0xF9, 0x9A}));
  // The counter runs 0..14: 15 is sent as 0.
  can::CanFrame g[2];
  ASSERT_EQ(pack(l, cheetah_sample(15), g), 2);
  ASSERT_EQ(pack(l, cheetah_sample(0), f), 2);
  EXPECT_EQ(bytes(g[0]), bytes(f[0]));
}

TEST(BodyStateCodec, FdGoldenFrame) {
  const Layout l = cheetah(Transport::kFd);
  ASSERT_EQ(frame_count(l), 1);
  ASSERT_EQ(frame_length(l), 16);  // 14 bytes padded to the next CAN FD length
  can::CanFrame f;
  ASSERT_EQ(pack(l, cheetah_sample(0), &f), 1);
  EXPECT_TRUE(f.fd);
  EXPECT_EQ(f.flags, can::kFdBrs);
  EXPECT_EQ(f.id, 0x100u);
  EXPECT_EQ(bytes(f), (std::vector<uint8_t>{0xEC, 0x00, 0x00, 0xF6, 0xFE, 0x5D, 0x00, 0xC5, 0x09,
                                            0x9A, 0xFA, 0xE1, 0xF9, 0x9A, 0x00, 0x00}));
  ASSERT_EQ(pack(l, cheetah_sample(14), &f), 1);
  EXPECT_EQ(f.data[0], 0xB3);
  EXPECT_EQ(f.data[1], 0x0E);
}

TEST(BodyStateCodec, FdLengths) {
  EXPECT_EQ(fd_length_at_least(8), 8);
  EXPECT_EQ(fd_length_at_least(9), 12);
  EXPECT_EQ(fd_length_at_least(14), 16);
  EXPECT_EQ(fd_length_at_least(30), 32);
  EXPECT_EQ(fd_length_at_least(64), 64);
  EXPECT_EQ(fd_length_at_least(65), -1);
  Layout l = cheetah(Transport::kFd);
  l.field_count = kMaxFdFields;
  EXPECT_TRUE(valid_layout(l));
  EXPECT_EQ(frame_length(l), 24);
  l.field_count = kMaxFdFields + 1;  // past E2E P01's 30-byte bound
  EXPECT_FALSE(valid_layout(l));
  can::CanFrame f;
  EXPECT_EQ(pack(l, Sample{}, &f), 0);
}

TEST(BodyStateCodec, RoundTripEveryFieldBothTransports) {
  for (Transport t : {Transport::kClassic, Transport::kFd}) {
    Layout l = cheetah(t);
    l.field_count = t == Transport::kFd ? kMaxFdFields : kMaxFields;
    l.base_id = 0x7FF - static_cast<uint32_t>(frame_count(l) - 1);  // last id at the top
    ASSERT_TRUE(valid_layout(l));
    Sample s;
    s.counter = 9;
    for (int i = 0; i < l.field_count; ++i) s.value[i] = static_cast<int16_t>(i * 1361 - 30000);
    s.value[0] = kInvalidValue;  // travels like any value; the receiver decides
    can::CanFrame f[kMaxClassicFrames];
    const int n = pack(l, s, f);
    ASSERT_EQ(n, frame_count(l));
    Sample got;
    for (int k = 0; k < n; ++k) {
      int index = -1;
      uint8_t counter = 0;
      ASSERT_EQ(unpack_frame(l, f[k], &index, &counter, &got), FrameCheck::kOk) << k;
      EXPECT_EQ(index, k);
      EXPECT_EQ(counter, 9);
    }
    for (int i = 0; i < l.field_count; ++i) EXPECT_EQ(got.value[i], s.value[i]) << i;
  }
}

TEST(BodyStateCodec, ExtendedIds) {
  Layout l = cheetah(Transport::kClassic);
  l.extended = true;
  l.base_id = 0x18FF0000;
  can::CanFrame f[2];
  ASSERT_EQ(pack(l, cheetah_sample(3), f), 2);
  EXPECT_EQ(f[1].id, 0x18FF0001u | can::kEffFlag);
  EXPECT_EQ(frame_index(l, f[1]), 1);
  can::CanFrame standard = f[1];
  standard.id = 0x101;  // same number as a standard id: another node
  EXPECT_EQ(frame_index(l, standard), -1);
}

// Every corruption the spec lists is refused, and a refused frame writes nothing.
TEST(BodyStateCodec, FrameChecks) {
  const Layout l = cheetah(Transport::kClassic);
  can::CanFrame good[2];
  ASSERT_EQ(pack(l, cheetah_sample(4), good), 2);
  auto check = [&](const can::CanFrame& f) {
    Sample s;
    s.value.fill(77);
    int index = -1;
    uint8_t counter = 99;
    const FrameCheck c = unpack_frame(l, f, &index, &counter, &s);
    if (c != FrameCheck::kOk) {
      EXPECT_EQ(index, -1);
      EXPECT_EQ(counter, 99);
      for (int v : s.value) EXPECT_EQ(v, 77);
    }
    return c;
  };
  EXPECT_EQ(check(good[1]), FrameCheck::kOk);

  can::CanFrame f = good[1];
  f.id = 0x102;
  EXPECT_EQ(check(f), FrameCheck::kNotOurs);
  f.id = 0x0FF;
  EXPECT_EQ(check(f), FrameCheck::kNotOurs);
  f = good[0];
  f.id |= can::kErrFlag;
  EXPECT_EQ(check(f), FrameCheck::kNotOurs);

  f = good[0];
  f.len = 7;
  EXPECT_EQ(check(f), FrameCheck::kWrongLength);
  f = good[0];
  f.fd = true;
  EXPECT_EQ(check(f), FrameCheck::kWrongLength);
  f = good[0];
  f.id |= can::kRtrFlag;
  EXPECT_EQ(check(f), FrameCheck::kWrongLength);

  // One flipped bit anywhere in the payload or the CRC byte.
  for (int byte = 0; byte < 8; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      f = good[0];
      f.data[byte] = static_cast<uint8_t>(f.data[byte] ^ (1u << bit));
      EXPECT_EQ(check(f), FrameCheck::kWrongCrc) << byte << "." << bit;
    }
  }
  // BODY_STATE.md 6.3: the counter-0 frame 0 with its last bit flipped.
  f = good[0];
  const can::CanFrame flipped = [] {
    can::CanFrame g;
    g.id = 0x100;
    g.len = 8;
    const uint8_t b[8] = {0x94, 0x00, 0x00, 0xF6, 0xFE, 0x5D, 0x00, 0xC4};
    std::memcpy(g.data, b, 8);
    return g;
  }();
  {
    Layout spec = cheetah(Transport::kClassic);
    Sample s;
    int index = 0;
    uint8_t counter = 0;
    EXPECT_EQ(unpack_frame(spec, flipped, &index, &counter, &s), FrameCheck::kWrongCrc);
    can::CanFrame fixed = flipped;
    fixed.data[7] = 0xC5;
    EXPECT_EQ(unpack_frame(spec, fixed, &index, &counter, &s), FrameCheck::kOk);
    EXPECT_EQ(s.value[2], 197);
  }
  // Frame 1 sent on frame 0's id (misrouted): its Data ID differs, so the CRC fails.
  f = good[1];
  f.id = good[0].id;
  EXPECT_EQ(check(f), FrameCheck::kWrongCrc);
  // Another node with another Data ID on our id.
  Layout other = l;
  other.data_id = 0x0E00;
  can::CanFrame o[2];
  ASSERT_EQ(pack(other, cheetah_sample(4), o), 2);
  EXPECT_EQ(check(o[0]), FrameCheck::kWrongCrc);

  // A valid CRC over counter 0xF, a wrong index nibble, non-zero padding.
  auto recrc = [&](can::CanFrame* g, int k) {
    g->data[0] = crc8_p01(frame_data_id(l, k), &g->data[1], 7);
  };
  f = good[0];
  f.data[1] = 0x0F;
  recrc(&f, 0);
  EXPECT_EQ(check(f), FrameCheck::kWrongCounter);
  f = good[0];
  f.data[1] = 0x14;
  recrc(&f, 0);
  EXPECT_EQ(check(f), FrameCheck::kWrongIndex);
  Layout five = l;
  five.field_count = 5;  // frame 1 carries two fields and two zero bytes
  ASSERT_EQ(pack(five, cheetah_sample(4), good), 2);
  f = good[1];
  EXPECT_EQ(f.data[6], 0);
  EXPECT_EQ(f.data[7], 0);
  f.data[7] = 1;
  f.data[0] = crc8_p01(frame_data_id(five, 1), &f.data[1], 7);
  Sample s;
  int index = 0;
  uint8_t counter = 0;
  EXPECT_EQ(unpack_frame(five, f, &index, &counter, &s), FrameCheck::kWrongPadding);
}

TEST(BodyStateCodec, FdFrameChecks) {
  const Layout l = cheetah(Transport::kFd);
  can::CanFrame good;
  ASSERT_EQ(pack(l, cheetah_sample(2), &good), 1);
  Sample s;
  int index = 0;
  uint8_t counter = 0;
  can::CanFrame f = good;
  f.len = 14;  // unpadded length: not a CAN FD length of this layout
  EXPECT_EQ(unpack_frame(l, f, &index, &counter, &s), FrameCheck::kWrongLength);
  f = good;
  f.fd = false;
  f.len = 8;
  EXPECT_EQ(unpack_frame(l, f, &index, &counter, &s), FrameCheck::kWrongLength);
  f = good;
  f.data[15] = 0xCC;  // padding is covered by the CRC
  EXPECT_EQ(unpack_frame(l, f, &index, &counter, &s), FrameCheck::kWrongCrc);
  f = good;
  f.data[1] = 0x12;  // FD frames carry index 0
  f.data[0] = crc8_p01(l.data_id, &f.data[1], 15);
  EXPECT_EQ(unpack_frame(l, f, &index, &counter, &s), FrameCheck::kWrongIndex);
  EXPECT_EQ(unpack_frame(l, good, &index, &counter, &s), FrameCheck::kOk);
  EXPECT_EQ(counter, 2);
}

}  // namespace
}  // namespace dodont::body_state
