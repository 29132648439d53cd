// Finding and opening libdodont_simbus_video.so (see video_plugin.h).
#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "video_plugin.h"

namespace dodont::simbus {

std::string default_video_plugin_path() {
  const char* env = std::getenv("DODONT_SIMBUS_VIDEO_PLUGIN");
  if (env != nullptr && *env != '\0') return env;
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::filesystem::path dir = ec ? std::filesystem::path(".") : exe.parent_path();
  return (dir / ".." / "lib" / "dodont" / "libdodont_simbus_video.so").lexically_normal().string();
}

VideoPlugin::~VideoPlugin() {
  if (recorder_ != nullptr) {
    std::string ignored;
    finish(&ignored);
  }
  // The library stays loaded: the recorder's thread-local and EGL state may outlive a dlclose.
}

bool VideoPlugin::open(const std::string& plugin_path, const mjModel* m, const VideoOptions& o,
                       bool wait_for_slots, std::string* error) {
  lib_ = dlopen(plugin_path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (lib_ == nullptr) {
    const char* why = dlerror();
    *error = "--video: cannot load the video plugin " + plugin_path + ": " +
             (why != nullptr ? why : "unknown error");
    return false;
  }
  auto open_fn = reinterpret_cast<decltype(&dodont_simbus_video_open)>(
      dlsym(lib_, "dodont_simbus_video_open"));
  offer_ = reinterpret_cast<decltype(&dodont_simbus_video_offer)>(
      dlsym(lib_, "dodont_simbus_video_offer"));
  finish_ = reinterpret_cast<decltype(&dodont_simbus_video_finish)>(
      dlsym(lib_, "dodont_simbus_video_finish"));
  if (open_fn == nullptr || offer_ == nullptr || finish_ == nullptr) {
    *error = "--video: " + plugin_path + " is not a dodont-simbus video plugin";
    return false;
  }
  char err[512] = "";
  recorder_ = open_fn(m, &o, wait_for_slots ? 1 : 0, err, sizeof err);
  if (recorder_ == nullptr) {
    *error = err;
    return false;
  }
  return true;
}

bool VideoPlugin::finish(std::string* error) {
  if (recorder_ == nullptr) {
    *error = "--video: the recorder was not opened";
    return false;
  }
  char err[512] = "";
  const int ok = finish_(recorder_, &frames_, &dropped_, err, sizeof err);
  recorder_ = nullptr;
  if (ok == 0) *error = err;
  return ok != 0;
}

}  // namespace dodont::simbus
