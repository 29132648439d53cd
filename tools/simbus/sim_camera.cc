// SimCamera: the trainer's renderer at the instruction network's view, frames on bus time.
#include "sim_camera.h"

#include "render/renderer.h"

namespace dodont::simbus {

SimCamera::SimCamera() = default;
SimCamera::~SimCamera() = default;

bool SimCamera::open(const mjModel* m, const std::string& robot, const std::string& record_json,
                     int64_t period_ns, camera::FrameSocketSender* out, std::string* error) {
  try {
    const instruction::CameraRecord trained =
        instruction::camera_record_from_json(record_json, "instruction.camera");
    render::RenderConfig config;
    config.width = trained.width;
    config.height = trained.height;
    config.camera = render::default_camera(robot);
    if (!render::floor_from_name(trained.floor, &config.floor)) {
      *error = "instruction.camera: unknown floor '" + trained.floor + "'";
      return false;
    }
    const instruction::CameraRecord used = instruction::camera_record(m, robot, config);
    const std::string diff = instruction::camera_mismatch(trained, used);
    if (!diff.empty()) {
      *error = "simbus camera: the instruction network was trained on another view: " + diff;
      return false;
    }
    renderer_ = std::make_unique<render::Renderer>(m, config);
    record_ = instruction::to_json(used);
  } catch (const std::exception& e) {
    *error = std::string("simbus camera: ") + e.what();
    return false;
  }
  width_ = renderer_->width();
  height_ = renderer_->height();
  rgb_.assign(renderer_->frame_bytes(), 0);
  period_ns_ = period_ns;
  next_ns_ = INT64_MIN;
  sequence_ = 0;
  out_ = out;
  return out_ == nullptr || out_->send_record(record_, error);
}

bool SimCamera::offer(const mjData* d, int64_t bus_ns, std::string* error) {
  if (bus_ns < next_ns_) return true;
  next_ns_ = (next_ns_ == INT64_MIN ? bus_ns : next_ns_) + period_ns_;
  renderer_->render(d, rgb_);
  if (keep_) kept_.insert(kept_.end(), rgb_.begin(), rgb_.end());
  camera::Frame f;
  f.data = rgb_.data();
  f.format = {width_, height_, camera::PixelFormat::kRgb24};
  f.stamp_ns = bus_ns;
  f.sequence = sequence_++;
  return out_ == nullptr || out_->send(f, error);
}

}  // namespace dodont::simbus
