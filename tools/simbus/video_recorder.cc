// Snapshot ring, render thread and video file of a simbus run (see video_recorder.h).
#include "video_recorder.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <filesystem>

#include "render/renderer.h"
#include "video/video_io.h"

namespace dodont::simbus {
namespace {

bool video_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".mp4" || ext == ".mkv" || ext == ".avi";
}

}  // namespace

VideoRecorder::~VideoRecorder() {
  if (thread_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
}

bool VideoRecorder::open(const mjModel* m, const VideoOptions& options, bool wait_for_slots,
                         std::string* error) {
  if (!video_extension(options.path)) {
    *error = "--video " + options.path + ": the file must end in .mp4, .mkv or .avi";
    return false;
  }
  const std::filesystem::path dir = std::filesystem::path(options.path).parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir)) {
    *error = "--video " + options.path + ": no directory " + dir.string();
    return false;
  }
  if (!(options.fps > 0 && options.fps <= 1000)) {
    *error = "--video-fps must be in (0, 1000]";
    return false;
  }
  m_ = m;
  options_ = options;
  wait_ = wait_for_slots;
  next_t_ = 0;
  max_frames_ = static_cast<uint64_t>(std::floor(options.max_seconds * options.fps)) + 1;
  ring_.resize(kSlots);
  for (Snapshot& s : ring_) {
    s.qpos.resize(static_cast<size_t>(m->nq));
    s.qvel.resize(static_cast<size_t>(m->nv));
    s.act.resize(static_cast<size_t>(m->na));
  }
  thread_ = std::thread([this] { render_thread(); });
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [this] { return ready_ || !thread_error_.empty(); });
  if (!thread_error_.empty()) {
    *error = "--video: " + thread_error_;
    lock.unlock();
    thread_.join();
    return false;
  }
  return true;
}

void VideoRecorder::offer(const mjData* d) {
  while (d->time + 1e-9 >= next_t_ && offered_ < max_frames_) {
    next_t_ = static_cast<double>(++offered_) / options_.fps;
    std::unique_lock<std::mutex> lock(mu_);
    if (count_ == kSlots) {
      if (!wait_) {
        ++dropped_;
        continue;
      }
      cv_.wait(lock, [this] { return count_ < kSlots || !thread_error_.empty(); });
      if (!thread_error_.empty()) return;
    }
    Snapshot& s = ring_[static_cast<size_t>((head_ + count_) % kSlots)];
    std::copy(d->qpos, d->qpos + m_->nq, s.qpos.begin());
    std::copy(d->qvel, d->qvel + m_->nv, s.qvel.begin());
    std::copy(d->act, d->act + m_->na, s.act.begin());
    s.time = d->time;
    ++count_;
    lock.unlock();
    cv_.notify_all();
  }
}

void VideoRecorder::render_thread() {
  // The EGL context is current in this thread only: it is created, used and freed here.
  std::unique_ptr<render::Renderer> renderer;
  mjData* d = nullptr;
  try {
    render::RenderConfig rc;
    rc.width = rc.height = options_.size;
    rc.camera = options_.camera.empty() ? render::default_camera(options_.robot)
                                        : render::CameraSpec{options_.camera};
    renderer = std::make_unique<render::Renderer>(m_, rc);
    d = mj_makeData(m_);
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mu_);
    thread_error_ = e.what();
    cv_.notify_all();
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    ready_ = true;
  }
  cv_.notify_all();
  for (;;) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [this] { return count_ > 0 || stop_; });
    if (count_ == 0) break;  // stopped and drained
    const Snapshot& s = ring_[static_cast<size_t>(head_)];
    std::copy(s.qpos.begin(), s.qpos.end(), d->qpos);
    std::copy(s.qvel.begin(), s.qvel.end(), d->qvel);
    std::copy(s.act.begin(), s.act.end(), d->act);
    d->time = s.time;
    head_ = (head_ + 1) % kSlots;
    --count_;
    lock.unlock();
    cv_.notify_all();
    mj_forward(m_, d);
    const size_t at = rgb_.size();
    rgb_.resize(at + renderer->frame_bytes());
    try {
      renderer->render(d, std::span<uint8_t>(rgb_.data() + at, renderer->frame_bytes()));
    } catch (const std::exception& e) {
      rgb_.resize(at);
      std::lock_guard<std::mutex> guard(mu_);
      thread_error_ = e.what();
      cv_.notify_all();
      break;
    }
    ++frames_;
  }
  mj_deleteData(d);
}

bool VideoRecorder::finish(std::string* error) {
  if (!thread_.joinable()) {
    *error = "--video: the recorder was not opened";
    return false;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
  if (!thread_error_.empty()) {
    *error = "--video: " + thread_error_;
    return false;
  }
  if (frames_ == 0) {
    *error = "--video " + options_.path + ": no frame was rendered (the run had no physics)";
    return false;
  }
  try {
    video::write_video(options_.path, rgb_.data(), static_cast<size_t>(frames_), options_.size,
                       options_.size, options_.fps);
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  return true;
}

}  // namespace dodont::simbus
