// OpenCV (FFMPEG backend) video reading and writing for the instruction network's datasets.
#include "video/video_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <system_error>

namespace dodont::video {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool is_video_extension(const std::filesystem::path& p) {
  static const char* kExt[] = {".mp4", ".avi", ".mkv", ".mov", ".webm", ".m4v"};
  const std::string e = lower(p.extension().string());
  for (const char* k : kExt) {
    if (e == k) return true;
  }
  return false;
}

// Centre crop to the target aspect ratio, then resize: no distortion of the body's shape.
void to_target(const cv::Mat& bgr, int height, int width, cv::Mat* rgb_out) {
  const double target = static_cast<double>(width) / height;
  int cw = bgr.cols, ch = bgr.rows;
  if (static_cast<double>(cw) / ch > target) {
    cw = std::max(1, static_cast<int>(ch * target + 0.5));
  } else {
    ch = std::max(1, static_cast<int>(cw / target + 0.5));
  }
  const cv::Mat crop = bgr(cv::Rect((bgr.cols - cw) / 2, (bgr.rows - ch) / 2, cw, ch));
  cv::Mat resized;
  if (cw == width && ch == height) {
    resized = crop;
  } else {
    cv::resize(crop, resized, cv::Size(width, height), 0, 0,
               cw >= width ? cv::INTER_AREA : cv::INTER_LINEAR);
  }
  cv::cvtColor(resized, *rgb_out, cv::COLOR_BGR2RGB);
}

}  // namespace

Video read_video(const std::filesystem::path& path, int height, int width, size_t min_frames) {
  const std::string name = path.string();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw VideoError(name + ": no such video file");
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw VideoError(name + ": not a regular file");
  }
  if (std::filesystem::file_size(path, ec) == 0) throw VideoError(name + ": the file is empty");
  // OpenCV says only "cannot open" for a file it may not read: ask the system for the reason.
  if (std::FILE* f = std::fopen(name.c_str(), "rb")) {
    std::fclose(f);
  } else {
    throw VideoError(name + ": cannot read it: " + std::strerror(errno));
  }
  // FFmpeg prints its own lines for a corrupt file ("EBML header parsing failed"); the error
  // thrown below names the file in one line, so FFmpeg stays quiet unless the user sets the level
  // (OpenCV reads this once, when its FFmpeg backend first opens a file; -8 is AV_LOG_QUIET).
  setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", /*overwrite=*/0);
  cv::VideoCapture cap;
  // FFMPEG explicitly: other backends (GStreamer) print to the console and are slow to open.
  if (!cap.open(name, cv::CAP_FFMPEG) || !cap.isOpened()) {
    throw VideoError(name + ": OpenCV's FFMPEG backend cannot open it (not a video, or corrupt)");
  }
  Video v;
  v.path = name;
  v.height = height;
  v.width = width;
  cv::Mat frame, rgb;
  while (cap.read(frame)) {
    if (frame.empty()) break;
    if (frame.type() == CV_8UC1) cv::cvtColor(frame, frame, cv::COLOR_GRAY2BGR);
    if (frame.type() == CV_8UC4) cv::cvtColor(frame, frame, cv::COLOR_BGRA2BGR);
    if (frame.type() != CV_8UC3) {
      throw VideoError(name + ": frame " + std::to_string(v.frames()) +
                       " is not 8-bit colour (OpenCV type " + std::to_string(frame.type()) + ")");
    }
    to_target(frame, height, width, &rgb);
    const size_t at = v.rgb.size();
    v.rgb.resize(at + v.frame_bytes());
    for (int y = 0; y < height; ++y) {
      std::memcpy(v.rgb.data() + at + static_cast<size_t>(y) * width * 3, rgb.ptr(y),
                  static_cast<size_t>(width) * 3);
    }
  }
  if (v.frames() == 0) throw VideoError(name + ": no frame could be decoded (corrupt or empty)");
  if (v.frames() < min_frames) {
    throw VideoError(name + ": " + std::to_string(v.frames()) + " frame(s), at least " +
                     std::to_string(min_frames) + " needed for a frame pair");
  }
  return v;
}

std::vector<std::filesystem::path> expand_video_paths(const std::vector<std::string>& inputs) {
  std::vector<std::filesystem::path> out;
  for (const std::string& in : inputs) {
    const std::filesystem::path p(in);
    std::error_code ec;
    if (std::filesystem::is_directory(p, ec)) {
      std::vector<std::filesystem::path> found;
      for (const auto& e : std::filesystem::directory_iterator(p, ec)) {
        if (e.is_regular_file() && is_video_extension(e.path())) found.push_back(e.path());
      }
      if (ec) throw VideoError(in + ": cannot list the directory: " + ec.message());
      if (found.empty()) throw VideoError(in + ": the directory holds no video files");
      std::sort(found.begin(), found.end());
      out.insert(out.end(), found.begin(), found.end());
    } else if (std::filesystem::exists(p, ec)) {
      out.push_back(p);
    } else {
      throw VideoError(in + ": no such file or directory");
    }
  }
  return out;
}

void write_video(const std::filesystem::path& path, const uint8_t* rgb, size_t n, int height,
                 int width, double fps) {
  const std::string name = path.string();
  const std::string ext = lower(path.extension().string());
  int fourcc;
  if (ext == ".mkv") {
    fourcc = cv::VideoWriter::fourcc('F', 'F', 'V', '1');
  } else if (ext == ".avi") {
    fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
  } else if (ext == ".mp4") {
    fourcc = cv::VideoWriter::fourcc('a', 'v', 'c', '1');
  } else {
    throw VideoError(name + ": unknown video extension (use .mkv, .avi or .mp4)");
  }
  if (n == 0) throw VideoError(name + ": no frames to write");
  // The temporary keeps the extension: OpenCV picks the container from it.
  const std::filesystem::path tmp =
      path.parent_path() / (path.stem().string() + ".tmp-writing" + path.extension().string());
  {
    cv::VideoWriter vw;
    if (!vw.open(tmp.string(), cv::CAP_FFMPEG, fourcc, fps, cv::Size(width, height)) ||
        !vw.isOpened()) {
      throw VideoError(name + ": OpenCV cannot open a video writer for it");
    }
    cv::Mat bgr;
    const size_t frame_bytes = static_cast<size_t>(height) * width * 3;
    for (size_t i = 0; i < n; ++i) {
      const cv::Mat f(height, width, CV_8UC3, const_cast<uint8_t*>(rgb + i * frame_bytes));
      cv::cvtColor(f, bgr, cv::COLOR_RGB2BGR);
      vw.write(bgr);
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw VideoError(name + ": cannot move the finished video into place");
  }
}

}  // namespace dodont::video
