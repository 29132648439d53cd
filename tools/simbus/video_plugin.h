// --video as a plugin: the recorder (trainer renderer + OpenCV, hundreds of shared libraries) lives
// in libdodont_simbus_video.so, which dodont-simbus opens only when --video is given, so the
// simbus binary itself stays small enough for the SocketCAN test VM's initramfs and runs where
// neither EGL nor OpenCV is installed.
#pragma once

#include <mujoco/mujoco.h>

#include <cstdint>
#include <string>

#include "video_recorder.h"

// The plugin's C interface (video_plugin.cc). Errors: one line into err (err_len bytes).
extern "C" {
// The options cross as the C++ struct: plugin and binary come from the same build.
void* dodont_simbus_video_open(const mjModel* m, const dodont::simbus::VideoOptions* options,
                               int wait_for_slots, char* err, int err_len);
void dodont_simbus_video_offer(void* recorder, const mjData* d);
// Renders what is queued, writes the file and frees the recorder; 1 on success.
int dodont_simbus_video_finish(void* recorder, uint64_t* frames, uint64_t* dropped, char* err,
                               int err_len);
}

namespace dodont::simbus {

// Where the plugin is: <dir of the executable>/../lib/dodont/ (the build tree's bin/ and lib/, and
// the installed bin/ and lib/), unless $DODONT_SIMBUS_VIDEO_PLUGIN names the file.
std::string default_video_plugin_path();

// dlopen()s the plugin and forwards to it.
class VideoPlugin {
 public:
  VideoPlugin() = default;
  VideoPlugin(const VideoPlugin&) = delete;
  VideoPlugin& operator=(const VideoPlugin&) = delete;
  ~VideoPlugin();

  // Loads the plugin and opens a recorder (see VideoRecorder::open). False with one line.
  bool open(const std::string& plugin_path, const mjModel* m, const VideoOptions& options,
            bool wait_for_slots, std::string* error);
  void offer(const mjData* d) { offer_(recorder_, d); }
  bool finish(std::string* error);
  uint64_t frames() const { return frames_; }
  uint64_t dropped() const { return dropped_; }

 private:
  void* lib_ = nullptr;
  void* recorder_ = nullptr;
  decltype(&dodont_simbus_video_offer) offer_ = nullptr;
  decltype(&dodont_simbus_video_finish) finish_ = nullptr;
  uint64_t frames_ = 0, dropped_ = 0;
};

}  // namespace dodont::simbus
