// Where the instruction network's training videos were filmed: the robot, camera, its mode, the
// follow camera's distance and lag, the frame size and the floor. dodont-render writes it beside
// each video (NAME.camera.json), `dodont-train instruction` stores it in the checkpoint (metadata
// `instruction.camera`, the same JSON) and the pixel scorer checks that it renders exactly that
// view: a network trained on one view scores another view's frames meaninglessly.
#pragma once

#include <mujoco/mujoco.h>

#include <filesystem>
#include <optional>
#include <string>

#include "render/renderer.h"

namespace dodont::instruction {

struct CameraRecord {
  std::string env;        // robot name ("cheetah", "point_mass", ...)
  std::string camera;     // render::CameraSpec::name ("side", "follow:torso")
  std::string mode;       // "follow", or the model camera's mode ("fixed", "trackcom", ...)
  double distance = 0.0;  // follow cameras: metres
  double lag = 0.0;       // follow cameras: seconds of velocity lag
  int width = 0, height = 0;
  std::string floor = "model";  // render::floor_name: "model" or "gradient"

  bool operator==(const CameraRecord&) const = default;
};

// The record of rendering env's model m with config.
CameraRecord camera_record(const mjModel* m, const std::string& env,
                           const render::RenderConfig& config);

// One-line JSON and back. from_json throws std::runtime_error naming `where` for bad text.
std::string to_json(const CameraRecord& r);
CameraRecord camera_record_from_json(const std::string& text, const std::string& where);

// NAME.camera.json for the video NAME.EXT.
std::filesystem::path camera_sidecar_path(const std::filesystem::path& video);
// Writes the sidecar (atomically); throws std::runtime_error naming the file.
void write_camera_sidecar(const std::filesystem::path& video, const CameraRecord& r);
// The sidecar's record, nullopt when the video has none; throws for an unreadable or bad one.
std::optional<CameraRecord> read_camera_sidecar(const std::filesystem::path& video);

// "" when `used` renders what `trained` describes, else the differing fields, e.g.
// "camera 'side' (trackcom) vs 'follow:torso' (follow), env cheetah vs point_mass".
std::string camera_mismatch(const CameraRecord& trained, const CameraRecord& used);

// A short description: "cheetah camera 'side' (trackcom) 64x64".
std::string describe(const CameraRecord& r);

}  // namespace dodont::instruction
