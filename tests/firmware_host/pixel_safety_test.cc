// Safety from camera frames on the robot host, piece by piece: the pixel input's byte -> code
// tables and pair layout, the runner's frame-age rule and monitor, the frame log written by a
// live run and read by a replay, and the frame socket the simbus camera uses. The closed loop
// with the trained network is tests/simbus/pixel_safety_test.cc.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "camera/frame_socket.h"
#include "dodont/model_writer.h"
#include "profile/profile.h"
#include "runner/frame_log.h"
#include "runner/runner.h"
#include "runner_fixtures.h"
#include "runner_models.h"

#if defined(DODONT_COUNT_ALLOCATIONS)
#include "support/allocation_counter.h"
#endif

namespace dodont::runner {
namespace {

constexpr int kSide = 8;  // 8x8 frames
constexpr int kPixels = kSide * kSide;

using fixtures::load_bytes;
using fixtures::Loaded;

profile::RobotProfile cheetah() {
  return fixtures::load("cheetah.json");
}

// The test policy with an 'instruction' graph on 8x8 frames: output code = sum over the 64
// pixels of (R of s' - R of s) / 16, the input codes being the bytes themselves (scale 1/255 on
// real = byte / 255) and the output scale 1/64. Red rising by d on every pixel: 4 d codes, d / 16
// real. runner.safety_threshold 0.5 (the recover level 0.6, window 10: the runner's defaults).
std::vector<uint8_t> pixel_model(bool with_safety = false,
                                 const std::function<void(ModelWriter&)>& extra = {}) {
  return testing::runner_test_model(with_safety, 0.5f, 12, 6, 10000000, [&](ModelWriter& w) {
    std::vector<int8_t> weights(static_cast<size_t>(kPixels) * 6, 0);
    for (int p = 0; p < kPixels; ++p) {
      weights[static_cast<size_t>(6 * p + 0)] = -1;  // R of s
      weights[static_cast<size_t>(6 * p + 3)] = 1;   // R of s'
    }
    testing::add_linear_graph(w, "instruction", weights,
                              std::vector<float>(kPixels * 6, 1.0f / 255), {1.0f / 64});
    w.set_u32("instruction.frame_height", kSide);
    w.set_u32("instruction.frame_width", kSide);
    w.set_f32("instruction.input_scale", 1.0f / 255);
    if (extra) extra(w);
  });
}

std::array<mit::ReplyRaw, profile::kMaxMotors> replies() {
  std::array<mit::ReplyRaw, profile::kMaxMotors> fb{};
  for (size_t i = 0; i < fb.size(); ++i) {
    fb[i].motor_id = static_cast<uint8_t>(i + 1);
    fb[i].p = 32767;
    fb[i].v = 2047;
    fb[i].t = 2047;
  }
  return fb;
}

std::vector<uint8_t> frame(uint8_t r, uint8_t g = 0, uint8_t b = 0) {
  std::vector<uint8_t> f(static_cast<size_t>(kPixels) * 3);
  for (int p = 0; p < kPixels; ++p) {
    f[static_cast<size_t>(3 * p)] = r;
    f[static_cast<size_t>(3 * p + 1)] = g;
    f[static_cast<size_t>(3 * p + 2)] = b;
  }
  return f;
}

struct CameraRunner {
  Loaded l;
  profile::RobotProfile prof = cheetah();
  Runner run;
  std::array<mit::ReplyRaw, profile::kMaxMotors> fb = replies();
  std::array<mit::CommandRaw, profile::kMaxMotors> cmd{};
  explicit CameraRunner(const std::vector<uint8_t>& bytes) {
    load_bytes(bytes, &l);
    RunnerOptions o;
    o.camera = true;
    o.skill = {0.1, -0.2};
    std::string error;
    EXPECT_TRUE(run.configure(l.model, prof, o, &error)) << error;
  }
  void step(const uint8_t* rgb, int64_t age_ns = 0) {
    const FrameInput in{rgb, age_ns};
    run.step(fb.data(), nullptr, &in, cmd.data());
  }
};

// ---- the pixel input ----

TEST(PixelInput, TheRunnerTakesFramesAtTheGraphsSize) {
  CameraRunner c(pixel_model());
  EXPECT_TRUE(c.run.needs_frames());
  EXPECT_EQ(c.run.frame_width(), kSide);
  EXPECT_EQ(c.run.frame_height(), kSide);
  EXPECT_NE(c.run.describe().find("from 8x8 camera frames (max age 30.0 ms)"), std::string::npos)
      << c.run.describe();
}

// Red rising by 32 per pixel: 64 pixels x 32 / 16 = 128 output codes = 2.0 real; falling: -2.0.
TEST(PixelInput, ThePairIsTheLastFrameThenThisOneAndScoresAsTheGraphSays) {
  CameraRunner c(pixel_model());
  const std::vector<uint8_t> a = frame(100, 7, 9), b = frame(132, 200, 1);
  c.step(a.data());
  c.step(b.data());
  EXPECT_EQ(c.run.last_score(), 128);
  c.step(a.data());
  EXPECT_EQ(c.run.last_score(), -128);
}

TEST(PixelInput, NoNewFrameScoresNothingAndAFreshFrameAfterItPairsWithTheLastOne) {
  CameraRunner c(pixel_model());
  const std::vector<uint8_t> a = frame(10), b = frame(42);
  c.step(a.data());
  c.step(nullptr, 5000000);  // no new frame, the newest 5 ms old
  EXPECT_EQ(c.run.last_score(), 0);
  EXPECT_EQ(c.run.monitor().count(), 0);
  c.step(b.data());
  EXPECT_EQ(c.run.last_score(), 128);  // (a, b)
  EXPECT_EQ(c.run.monitor().count(), 1);
}

// ---- the frame-age rule ----

// Red rising and falling by 2.0 in turn: the window's mean (0) is below 0.5, a kTrip.
TEST(FrameAge, AWindowOfLowScoresTrips) {
  CameraRunner c(pixel_model());
  const std::vector<uint8_t> lo = frame(0), hi = frame(32);
  c.step(lo.data());
  for (int k = 0; k < 10; ++k) c.step(k % 2 == 0 ? hi.data() : lo.data());
  DecisionRecord d;
  ASSERT_TRUE(c.run.pop_decision(&d));
  EXPECT_EQ(d.what, Decision::kTrip);
  EXPECT_EQ(d.step, 10u);
  EXPECT_EQ(c.run.stale_frame_steps(), 0u);
}

// The newest frame 30 ms old is in bounds (max age = 3 runner periods of 10 ms); 30 ms + 1 ns is
// the fallback at once, as is a step the camera path gave nothing.
TEST(FrameAge, AFrameOlderThanTheBoundIsTheFallbackAtOnce) {
  CameraRunner s(pixel_model());
  s.step(frame(0).data(), 30000000);
  EXPECT_EQ(s.run.stale_frame_steps(), 0u);
  EXPECT_EQ(s.run.mode(), MonitorMode::kNormal);
  s.step(nullptr, 30000001);
  EXPECT_EQ(s.run.stale_frame_steps(), 1u);
  EXPECT_EQ(s.run.mode(), MonitorMode::kFallback);
  DecisionRecord d;
  ASSERT_TRUE(s.run.pop_decision(&d));
  EXPECT_EQ(d.what, Decision::kStale);
  EXPECT_EQ(d.step, 1u);
  EXPECT_EQ(s.run.counters().fallback_steps, 1u);
  s.run.step(s.fb.data(), nullptr, nullptr, s.cmd.data());
  EXPECT_EQ(s.run.stale_frame_steps(), 2u);
  EXPECT_FALSE(s.run.pop_decision(&d)) << "already in the fallback: no second decision";
}

// Recovery: after a stale trip the first fresh frame only starts a pair; the monitor needs
// runner.safety_window (10) new scores at or above the recover level (0.6) to return.
TEST(FrameAge, AfterAStaleFrameTheMonitorRefillsItsWindowBeforeRecovering) {
  CameraRunner c(pixel_model());
  c.step(nullptr, INT64_MAX);  // no frame yet: stale
  EXPECT_EQ(c.run.mode(), MonitorMode::kFallback);
  uint8_t r = 0;
  c.step(frame(r).data());  // the first of a pair
  for (int k = 0; k < 9; ++k) {
    r = static_cast<uint8_t>(r + 16);  // +1.0 per pair
    c.step(frame(r).data());
    EXPECT_EQ(c.run.mode(), MonitorMode::kFallback) << "score " << k + 1 << " of 10";
  }
  r = static_cast<uint8_t>(r + 16);
  c.step(frame(r).data());
  EXPECT_EQ(c.run.mode(), MonitorMode::kNormal);
  DecisionRecord d;
  ASSERT_TRUE(c.run.pop_decision(&d));
  EXPECT_EQ(d.what, Decision::kStale);
  ASSERT_TRUE(c.run.pop_decision(&d));
  EXPECT_EQ(d.what, Decision::kRecover);
  EXPECT_EQ(d.step, 11u);
}

TEST(FrameAge, RunnerFrameMaxAgeMsSetsTheBound) {
  CameraRunner c(
      pixel_model(false, [](ModelWriter& w) { w.set_f32("runner.frame_max_age_ms", 5.0f); }));
  c.step(frame(0).data(), 5000000);
  EXPECT_EQ(c.run.stale_frame_steps(), 0u);
  c.step(frame(0).data(), 5000001);
  EXPECT_EQ(c.run.stale_frame_steps(), 1u);
}

#if defined(DODONT_COUNT_ALLOCATIONS)
TEST(PixelInput, StepsWithFramesAllocateNothing) {
  CameraRunner c(pixel_model());
  const std::vector<uint8_t> a = frame(1), b = frame(200);
  c.step(a.data());
  const long before = dodont::testing::heap_allocations();
  for (int k = 0; k < 100; ++k) {
    c.step(k % 3 == 2 ? nullptr : (k % 2 ? a.data() : b.data()), k == 50 ? INT64_MAX : 0);
  }
  EXPECT_EQ(dodont::testing::heap_allocations() - before, 0);
}
#endif

// ---- configuration refusals ----

std::string configure_error(const std::vector<uint8_t>& bytes, bool camera) {
  Loaded l;
  load_bytes(bytes, &l);
  const profile::RobotProfile prof = cheetah();
  RunnerOptions o;
  o.camera = camera;
  o.skill = {0.1, -0.2};
  Runner run;
  std::string error;
  EXPECT_FALSE(run.configure(l.model, prof, o, &error));
  return error;
}

TEST(PixelConfigure, AModelScoredFromFramesNeedsACamera) {
  EXPECT_NE(configure_error(pixel_model(), false).find("give a camera"), std::string::npos);
}

TEST(PixelConfigure, ACameraNeedsAnInstructionGraph) {
  EXPECT_NE(configure_error(testing::runner_test_model(true, 0.5f), true).find("no 'instruction'"),
            std::string::npos);
}

TEST(PixelConfigure, WithBothScorersTheCameraChoosesTheFrames) {
  CameraRunner c(pixel_model(true));
  EXPECT_TRUE(c.run.needs_frames());
  Loaded l;
  load_bytes(pixel_model(true), &l);
  const profile::RobotProfile prof = cheetah();
  RunnerOptions o;
  o.skill = {0.1, -0.2};
  Runner run;
  std::string error;
  ASSERT_TRUE(run.configure(l.model, prof, o, &error)) << error;
  EXPECT_FALSE(run.needs_frames());
  EXPECT_TRUE(run.has_safety());
}

TEST(PixelConfigure, PerPixelQuantisationIsRefused) {
  const std::string e =
      configure_error(pixel_model(false,
                                  [](ModelWriter& w) {
                                    std::vector<float> s(kPixels * 6, 1.0f / 255);
                                    s[100] = 1.0f / 128;
                                    w.set_array_f32("instruction.input0.scale", s);
                                  }),
                      true);
  EXPECT_NE(e.find("per pixel"), std::string::npos) << e;
}

TEST(PixelConfigure, AFrameSizeThatIsNotTheGraphsIsRefused) {
  const std::string e = configure_error(
      pixel_model(false, [](ModelWriter& w) { w.set_u32("instruction.frame_width", 16); }), true);
  EXPECT_NE(e.find("H x W x 6"), std::string::npos) << e;
}

TEST(PixelConfigure, AMaxAgeOutOfRangeIsRefused) {
  const std::string e = configure_error(
      pixel_model(false, [](ModelWriter& w) { w.set_f32("runner.frame_max_age_ms", 0.0f); }), true);
  EXPECT_NE(e.find("runner.frame_max_age_ms"), std::string::npos) << e;
}

// ---- the frame log ----

std::string temp(const char* name) {
  return ::testing::TempDir() + "/" + name;
}

TEST(FrameLog, WhatALiveRunWritesAReplayReadsBack) {
  FrameLogWriter w;
  std::string error;
  ASSERT_TRUE(w.open(temp("a.frames"), kSide, kSide, &error)) << error;
  const std::vector<uint8_t> a = frame(1, 2, 3), b = frame(4, 5, 6);
  w.write(0, {nullptr, INT64_MAX});
  w.write(1, {a.data(), 1000});
  w.write(2, {nullptr, 21000});
  w.write(3, {b.data(), 0});
  ASSERT_TRUE(w.close(&error)) << error;
  FrameLog log;
  ASSERT_TRUE(read_frame_log(temp("a.frames"), &log, &error)) << error;
  ASSERT_EQ(log.steps.size(), 4u);
  EXPECT_EQ(log.width, kSide);
  EXPECT_EQ(log.input(0).rgb, nullptr);
  EXPECT_EQ(log.input(0).age_ns, INT64_MAX);
  ASSERT_NE(log.input(1).rgb, nullptr);
  EXPECT_EQ(std::memcmp(log.input(1).rgb, a.data(), a.size()), 0);
  EXPECT_EQ(log.input(1).age_ns, 1000);
  EXPECT_EQ(log.input(2).rgb, nullptr);
  EXPECT_EQ(std::memcmp(log.input(3).rgb, b.data(), b.size()), 0);
}

std::vector<uint8_t> file_bytes(const std::string& path) {
  std::vector<uint8_t> out;
  FILE* f = std::fopen(path.c_str(), "rb");
  for (int c; f != nullptr && (c = std::fgetc(f)) != EOF;) out.push_back(static_cast<uint8_t>(c));
  if (f != nullptr) std::fclose(f);
  return out;
}
void put_file(const std::string& path, const std::vector<uint8_t>& bytes) {
  FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
}

TEST(FrameLog, DamagedLogsAreOneClearError) {
  FrameLogWriter w;
  std::string error;
  ASSERT_TRUE(w.open(temp("b.frames"), kSide, kSide, &error)) << error;
  const std::vector<uint8_t> a = frame(9);
  w.write(0, {a.data(), 0});
  w.write(1, {a.data(), 0});
  ASSERT_TRUE(w.close(&error));
  const std::vector<uint8_t> good = file_bytes(temp("b.frames"));
  struct Case {
    const char* what;
    std::vector<uint8_t> bytes;
    const char* message;
  };
  std::vector<Case> cases;
  std::vector<uint8_t> b = good;
  b[0] = 'X';
  cases.push_back({"magic", b, "not a frame log"});
  b = good;
  b.resize(b.size() - 5);
  cases.push_back({"truncated frame", b, "truncated frame"});
  b = good;
  b[kFrameLogHeaderBytes + kFrameLogRecordBytes + a.size()] = 7;  // second record's step
  cases.push_back({"step gap", b, "expected 1"});
  b = good;
  b[12] = 0;  // height 0
  b[13] = 0;
  cases.push_back({"size", b, "not an RGB frame size"});
  b = good;
  b[kFrameLogHeaderBytes + 16] = 2;  // unknown flag
  cases.push_back({"flags", b, "bad record"});
  for (const Case& c : cases) {
    put_file(temp("bad.frames"), c.bytes);
    FrameLog log;
    error.clear();
    EXPECT_FALSE(read_frame_log(temp("bad.frames"), &log, &error)) << c.what;
    EXPECT_NE(error.find(c.message), std::string::npos) << c.what << ": " << error;
    EXPECT_EQ(error.find('\n'), std::string::npos);
  }
  FrameLog log;
  EXPECT_FALSE(read_frame_log(temp("missing.frames"), &log, &error));
  EXPECT_NE(error.find("missing.frames"), std::string::npos);
}

// ---- the frame socket ----

struct SocketPair {
  int fd[2] = {-1, -1};
  SocketPair() { EXPECT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, fd), 0); }
};

camera::Frame make_frame(const std::vector<uint8_t>& px, uint64_t seq, int64_t stamp, int w = kSide,
                         int h = kSide) {
  camera::Frame f;
  f.data = px.data();
  f.format = {w, h, camera::PixelFormat::kRgb24};
  f.sequence = seq;
  f.stamp_ns = stamp;
  return f;
}

TEST(FrameSocket, TheReceiverGetsTheRecordThenSkipsToTheNewestFrame) {
  SocketPair sp;
  camera::FrameSocketSender tx;
  tx.adopt(sp.fd[0]);
  std::string error;
  ASSERT_TRUE(tx.send_record("{\"env\":\"cheetah\"}", &error)) << error;
  camera::FrameSocketReceiver rx(sp.fd[1], {kSide, kSide, camera::PixelFormat::kRgb24});
  ASSERT_TRUE(rx.configure(&error)) << error;
  EXPECT_EQ(rx.camera_record(), "{\"env\":\"cheetah\"}");
  ASSERT_TRUE(rx.activate(&error));
  camera::Frame f;
  EXPECT_EQ(rx.read(&f), camera::ReadResult::kNone);
  const std::vector<uint8_t> a = frame(1), b = frame(2);
  ASSERT_TRUE(tx.send(make_frame(a, 7, 1000), &error));
  ASSERT_TRUE(tx.send(make_frame(b, 8, 2000), &error));
  ASSERT_EQ(rx.read(&f), camera::ReadResult::kFrame);
  EXPECT_EQ(f.sequence, 8u);
  EXPECT_EQ(f.stamp_ns, 2000);
  EXPECT_EQ(std::memcmp(f.data, b.data(), b.size()), 0);
  EXPECT_EQ(rx.read(&f), camera::ReadResult::kNone);
}

TEST(FrameSocket, AFrameOfAnotherSizeIsAnErrorNamingBoth) {
  SocketPair sp;
  camera::FrameSocketSender tx;
  tx.adopt(sp.fd[0]);
  std::string error;
  ASSERT_TRUE(tx.send_record("{}", &error));
  camera::FrameSocketReceiver rx(sp.fd[1], {kSide, kSide, camera::PixelFormat::kRgb24});
  ASSERT_TRUE(rx.configure(&error)) << error;
  const std::vector<uint8_t> big(16 * 16 * 3, 0);
  ASSERT_TRUE(tx.send(make_frame(big, 1, 1, 16, 16), &error));
  camera::Frame f;
  EXPECT_EQ(rx.read(&f), camera::ReadResult::kError);
  EXPECT_NE(std::string(rx.last_error()).find("a 16x16 frame"), std::string::npos)
      << rx.last_error();
  EXPECT_NE(std::string(rx.last_error()).find("expected 8x8"), std::string::npos);
}

TEST(FrameSocket, ASenderThatCloses) {
  SocketPair sp;
  std::string error;
  {
    camera::FrameSocketSender tx;
    tx.adopt(sp.fd[0]);
    ASSERT_TRUE(tx.send_record("{}", &error));
  }  // closed
  camera::FrameSocketReceiver rx(sp.fd[1], {kSide, kSide, camera::PixelFormat::kRgb24});
  ASSERT_TRUE(rx.configure(&error)) << error;
  camera::Frame f;
  EXPECT_EQ(rx.read(&f), camera::ReadResult::kError);
  EXPECT_NE(std::string(rx.last_error()).find("closed"), std::string::npos) << rx.last_error();
}

TEST(FrameSocket, NoSenderIsOneClearErrorNamingThePath) {
  camera::FrameSocketReceiver rx(temp("no-such.sock"), {kSide, kSide, camera::PixelFormat::kRgb24});
  std::string error;
  EXPECT_FALSE(rx.configure(&error));
  EXPECT_NE(error.find("no-such.sock"), std::string::npos) << error;
  EXPECT_NE(error.find("connect"), std::string::npos) << error;
}

}  // namespace
}  // namespace dodont::runner
