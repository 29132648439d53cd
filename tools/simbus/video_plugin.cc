// The C interface of libdodont_simbus_video.so over VideoRecorder (see video_plugin.h).
#include <cstdio>
#include <exception>
#include <string>

#include "video_plugin.h"

namespace {

void put_error(const std::string& message, char* err, int err_len) {
  if (err != nullptr && err_len > 0)
    std::snprintf(err, static_cast<size_t>(err_len), "%s", message.c_str());
}

}  // namespace

extern "C" {

void* dodont_simbus_video_open(const mjModel* m, const dodont::simbus::VideoOptions* options,
                               int wait_for_slots, char* err, int err_len) {
  try {
    auto* r = new dodont::simbus::VideoRecorder();
    std::string error;
    if (!r->open(m, *options, wait_for_slots != 0, &error)) {
      delete r;
      put_error(error, err, err_len);
      return nullptr;
    }
    return r;
  } catch (const std::exception& e) {
    put_error(std::string("--video: ") + e.what(), err, err_len);
    return nullptr;
  }
}

void dodont_simbus_video_offer(void* recorder, const mjData* d) {
  static_cast<dodont::simbus::VideoRecorder*>(recorder)->offer(d);
}

int dodont_simbus_video_finish(void* recorder, uint64_t* frames, uint64_t* dropped, char* err,
                               int err_len) {
  auto* r = static_cast<dodont::simbus::VideoRecorder*>(recorder);
  std::string error;
  bool ok = false;
  try {
    ok = r->finish(&error);
  } catch (const std::exception& e) {
    error = std::string("--video: ") + e.what();
  }
  *frames = r->frames();
  *dropped = r->dropped();
  delete r;
  if (!ok) put_error(error, err, err_len);
  return ok ? 1 : 0;
}

}  // extern "C"
