// A video of a simbus run: the robot rendered at fixed simulated-time intervals with the trainer's
// EGL offscreen renderer, written with the trainer's OpenCV video writer when the run ends.
//
// The bus loop only copies the state (qpos, qvel, act, time) into a fixed ring of snapshots when
// a frame time has passed; a second thread owns the EGL context and renders them, so rendering
// (milliseconds per frame on llvmpipe) never delays a reply. A snapshot that finds the ring full
// is dropped and counted (real time on a busy machine); in lockstep the loop waits for a free slot
// instead, so a lockstep video has every frame.
#pragma once

#include <mujoco/mujoco.h>

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace dodont::simbus {

struct VideoOptions {
  std::string path;          // .mp4 (H.264), .mkv (FFV1) or .avi (MJPG)
  std::string camera;        // a <camera> of the model or "follow:<body>"; "" = the robot's default
  std::string robot;         // robot name for the default camera (cheetah, quadruped, point_mass)
  double fps = 25.0;         // frames per simulated second
  int size = 256;            // width = height, at most the model's offscreen buffer
  double max_seconds = 600;  // simulated seconds recorded at most (frames are kept in memory)
};

class VideoRecorder {
 public:
  static constexpr int kSlots = 16;

  VideoRecorder() = default;
  VideoRecorder(const VideoRecorder&) = delete;
  VideoRecorder& operator=(const VideoRecorder&) = delete;
  ~VideoRecorder();

  // Checks the options, starts the render thread and waits until its EGL context and MuJoCo
  // render context exist. False with one line in *error (bad extension, size, camera, no EGL).
  bool open(const mjModel* m, const VideoOptions& options, bool wait_for_slots, std::string* error);
  // Called after every service(): snapshots d once per frame time it has passed. No allocation.
  void offer(const mjData* d);
  // Renders what is queued, stops the thread and writes the file. False with one line.
  bool finish(std::string* error);

  uint64_t frames() const { return frames_; }  // rendered
  uint64_t dropped() const { return dropped_; }
  int size() const { return options_.size; }

 private:
  struct Snapshot {
    std::vector<double> qpos, qvel, act;
    double time = 0;
  };
  void render_thread();

  const mjModel* m_ = nullptr;
  VideoOptions options_;
  bool wait_ = false;
  double next_t_ = 0;
  uint64_t max_frames_ = 0, offered_ = 0;
  std::vector<Snapshot> ring_;
  int head_ = 0, count_ = 0;
  bool stop_ = false, ready_ = false;
  std::string thread_error_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::thread thread_;
  std::vector<uint8_t> rgb_;  // rendered frames, back to back (render thread until joined)
  uint64_t frames_ = 0, dropped_ = 0;
};

}  // namespace dodont::simbus
