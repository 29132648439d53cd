// Reading any video OpenCV's FFMPEG backend decodes into 64 x 64 RGB frames, and writing frames as
// lossless FFV1 .mkv, MJPG .avi or H.264 .mp4 videos.
#pragma once

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace dodont::video {

// Every video failure; what() is one line naming the file.
class VideoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Frames of one video, all height x width x 3 bytes, RGB, rows top to bottom, back to back.
struct Video {
  std::string path;
  int height = 0, width = 0;
  std::vector<uint8_t> rgb;  // frames() x height x width x 3

  size_t frame_bytes() const { return static_cast<size_t>(height) * width * 3; }
  size_t frames() const { return frame_bytes() == 0 ? 0 : rgb.size() / frame_bytes(); }
  const uint8_t* frame(size_t i) const { return rgb.data() + i * frame_bytes(); }
};

// Reads every frame of `path`, centre-crops it to the target aspect ratio and resizes it to
// height x width (area interpolation, the usual choice for shrinking). Throws VideoError naming the
// file when it cannot be opened or decoded, or has fewer than min_frames frames (a frame pair needs
// 2).
Video read_video(const std::filesystem::path& path, int height = 64, int width = 64,
                 size_t min_frames = 2);

// The video files named by `inputs`: files as given, directories expanded to the files inside with
// a video extension (.mp4 .avi .mkv .mov .webm .m4v, case-insensitive), sorted by name. Throws
// VideoError for a path that does not exist or a directory without videos.
std::vector<std::filesystem::path> expand_video_paths(const std::vector<std::string>& inputs);

// Writes frames (n x height x width x 3, RGB, top-down) as a video at fps. The codec follows the
// extension: .mkv FFV1 (lossless: use it for training data), .avi MJPG, .mp4 H.264 (avc1, small,
// for viewing). Written to a temporary file beside `path`, then renamed, so an existing file is
// never half overwritten. Throws VideoError.
void write_video(const std::filesystem::path& path, const uint8_t* rgb, size_t n, int height,
                 int width, double fps = 25.0);

}  // namespace dodont::video
