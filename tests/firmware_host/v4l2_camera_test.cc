// V4l2Camera without a camera (the build machines have no /dev/video*): every failure before
// streaming is one line naming the device and the call. Real capture runs in the VM
// (tests/integration/camera/).
#include "camera/v4l2_camera.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace dodont::camera {
namespace {

const FrameFormat kVga{640, 480, PixelFormat::kYuyv};

std::string configure_error(const std::string& device, FrameFormat f = kVga) {
  V4l2Camera camera(device, f);
  std::string error;
  EXPECT_FALSE(camera.configure(&error));
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  EXPECT_STREQ(camera.last_error(), error.c_str());
  return error;
}

TEST(V4l2Camera, MissingDeviceIsOneLineNamingIt) {
  EXPECT_EQ(configure_error("/dev/no_such_video9"),
            "v4l2:/dev/no_such_video9: open: No such file or directory");
}

TEST(V4l2Camera, NotAVideoDevice) {
  const std::string file = ::testing::TempDir() + "v4l2_camera_test_file";
  std::ofstream(file) << "not a camera\n";
  EXPECT_EQ(configure_error(file),
            "v4l2:" + file + ": not a video device (not a character device)");
  // A character device that is no V4L2 device answers VIDIOC_QUERYCAP with ENOTTY.
  EXPECT_EQ(configure_error("/dev/null"),
            "v4l2:/dev/null: VIDIOC_QUERYCAP: Inappropriate ioctl for device (not a V4L2 device)");
  EXPECT_EQ(configure_error(""), "v4l2:: no device path given");
}

TEST(V4l2Camera, BadRequestsAreRefusedBeforeOpening) {
  EXPECT_EQ(configure_error("/dev/no_such_video9", {641, 480, PixelFormat::kYuyv}),
            "v4l2:/dev/no_such_video9: requested 641x480 YUYV: a YUYV width must be even");
  EXPECT_EQ(configure_error("/dev/no_such_video9", {0, 480, PixelFormat::kRgb24}),
            "v4l2:/dev/no_such_video9: requested size 0x480 RGB24: each side must be at least 1");
}

TEST(V4l2Camera, LifecycleOutOfOrder) {
  V4l2Camera camera("/dev/no_such_video9", kVga);
  EXPECT_STREQ(camera.name(), "v4l2:/dev/no_such_video9");
  EXPECT_EQ(camera.format(), kVga);
  EXPECT_EQ(camera.fd(), -1);
  std::string error;
  EXPECT_FALSE(camera.activate(&error));
  EXPECT_EQ(error, "v4l2:/dev/no_such_video9: activate: not configured");
  Frame f;
  EXPECT_EQ(camera.read(&f), ReadResult::kError);
  EXPECT_STREQ(camera.last_error(),
               "v4l2:/dev/no_such_video9: read: not streaming (activate() first)");
  camera.deactivate();  // harmless when not streaming
}

}  // namespace
}  // namespace dodont::camera
