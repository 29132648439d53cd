// Frame log: what the camera path gave the runner at every step of a live run (dodont-run
// --frames-log), so that `dodont-run --replay LOG --frames FRAMES` scores the same frame pairs and
// replays the safety decisions bit for bit. The frames are the converted ones, exactly what the
// instruction network saw.
//
// File layout (little-endian, no padding):
//   header, 32 bytes:  "DDFRAME1" | u32 width | u32 height | u32 channels (3, RGB) | u32 0 | u64 0
//   one record per runner step, in step order:
//     u64 step | i64 age_ns (INT64_MAX: no frame yet) | u32 flags (bit 0: a new frame follows)
//     | u32 0 | width * height * 3 bytes of RGB when bit 0 is set
// A raw frame is then `dd bs=1 skip=OFFSET count=W*H*3` away from a viewer, e.g.
//   ffmpeg -f rawvideo -pix_fmt rgb24 -s 64x64 -i frame.rgb frame.png
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "runner/pixel_input.h"

namespace dodont::runner {

inline constexpr char kFrameLogMagic[8] = {'D', 'D', 'F', 'R', 'A', 'M', 'E', '1'};
inline constexpr size_t kFrameLogHeaderBytes = 32;
inline constexpr size_t kFrameLogRecordBytes = 24;  // without the frame

class FrameLogWriter {
 public:
  FrameLogWriter() = default;
  FrameLogWriter(const FrameLogWriter&) = delete;
  FrameLogWriter& operator=(const FrameLogWriter&) = delete;
  ~FrameLogWriter() { close(); }

  // Creates path and writes the header. False with one line naming the file.
  bool open(const std::string& path, int width, int height, std::string* error);
  // One record (buffered stdio; the control loop's only cost is the copy into the buffer).
  void write(uint64_t step, const FrameInput& in);
  // Flushes and closes; false when any write failed (then *error names the file).
  bool close(std::string* error = nullptr);
  bool is_open() const { return f_ != nullptr; }

 private:
  std::FILE* f_ = nullptr;
  std::string path_;
  size_t frame_bytes_ = 0;
  bool failed_ = false;
};

// A whole frame log in memory (read before the replay loop, which then allocates nothing).
struct FrameLog {
  int width = 0, height = 0;
  struct Step {
    uint64_t step = 0;
    int64_t age_ns = INT64_MAX;
    size_t frame = SIZE_MAX;  // offset of its frame in `pixels`, SIZE_MAX: none
  };
  std::vector<Step> steps;
  std::vector<uint8_t> pixels;

  // Step k's input (k < steps.size()).
  FrameInput input(size_t k) const {
    const Step& s = steps[k];
    return {s.frame == SIZE_MAX ? nullptr : pixels.data() + s.frame, s.age_ns};
  }
};

// Reads and checks a frame log: magic, sizes, step numbers 0, 1, 2, ..., a whole last record.
// False with one line naming the file and the first defect.
bool read_frame_log(const std::string& path, FrameLog* log, std::string* error);

}  // namespace dodont::runner
