// dodont-simbus --video: a short lockstep run of the simulated cheetah rendered through the video
// plugin (the trainer's EGL renderer on the recorder's thread, the trainer's OpenCV writer) as
// dodont-simbus loads it, written as a video that OpenCV reads back with the expected frame count
// and size.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <opencv2/videoio.hpp>
#include <string>

#include "protocol/mit/codec.h"
#include "rig.h"
#include "video_plugin.h"

namespace dodont::simbus {
namespace {

std::string plugin_path() {
  const char* dir = std::getenv("DODONT_BINARY_DIR");
  return std::string(dir != nullptr ? dir : ".") + "/lib/dodont/libdodont_simbus_video.so";
}

std::filesystem::path temp_file(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("dodont_simbus_video_" + std::to_string(::getpid()) + "_" + name);
}

struct Clip {
  int frames = 0, width = 0, height = 0;
  double first_last_diff = 0;  // mean absolute pixel difference, first vs last frame
  double spread = 0;           // pixel standard deviation of the last frame
};

Clip read_back(const std::filesystem::path& path) {
  Clip c;
  cv::VideoCapture cap(path.string(), cv::CAP_FFMPEG);
  EXPECT_TRUE(cap.isOpened()) << path;
  c.width = static_cast<int>(cap.get(cv::CAP_PROP_FRAME_WIDTH));
  c.height = static_cast<int>(cap.get(cv::CAP_PROP_FRAME_HEIGHT));
  cv::Mat first, frame, last;
  while (cap.read(frame)) {
    if (c.frames++ == 0) first = frame.clone();
    last = frame.clone();
  }
  if (c.frames > 0) {
    cv::Mat diff;
    cv::absdiff(first, last, diff);
    c.first_last_diff = cv::mean(diff)[0];
    cv::Scalar mean, sd;
    cv::meanStdDev(last, mean, sd);
    c.spread = sd[0];
  }
  return c;
}

// Lockstep: each cycle sends one zero-gain command per motor (the motors stay in menu mode, so
// the cheetah falls from its model pose) and the recorder is offered the state after it.
TEST(SimbusVideo, LockstepRunWritesEveryFrameAtTheRequestedSize) {
  test::Rig rig;
  SimOptions so;
  so.lockstep = true;
  ASSERT_EQ(rig.setup("cheetah", "cheetah", so), "");
  const std::filesystem::path out = temp_file("run.mkv");
  VideoOptions vo;
  vo.path = out.string();
  vo.robot = "cheetah";
  vo.fps = 25;
  vo.size = 96;
  VideoPlugin rec;
  std::string error;
  ASSERT_TRUE(rec.open(plugin_path(), rig.sim.model(), vo, true, &error)) << error;
  uint8_t zero[8];
  mit::pack_command(mit::CommandRaw{}, zero);
  const int64_t period = rig.profile.timing.period_ns;
  rec.offer(rig.sim.data());
  for (int cycle = 0; cycle < 501; ++cycle) {  // 500 physics cycles: 1.000 s
    for (int i = 0; i < rig.profile.motor_count; ++i) rig.send(i, zero, 8);
    rig.sim.service(rig.now);
    rec.offer(rig.sim.data());
    for (int b = 0; b < rig.profile.bus_count; ++b) rig.replies(b);
    rig.set_time(rig.now + period);
  }
  const double t_end = rig.sim.sim_time_s();
  EXPECT_NEAR(t_end, 1.0, 1e-9);
  ASSERT_TRUE(rec.finish(&error)) << error;
  const int expected = static_cast<int>(std::floor(t_end * vo.fps + 1e-6)) + 1;  // t = 0 included
  EXPECT_EQ(expected, 26);
  EXPECT_EQ(rec.frames(), static_cast<uint64_t>(expected));
  EXPECT_EQ(rec.dropped(), 0u);
  const Clip c = read_back(out);
  EXPECT_EQ(c.frames, expected);
  EXPECT_EQ(c.width, 96);
  EXPECT_EQ(c.height, 96);
  EXPECT_GT(c.spread, 5.0);           // a scene, not a blank frame
  EXPECT_GT(c.first_last_diff, 0.5);  // the robot fell: the frames differ
  std::filesystem::remove(out);
}

TEST(SimbusVideo, BadOptionsAreOneClearErrorBeforeTheRun) {
  test::Rig rig;
  ASSERT_EQ(rig.setup("cheetah", "cheetah"), "");
  std::string error;
  VideoOptions vo;
  vo.robot = "cheetah";
  vo.path = temp_file("run.gif").string();
  VideoPlugin a;
  EXPECT_FALSE(a.open(plugin_path(), rig.sim.model(), vo, true, &error));
  EXPECT_NE(error.find(".mp4, .mkv or .avi"), std::string::npos) << error;
  vo.path = temp_file("run.mp4").string();
  vo.camera = "no_such_camera";
  VideoPlugin b;
  EXPECT_FALSE(b.open(plugin_path(), rig.sim.model(), vo, true, &error));
  EXPECT_NE(error.find("no_such_camera"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);
  vo.camera = "";
  vo.size = 512;  // above the model's 256 x 256 offscreen buffer
  VideoPlugin c;
  EXPECT_FALSE(c.open(plugin_path(), rig.sim.model(), vo, true, &error));
  EXPECT_NE(error.find("offscreen buffer"), std::string::npos) << error;
  EXPECT_FALSE(std::filesystem::exists(vo.path));
  VideoPlugin d;
  EXPECT_FALSE(d.open("/nonexistent/libdodont_simbus_video.so", rig.sim.model(), vo, true, &error));
  EXPECT_NE(error.find("cannot load the video plugin"), std::string::npos) << error;
}

}  // namespace
}  // namespace dodont::simbus
