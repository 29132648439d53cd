// EGL surfaceless context and MuJoCo mjr_* rendering into 64 x 64 RGB frames.
#include "render/renderer.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "envs/robot_model.h"

namespace dodont::render {
namespace {

std::string egl_error(const char* what) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "%s failed (EGL error 0x%04x)", what, eglGetError());
  return buf;
}

// The floor's half extent in x and y for Floor::kGradient (the render copy only): the texture
// spans it once, so its 256 texels cover 0.31 m each here instead of 0.78 m over the cheetah's
// 200 m plane.
constexpr double kGradientFloorHalf = 40.0;

// Floor::kGradient: the first plane geom of the world body gets its texture recoloured to span
// the plane once: colour by position (tanh over 12 m: most of the change within the +-20 m the
// robots travel), brightness by 1 m checker squares.
void recolour_floor(mjModel* m) {
  int plane = -1;
  for (int g = 0; g < m->ngeom && plane < 0; ++g) {
    if (m->geom_type[g] == mjGEOM_PLANE && m->geom_bodyid[g] == 0) plane = g;
  }
  const int mat = plane < 0 ? -1 : m->geom_matid[plane];
  const int tex = mat < 0 ? -1 : m->mat_texid[mat];
  if (tex < 0 || m->tex_type[tex] != mjTEXTURE_2D) {
    throw RenderError("floor 'gradient': the model has no floor plane with a 2d texture");
  }
  for (int k = 0; k < 2; ++k) {
    m->geom_size[3 * plane + k] = std::min<mjtNum>(m->geom_size[3 * plane + k], kGradientFloorHalf);
    m->mat_texrepeat[2 * mat + k] = 1.0f;
  }
  m->mat_texuniform[mat] = 0;
  const int w = m->tex_width[tex], h = m->tex_height[tex];
  const double half_x = m->geom_size[3 * plane], half_y = m->geom_size[3 * plane + 1];
  mjtByte* rgb = m->tex_rgb + m->tex_adr[tex];
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      // Texel centres across the plane; texture rows run along +y.
      const double x = (2.0 * (c + 0.5) / w - 1.0) * half_x;
      const double y = (2.0 * (r + 0.5) / h - 1.0) * half_y;
      const double t = 0.5 + 0.5 * std::tanh(x / 12.0), u = 0.5 + 0.5 * std::tanh(y / 12.0);
      const bool light =
          (static_cast<long>(std::floor(x)) + static_cast<long>(std::floor(y))) % 2 != 0;
      const double v = light ? 1.0 : 0.7;
      const double colour[3] = {0.15 + 0.75 * t, 0.2 + 0.5 * u, 0.9 - 0.75 * t};
      for (int ch = 0; ch < 3; ++ch) {
        rgb[3 * (static_cast<size_t>(r) * w + c) + ch] =
            static_cast<mjtByte>(std::lround(255.0 * v * colour[ch]));
      }
    }
  }
}

}  // namespace

const char* floor_name(Floor f) {
  return f == Floor::kGradient ? "gradient" : "model";
}

bool floor_from_name(const std::string& name, Floor* f) {
  if (name == "model")
    *f = Floor::kModel;
  else if (name == "gradient")
    *f = Floor::kGradient;
  else
    return false;
  return true;
}

CameraSpec default_camera(const std::string& robot_name) {
  if (robot_name == "cheetah") return {"side", 0.0};
  if (robot_name == "quadruped") return {"y", 0.0};
  if (robot_name == "point_mass") return {"follow:torso", 2.0, 0.25};
  throw RenderError("no default camera for robot '" + robot_name + "'");
}

struct Renderer::Egl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  EGLSurface surface = EGL_NO_SURFACE;
};

Renderer::Renderer(const mjModel* m, const RenderConfig& config)
    : m_(m), config_(config), egl_(std::make_unique<Egl>()) {
  envs::install_mujoco_handlers();
  if (config.width < 1 || config.height < 1 || config.width > m->vis.global.offwidth ||
      config.height > m->vis.global.offheight) {
    throw RenderError("render size " + std::to_string(config.width) + "x" +
                      std::to_string(config.height) + " is outside the model's offscreen buffer " +
                      std::to_string(m->vis.global.offwidth) + "x" +
                      std::to_string(m->vis.global.offheight));
  }
  if (config.floor == Floor::kGradient) {
    own_model_.reset(mj_copyModel(nullptr, m));
    recolour_floor(own_model_.get());
    m_ = own_model_.get();
  }
  // Camera first: a bad name fails before any GL work.
  mjv_defaultCamera(&camera_);
  const std::string& cam = config.camera.name;
  if (cam.rfind("follow:", 0) == 0) {
    follow_body_ = mj_name2id(m, mjOBJ_BODY, cam.substr(7).c_str());
    if (follow_body_ < 0) throw RenderError("camera '" + cam + "': the model has no such body");
    camera_.type = mjCAMERA_FREE;
    camera_.distance = config.camera.distance;
    camera_.elevation = -90.0;
    camera_.azimuth = 90.0;
  } else {
    const int id = mj_name2id(m, mjOBJ_CAMERA, cam.c_str());
    if (id < 0) throw RenderError("the model has no camera '" + cam + "'");
    camera_.type = mjCAMERA_FIXED;
    camera_.fixedcamid = id;
  }

  // EGL on Mesa's surfaceless platform: no X, no /dev/dri needed
  // (docs/facts/mujoco-rendering.md §2.2).
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_platform_display == nullptr) {
    throw RenderError("EGL has no eglGetPlatformDisplayEXT (is Mesa's libEGL installed?)");
  }
  egl_->display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  EGLint major = 0, minor = 0;
  if (egl_->display == EGL_NO_DISPLAY || !eglInitialize(egl_->display, &major, &minor)) {
    throw RenderError(egl_error("eglInitialize on the surfaceless platform"));
  }
  const EGLint config_attribs[] = {EGL_SURFACE_TYPE,
                                   EGL_PBUFFER_BIT,
                                   EGL_RENDERABLE_TYPE,
                                   EGL_OPENGL_BIT,
                                   EGL_RED_SIZE,
                                   8,
                                   EGL_GREEN_SIZE,
                                   8,
                                   EGL_BLUE_SIZE,
                                   8,
                                   EGL_ALPHA_SIZE,
                                   8,
                                   EGL_DEPTH_SIZE,
                                   24,
                                   EGL_STENCIL_SIZE,
                                   8,
                                   EGL_NONE};
  EGLConfig egl_config;
  EGLint n = 0;
  if (!eglChooseConfig(egl_->display, config_attribs, &egl_config, 1, &n) || n < 1) {
    throw RenderError(egl_error("eglChooseConfig (RGBA8, depth 24, pbuffer, desktop GL)"));
  }
  // Desktop GL without version attributes gives a compatibility profile, which MuJoCo needs.
  if (!eglBindAPI(EGL_OPENGL_API)) throw RenderError(egl_error("eglBindAPI(EGL_OPENGL_API)"));
  egl_->context = eglCreateContext(egl_->display, egl_config, EGL_NO_CONTEXT, nullptr);
  if (egl_->context == EGL_NO_CONTEXT) throw RenderError(egl_error("eglCreateContext"));
  const EGLint pbuffer_attribs[] = {EGL_WIDTH, config.width, EGL_HEIGHT, config.height, EGL_NONE};
  egl_->surface = eglCreatePbufferSurface(egl_->display, egl_config, pbuffer_attribs);
  if (egl_->surface == EGL_NO_SURFACE) throw RenderError(egl_error("eglCreatePbufferSurface"));
  make_current();

  mjv_defaultScene(&scene_);
  mjv_defaultOption(&option_);
  mjr_defaultContext(&context_);
  mjv_makeScene(m_, &scene_, 2000);
  mjr_makeContext(m_, &context_, mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, &context_);
  if (context_.currentBuffer != mjFB_OFFSCREEN) {
    mjr_freeContext(&context_);
    mjv_freeScene(&scene_);
    throw RenderError("MuJoCo could not select its offscreen framebuffer");
  }
  scene_.flags[mjRND_SHADOW] = 0;
  scene_.flags[mjRND_REFLECTION] = 0;
  flipped_ = std::make_unique<uint8_t[]>(frame_bytes());
}

Renderer::~Renderer() {
  if (egl_->context != EGL_NO_CONTEXT) {
    make_current();
    mjr_freeContext(&context_);
    mjv_freeScene(&scene_);
    eglMakeCurrent(egl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(egl_->display, egl_->context);
  }
  if (egl_->surface != EGL_NO_SURFACE) eglDestroySurface(egl_->display, egl_->surface);
  // The display is shared by every Renderer of the process; eglTerminate would pull it from
  // under the others.
}

void Renderer::make_current() {
  if (eglGetCurrentContext() == egl_->context) return;
  if (!eglMakeCurrent(egl_->display, egl_->surface, egl_->surface, egl_->context)) {
    throw RenderError(egl_error("eglMakeCurrent"));
  }
}

void Renderer::render(const mjData* d, std::span<uint8_t> rgb) {
  if (rgb.size() != frame_bytes()) {
    throw RenderError("render: buffer of " + std::to_string(rgb.size()) + " bytes, frame needs " +
                      std::to_string(frame_bytes()));
  }
  make_current();
  if (follow_body_ >= 0) {
    // World-frame velocity of the body (rotation in [0..2], translation in [3..5]); cvel is
    // up to date after mj_forward / mj_step, as render() requires.
    mjtNum vel[6] = {0, 0, 0, 0, 0, 0};
    if (config_.camera.lag != 0) {
      mj_objectVelocity(m_, d, mjOBJ_BODY, follow_body_, vel, 0);
    }
    for (int i = 0; i < 3; ++i) {
      camera_.lookat[i] = d->xpos[3 * follow_body_ + i] - config_.camera.lag * vel[3 + i];
    }
  }
  // mjv_updateScene reads d only; its signature predates const-correctness.
  mjv_updateScene(m_, const_cast<mjData*>(d), &option_, nullptr, &camera_, mjCAT_ALL, &scene_);
  const mjrRect viewport = {0, 0, config_.width, config_.height};
  mjr_render(viewport, &scene_, &context_);
  mjr_readPixels(flipped_.get(), nullptr, viewport, &context_);
  // OpenGL rows run bottom-up; frames run top-down.
  const size_t row = static_cast<size_t>(config_.width) * 3;
  for (int y = 0; y < config_.height; ++y) {
    std::memcpy(rgb.data() + static_cast<size_t>(y) * row,
                flipped_.get() + static_cast<size_t>(config_.height - 1 - y) * row, row);
  }
}

}  // namespace dodont::render
