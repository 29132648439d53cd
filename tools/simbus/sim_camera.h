// A camera on the simulated robot: renders the simbus's physics state with the trainer's EGL
// renderer, at the view the instruction network was trained on (its camera record:
// trainer/instruction/camera_record.h), and hands the frames to the robot host through a
// camera::FrameSocketSender, as dodont-run's --camera simbus:PATH reads them.
//
// Synchronous: offer() renders in the caller's thread when a frame is due, so a lockstep run sees
// every frame before the runner step at the same bus time (1-5 ms per 64x64 frame on llvmpipe).
#pragma once

#include <mujoco/mujoco.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "camera/frame_socket.h"
#include "instruction/camera_record.h"

namespace dodont::render {
class Renderer;
}

namespace dodont::simbus {

class SimCamera {
 public:
  SimCamera();
  ~SimCamera();
  SimCamera(const SimCamera&) = delete;
  SimCamera& operator=(const SimCamera&) = delete;

  // record_json: the model's instruction.camera (size, floor, view); renders the robot's default
  // camera (render::default_camera, what dodont-render filmed) and refuses a record that names
  // another view. A frame every period_ns of bus time. out may be null (frames() only). False
  // with one line.
  bool open(const mjModel* m, const std::string& robot, const std::string& record_json,
            int64_t period_ns, camera::FrameSocketSender* out, std::string* error);
  // After every simbus service: renders d and sends it when bus_ns has reached the next frame
  // time. False with one line when the socket failed.
  bool offer(const mjData* d, int64_t bus_ns, std::string* error);

  // The record of what this camera renders (JSON, as it was sent).
  const std::string& record() const { return record_; }
  int width() const { return width_; }
  int height() const { return height_; }
  uint64_t frames() const { return sequence_; }
  // Keep every rendered frame in memory as well (calibration); kept() holds them back to back.
  void keep_frames(bool keep) { keep_ = keep; }
  const std::vector<uint8_t>& kept() const { return kept_; }

 private:
  std::unique_ptr<render::Renderer> renderer_;
  camera::FrameSocketSender* out_ = nullptr;
  std::string record_;
  int width_ = 0, height_ = 0;
  int64_t period_ns_ = 0, next_ns_ = INT64_MIN;
  uint64_t sequence_ = 0;
  std::vector<uint8_t> rgb_, kept_;
  bool keep_ = false;
};

}  // namespace dodont::simbus
