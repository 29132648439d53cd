// candump -l formatter and parser: can-utils line syntax, round trips, and errors on bad lines.
#include "can/candump_log.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

namespace dodont::can {
namespace {

std::string line_of(const CanFrame& f, int64_t wall_ns, const char* iface) {
  char buf[kCandumpLineMax];
  const size_t n = format_candump_line(f, wall_ns, iface, buf, sizeof buf);
  return std::string(buf, n);
}

CanFrame frame(uint32_t id, std::initializer_list<uint8_t> data) {
  CanFrame f;
  f.id = id;
  for (uint8_t b : data) f.data[f.len++] = b;
  return f;
}

TEST(CandumpLog, FormatsLikeCandump) {
  EXPECT_EQ(line_of(frame(0x123, {0x11, 0x22, 0x33, 0x44}), 1436509052249713000, "vcan0"),
            "(1436509052.249713) vcan0 123#11223344");
  EXPECT_EQ(line_of(frame(0x5AA, {}), 5000000, "can0"), "(0000000000.005000) can0 5AA#");
  EXPECT_EQ(line_of(frame(0x1F334455 | kEffFlag, {0x11}), 0, "can1"),
            "(0000000000.000000) can1 1F334455#11");
  CanFrame rtr = frame(0x123 | kRtrFlag, {});
  EXPECT_EQ(line_of(rtr, 0, "c"), "(0000000000.000000) c 123#R");
  rtr.len = 3;
  EXPECT_EQ(line_of(rtr, 0, "c"), "(0000000000.000000) c 123#R3");
  CanFrame fd = frame(0x213, {0x11, 0x22, 0x33, 0x44});
  fd.fd = true;
  fd.flags = kFdBrs;
  EXPECT_EQ(line_of(fd, 0, "c"), "(0000000000.000000) c 213##111223344");
  CanFrame err = frame(kErrFlag | 0x4, {0, 4, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(line_of(err, 0, "c"), "(0000000000.000000) c 20000004#0004000000000000");
  // MIT enter-motor-mode to motor 1.
  EXPECT_EQ(line_of(frame(0x001, {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFC}), 0, "can0"),
            "(0000000000.000000) can0 001#FFFFFFFFFFFFFFFC");
}

TEST(CandumpLog, ParsesWhatItFormatsAndCandumpVariants) {
  CandumpRecord r;
  std::string error;
  ASSERT_EQ(parse_candump_line("(1436509052.249713) vcan0 123#11223344", &r, &error),
            ParseResult::kRecord)
      << error;
  EXPECT_EQ(r.wall_ns, 1436509052249713000);
  EXPECT_STREQ(r.iface, "vcan0");
  EXPECT_EQ(r.frame.raw_id(), 0x123u);
  EXPECT_EQ(r.frame.len, 4);
  EXPECT_EQ(r.frame.data[3], 0x44);
  // Nanosecond timestamps (candump -N), right-aligned names, direction suffix, '.' separators.
  ASSERT_EQ(parse_candump_line("(1.000000001)  can0 1F334455#11.22 T", &r, &error),
            ParseResult::kRecord)
      << error;
  EXPECT_EQ(r.wall_ns, 1000000001);
  EXPECT_TRUE(r.frame.extended());
  EXPECT_EQ(r.frame.len, 2);
  ASSERT_EQ(parse_candump_line("(1.000000) c 456##5" + std::string(128, 'A'), &r, &error),
            ParseResult::kRecord)
      << error;
  EXPECT_TRUE(r.frame.fd);
  EXPECT_EQ(r.frame.flags, 5);
  EXPECT_EQ(r.frame.len, 64);
  ASSERT_EQ(parse_candump_line("(1.000000) c 123#R3", &r, &error), ParseResult::kRecord);
  EXPECT_TRUE(r.frame.rtr());
  EXPECT_EQ(r.frame.len, 3);
  ASSERT_EQ(parse_candump_line("(1.000000) c 20000040#0000000000000000", &r, &error),
            ParseResult::kRecord);
  EXPECT_TRUE(r.frame.error());
  EXPECT_EQ(decode_error_frame(r.frame).events, kEventBusOff);
  // Round trip of every formatted kind.
  for (const char* text : {"(0000000012.345678) can0 001#7FFF7FF0000007FF",
                           "(0000000012.345678) can0 000#018A3C7C0954",
                           "(0000000012.345678) can1 5AA#", "(0000000012.345678) x 123#R"}) {
    ASSERT_EQ(parse_candump_line(text, &r, &error), ParseResult::kRecord) << text << error;
    EXPECT_EQ(line_of(r.frame, r.wall_ns, r.iface), text);
  }
  EXPECT_EQ(parse_candump_line("", &r, &error), ParseResult::kSkip);
  EXPECT_EQ(parse_candump_line("# comment", &r, &error), ParseResult::kSkip);
  EXPECT_EQ(parse_candump_line("DROPCOUNT: dropped 3 CAN frame(s) on 'can0' socket", &r, &error),
            ParseResult::kSkip);
}

TEST(CandumpLog, BadLinesSayWhatWasExpected) {
  CandumpRecord r;
  const struct {
    const char* line;
    const char* message;
  } cases[] = {
      {"1.000000 can0 123#11", "expected '('"},
      {"(1.0000) can0 123#11", "6 or 9 fractional digits"},
      {"(1.00000a) can0 123#11", "decimal digits"},
      {"(1.000000)", "interface name"},
      {"(1.000000) can0", "expected a frame"},
      {"(1.000000) can0 12#11", "3 (standard) or 8 (extended) hex digits"},
      {"(1.000000) can0 800#11", "standard id above 7FF"},
      {"(1.000000) can0 123#1", "hex byte pairs"},
      {"(1.000000) can0 123#112233445566778899", "at most 8 bytes"},
      {"(1.000000) can0 123#GG", "hex byte pairs"},
      {"(1.000000) can0 123#R9", "one digit 0..8"},
      {"(1.000000) can0 123#11 X", "only ' T' or ' R'"},
      {"(1.000000) can0 123", "expected ID#DATA"},
      // 12-digit seconds would overflow the int64 nanosecond stamp
      {"(999999999999.000000) can0 123#11", "timestamp seconds above 9000000000"},
  };
  for (const auto& c : cases) {
    std::string error;
    EXPECT_EQ(parse_candump_line(c.line, &r, &error), ParseResult::kError) << c.line;
    EXPECT_NE(error.find(c.message), std::string::npos) << c.line << " -> " << error;
  }
}

TEST(CandumpLog, WriterProducesParsableFile) {
  const std::string path = ::testing::TempDir() + "candump_writer_test.log";
  CandumpWriter w;
  std::string error;
  ASSERT_TRUE(w.open(path, &error)) << error;
  w.write(frame(0x001, {1, 2, 3, 4, 5, 6, 7, 8}), 1700000000123456000, "can0");
  w.write(frame(0x000, {1, 0x8A, 0x3C, 0x7C, 0x09, 0x54}), 1700000000123999000, "can1");
  EXPECT_EQ(w.lines(), 2u);
  ASSERT_TRUE(w.close(&error)) << error;
  std::ifstream in(path);
  std::string l1, l2;
  std::getline(in, l1);
  std::getline(in, l2);
  EXPECT_EQ(l1, "(1700000000.123456) can0 001#0102030405060708");
  EXPECT_EQ(l2, "(1700000000.123999) can1 000#018A3C7C0954");
  std::remove(path.c_str());
  CandumpWriter bad;
  EXPECT_FALSE(bad.open("/nonexistent-dir/x.log", &error));
  EXPECT_NE(error.find("/nonexistent-dir/x.log: No such file"), std::string::npos) << error;
}

}  // namespace
}  // namespace dodont::can
