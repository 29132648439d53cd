// Golden-byte tests of the MIT codec: the layout comments in codec.h, proven byte by byte.
#include "protocol/mit/codec.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>

namespace dodont::mit {
namespace {

using Bytes = std::array<uint8_t, 8>;

Bytes pack(const Ranges& r, const Command& c) {
  Bytes b{};
  EXPECT_TRUE(pack_command(r, c, b.data()));
  return b;
}

const Ranges kV65{12.5f, 65.0f, 500.0f, 5.0f, 18.0f};  // bgkatz HEAD defaults
const Ranges kV45{12.5f, 45.0f, 500.0f, 5.0f, 18.0f};  // mbed / SPIne

// Test vectors from docs/facts/can-protocol.md §1.5 (float32, math_ops.c formula).
TEST(MitCodec, ZeroCommandGoldenBytes) {
  EXPECT_EQ(pack(kV65, {}), (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0xFF}));
}

TEST(MitCodec, CommandGoldenBytes) {
  const Command c{1.0f, -2.0f, 20.0f, 0.5f, 3.0f};
  const CommandRaw raw = quantize(kV65, c);
  EXPECT_EQ(raw.p, 35388);
  EXPECT_EQ(raw.v, 1984);
  EXPECT_EQ(raw.kp, 163);
  EXPECT_EQ(raw.kd, 409);
  EXPECT_EQ(raw.t, 2388);
  EXPECT_EQ(pack(kV65, c), (Bytes{0x8A, 0x3C, 0x7C, 0x00, 0xA3, 0x19, 0x99, 0x54}));
  EXPECT_EQ(pack(kV45, c), (Bytes{0x8A, 0x3C, 0x7A, 0x40, 0xA3, 0x19, 0x99, 0x54}));
}

TEST(MitCodec, EveryFieldLandsInItsBits) {
  // One field at a time at all-ones shows exactly which bits it owns.
  Bytes b{};
  pack_command(CommandRaw{0xFFFF, 0, 0, 0, 0}, b.data());
  EXPECT_EQ(b, (Bytes{0xFF, 0xFF, 0, 0, 0, 0, 0, 0}));
  pack_command(CommandRaw{0, 0xFFF, 0, 0, 0}, b.data());
  EXPECT_EQ(b, (Bytes{0, 0, 0xFF, 0xF0, 0, 0, 0, 0}));
  pack_command(CommandRaw{0, 0, 0xFFF, 0, 0}, b.data());
  EXPECT_EQ(b, (Bytes{0, 0, 0, 0x0F, 0xFF, 0, 0, 0}));
  pack_command(CommandRaw{0, 0, 0, 0xFFF, 0}, b.data());
  EXPECT_EQ(b, (Bytes{0, 0, 0, 0, 0, 0xFF, 0xF0, 0}));
  pack_command(CommandRaw{0, 0, 0, 0, 0xFFF}, b.data());
  EXPECT_EQ(b, (Bytes{0, 0, 0, 0, 0, 0, 0x0F, 0xFF}));
  pack_command(CommandRaw{0x1234, 0x567, 0x89A, 0xBCD, 0xEF0}, b.data());
  EXPECT_EQ(b, (Bytes{0x12, 0x34, 0x56, 0x78, 0x9A, 0xBC, 0xDE, 0xF0}));
  const CommandRaw back = unpack_command(b.data());
  EXPECT_EQ(back.p, 0x1234);
  EXPECT_EQ(back.v, 0x567);
  EXPECT_EQ(back.kp, 0x89A);
  EXPECT_EQ(back.kd, 0xBCD);
  EXPECT_EQ(back.t, 0xEF0);
}

TEST(MitCodec, MinMaxAndOneLsb) {
  const float lsb16 = 25.0f / 65535.0f;
  EXPECT_EQ(float_to_uint(-12.5f, -12.5f, 12.5f, 16), 0u);
  EXPECT_EQ(float_to_uint(12.5f, -12.5f, 12.5f, 16), 65535u);
  EXPECT_EQ(float_to_uint(-12.5f + 1.5f * lsb16, -12.5f, 12.5f, 16), 1u);
  EXPECT_EQ(float_to_uint(12.5f - 0.5f * lsb16, -12.5f, 12.5f, 16), 65534u);
  EXPECT_EQ(float_to_uint(0.0f, -12.5f, 12.5f, 16), 32767u);  // zero is not representable
  EXPECT_EQ(float_to_uint(0.0f, 0.0f, 500.0f, 12), 0u);
  EXPECT_EQ(float_to_uint(500.0f, 0.0f, 500.0f, 12), 4095u);
  EXPECT_EQ(float_to_uint(500.0f - 0.5f * 500.0f / 4095.0f, 0.0f, 500.0f, 12), 4094u);
  EXPECT_EQ(float_to_uint(1.5f * 500.0f / 4095.0f, 0.0f, 500.0f, 12), 1u);
  EXPECT_FLOAT_EQ(uint_to_float(0, -12.5f, 12.5f, 16), -12.5f);
  EXPECT_FLOAT_EQ(uint_to_float(65535, -12.5f, 12.5f, 16), 12.5f);
  EXPECT_NEAR(uint_to_float(32767, -12.5f, 12.5f, 16), -0.00019f, 1e-5f);
  EXPECT_NEAR(uint_to_float(2047, -18.0f, 18.0f, 12), -0.0044f, 1e-4f);
}

TEST(MitCodec, DecodeThenEncodeHalfLsbUpIsIdentityFor12Bits) {
  // Every 12-bit code survives decode -> +half LSB -> truncating encode.
  for (uint32_t u = 0; u < 4095; ++u) {
    const float x = uint_to_float(u, -65.0f, 65.0f, 12) + 0.5f * 130.0f / 4095.0f;
    ASSERT_EQ(float_to_uint(x, -65.0f, 65.0f, 12), u) << "u=" << u;
  }
}

TEST(MitCodec, OutOfRangeSaturatesAtProfileRange) {
  const Command huge{100.0f, 1000.0f, 1e6f, 99.0f, 1e3f};
  const CommandRaw hi = quantize(kV65, huge);
  EXPECT_EQ(hi.p, 65535);
  EXPECT_EQ(hi.v, 4095);
  EXPECT_EQ(hi.kp, 4095);
  EXPECT_EQ(hi.kd, 4095);
  EXPECT_EQ(hi.t, 4095);
  const CommandRaw lo = quantize(kV65, {-100.0f, -1000.0f, -5.0f, -1.0f, -1e3f});
  EXPECT_EQ(lo.p, 0);
  EXPECT_EQ(lo.v, 0);
  EXPECT_EQ(lo.kp, 0);
  EXPECT_EQ(lo.kd, 0);
  EXPECT_EQ(lo.t, 0);
  // A narrower profile saturates earlier: the same torque hits the top code.
  Ranges narrow = kV65;
  narrow.t_max = 2.0f;
  EXPECT_EQ(quantize(narrow, {0, 0, 0, 0, 3.0f}).t, 4095);
}

TEST(MitCodec, NonFiniteCommandIsNotPacked) {
  Bytes b{};
  b.fill(0xAA);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(pack_command(kV65, {nan, 0, 0, 0, 0}, b.data()));
  EXPECT_FALSE(pack_command(kV65, {0, 0, 0, inf, 0}, b.data()));
  EXPECT_FALSE(pack_command(kV65, {0, 0, 0, 0, -inf}, b.data()));
  for (uint8_t x : b) EXPECT_EQ(x, 0xAA);              // nothing written
  EXPECT_EQ(float_to_uint(nan, -1.0f, 1.0f, 12), 0u);  // defined even if called directly
}

TEST(MitCodec, MaximalCommandNeverReadsAsSpecialFrame) {
  Bytes b{};
  pack_command(CommandRaw{0xFFFF, 0xFFF, 0xFFF, 0xFFF, 0xFFC}, b.data());
  EXPECT_EQ(b, (Bytes{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFB}));
  EXPECT_EQ(classify_frame(b.data(), 8), FrameKind::kCommand);
  pack_command(quantize(kV65, {99, 99, 999, 99, 99}), b.data());
  EXPECT_EQ(classify_frame(b.data(), 8), FrameKind::kCommand);
  // 0xFFB and below are untouched.
  pack_command(CommandRaw{0xFFFF, 0xFFF, 0xFFF, 0xFFF, 0xFFB}, b.data());
  EXPECT_EQ(b[7], 0xFB);
  pack_command(CommandRaw{0xFFFE, 0xFFF, 0xFFF, 0xFFF, 0xFFF}, b.data());
  EXPECT_EQ(b[7], 0xFF);
}

TEST(MitCodec, ClassifySpecialFrames) {
  EXPECT_EQ(classify_frame(kEnterMotorModeFrame, 8), FrameKind::kEnterMotorMode);
  EXPECT_EQ(classify_frame(kExitMotorModeFrame, 8), FrameKind::kExitMotorMode);
  EXPECT_EQ(classify_frame(kSetZeroFrame, 8), FrameKind::kSetZero);
  const uint8_t ff[8] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
  EXPECT_EQ(classify_frame(ff, 8), FrameKind::kCommand);
  const uint8_t almost[8] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFE, 0xFC};
  EXPECT_EQ(classify_frame(almost, 8), FrameKind::kCommand);
  EXPECT_EQ(classify_frame(kEnterMotorModeFrame, 7), FrameKind::kMalformed);
  EXPECT_EQ(classify_frame(kEnterMotorModeFrame, 0), FrameKind::kMalformed);
  EXPECT_STREQ(frame_kind_name(FrameKind::kSetZero), "set-zero");
}

TEST(MitCodec, ReplyGoldenBytesAllLengths) {
  // facts 1.5: reply, id 1, p = 1.0, v = -2.0, t = 3.0 -> 01 8A 3C 7C 09 54
  const uint8_t six[6] = {0x01, 0x8A, 0x3C, 0x7C, 0x09, 0x54};
  Reply r;
  ASSERT_TRUE(unpack_reply(kV65, six, 6, &r));
  EXPECT_EQ(r.motor_id, 1);
  EXPECT_NEAR(r.p, 1.0f, 25.0f / 65535.0f);
  EXPECT_NEAR(r.v, -2.0f, 130.0f / 4095.0f);
  EXPECT_NEAR(r.t, 3.0f, 36.0f / 4095.0f);
  EXPECT_EQ(r.len, 6);
  EXPECT_EQ(r.error_code, 0);

  ReplyRaw raw{1, 35388, 1984, 2388, 0, 0, 0};
  uint8_t out[8] = {};
  ASSERT_EQ(pack_reply(raw, 6, out), 6);
  EXPECT_EQ(0, std::memcmp(out, six, 6));

  raw.byte6 = 0x2A;
  raw.error_code = 3;
  ASSERT_EQ(pack_reply(raw, 7, out), 7);
  EXPECT_EQ(out[6], 0x2A);
  ReplyRaw back;
  ASSERT_TRUE(unpack_reply(out, 7, &back));
  EXPECT_EQ(back.byte6, 0x2A);
  EXPECT_EQ(back.error_code, 0);  // 7 bytes carry no error code
  ASSERT_EQ(pack_reply(raw, 8, out), 8);
  const uint8_t eight[8] = {0x01, 0x8A, 0x3C, 0x7C, 0x09, 0x54, 0x2A, 0x03};
  EXPECT_EQ(0, std::memcmp(out, eight, 8));
  ASSERT_TRUE(unpack_reply(kV65, eight, 8, &r));
  EXPECT_EQ(r.byte6, 0x2A);
  EXPECT_EQ(r.error_code, 3);
  EXPECT_STREQ(reply_error_name(3), "over-voltage");
  EXPECT_STREQ(reply_error_name(200), "unknown");
}

TEST(MitCodec, ReplyMalformedLengthsRejected) {
  const uint8_t buf[64] = {1, 2, 3, 4, 5, 6, 7, 8};
  ReplyRaw raw;
  Reply r;
  for (uint8_t len : std::initializer_list<uint8_t>{0, 1, 5, 9, 12, 64}) {
    EXPECT_FALSE(unpack_reply(buf, len, &raw)) << int(len);
    EXPECT_FALSE(unpack_reply(kV65, buf, len, &r)) << int(len);
  }
  uint8_t out[8];
  EXPECT_EQ(pack_reply(raw, 5, out), 0);
  EXPECT_EQ(pack_reply(raw, 9, out), 0);
}

}  // namespace
}  // namespace dodont::mit
