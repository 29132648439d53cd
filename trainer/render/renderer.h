// MuJoCo offscreen rendering through EGL surfaceless Mesa (llvmpipe): RGB frames of a robot's state
// at the instruction network's camera and resolution (64 x 64 by default).
//
// Why EGL and only EGL: MuJoCo 2.2.2's bundled glad loader takes every GL entry point from the
// first of eglGetProcAddress / OSMesaGetProcAddress it finds in the process, so anything linking
// this library must not also link OSMesa's loader first (docs/facts/mujoco-rendering.md §2.1).
#pragma once

#include <mujoco/mujoco.h>

#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>

namespace dodont::render {

// Every render failure (no EGL display, no context, unknown camera, size above the model's
// offscreen buffer); what() is one line.
class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Where the camera is. A fixed camera of the model is used as is (its own mode, e.g. trackcom);
// "follow:<body>" is a free camera looking from `distance` straight down (elevation -90,
// azimuth 90: +x to the right of the image, +y up) at the point `lag` seconds behind the body
// along its current velocity, p - lag * v, re-aimed every frame so a frame depends only on the
// state (no hidden camera filter). The lag is what a camera operator's or gimbal's delay does:
// the body sits ahead of the image centre in the direction it moves.
struct CameraSpec {
  std::string name;       // a <camera> of the model, or "follow:<body>"
  double distance = 2.0;  // follow cameras: metres from the body
  double lag = 0.0;       // follow cameras: seconds of velocity lag (0: the body stays centred)
};

// The camera the instruction network sees for a robot model name ("cheetah", "quadruped",
// "point_mass"): METRA's cheetah "side" and quadruped "y" cameras; for the point mass (whose MJCF
// has only a 12 m high overview where the 0.1 m ball covers about one pixel at 64 x 64) a follow
// camera 2 m above the ball (the ball spans about 8 pixels) lagging 0.25 s: at the top speed of
// 2 m/s the ball sits 0.5 m (about 19 pixels) ahead of the centre. Without the lag the ball stays
// centred and its direction shows only as 1-pixel shifts of the low-contrast 1 m floor checkers'
// edges, which a 64 x 64 network did not learn from 8 videos (val AUC 0.4-0.55).
CameraSpec default_camera(const std::string& robot_name);

// What the floor looks like. kModel: the MJCF's own (a low-contrast checker, the same
// everywhere, so a frame shows neither where the robot is nor, at 64 x 64, reliably which way the
// floor moves). kGradient: the paper's pixel setting (after METRA): the floor coloured along x
// (red towards +x, blue towards -x) and y (green), with 1 m checkers for motion, so position and
// direction show in the frames. Rendering only: the physics model is not touched.
enum class Floor { kModel, kGradient };
const char* floor_name(Floor f);                          // "model", "gradient"
bool floor_from_name(const std::string& name, Floor* f);  // false for an unknown name

struct RenderConfig {
  int width = 64;   // pixels; at most the model's visual/global offwidth
  int height = 64;  // pixels; at most offheight
  CameraSpec camera;
  Floor floor = Floor::kModel;
};

// One EGL context, MuJoCo scene and render context for one model. Not thread-safe: one Renderer
// per thread; the model must outlive it. Shadows, reflections and MSAA are off (5-20x faster on
// llvmpipe, docs/facts/mujoco-rendering.md §2.3); the look is the same for every frame, which is
// all the network needs.
class Renderer {
 public:
  // Creates the EGL surfaceless context and the MuJoCo render context (0.1-0.6 s). Throws
  // RenderError (also for Floor::kGradient on a model without a textured floor plane). Installs
  // MuJoCo error handlers that print one line and exit (MuJoCo's default waits for Enter).
  Renderer(const mjModel* m, const RenderConfig& config);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  int width() const { return config_.width; }
  int height() const { return config_.height; }
  // Bytes of one frame: height x width x 3.
  size_t frame_bytes() const { return static_cast<size_t>(config_.width) * config_.height * 3; }

  // Renders d's current state (its kinematics must be up to date: after mj_step / mj_forward)
  // into rgb: frame_bytes() bytes, RGB, rows top to bottom (the image as a video shows it).
  void render(const mjData* d, std::span<uint8_t> rgb);

 private:
  struct Egl;
  void make_current();

  const mjModel* m_;  // the model rendered: the caller's, or own_model_
  // Floor::kGradient: a copy with the floor's texture recoloured.
  std::unique_ptr<mjModel, void (*)(mjModel*)> own_model_{nullptr, mj_deleteModel};
  RenderConfig config_;
  std::unique_ptr<Egl> egl_;
  mjvScene scene_;
  mjvCamera camera_;
  mjvOption option_;
  mjrContext context_;
  int follow_body_ = -1;
  std::unique_ptr<uint8_t[]> flipped_;
};

}  // namespace dodont::render
