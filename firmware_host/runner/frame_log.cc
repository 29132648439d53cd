// Frame log writer and reader (see frame_log.h for the layout).
#include "runner/frame_log.h"

#include <cerrno>
#include <cstring>

#include <fstream>
#include <iterator>
#include "dodont/model_file.h"

namespace dodont::runner {
namespace {

using format::load_u32;
using format::load_u64;
using format::store_u32;
using format::store_u64;

}  // namespace

bool FrameLogWriter::open(const std::string& path, int width, int height, std::string* error) {
  close();
  f_ = std::fopen(path.c_str(), "wb");
  if (f_ == nullptr) {
    *error = path + ": " + std::strerror(errno);
    return false;
  }
  path_ = path;
  frame_bytes_ = static_cast<size_t>(width) * static_cast<size_t>(height) * 3;
  failed_ = false;
  uint8_t h[kFrameLogHeaderBytes] = {};
  std::memcpy(h, kFrameLogMagic, 8);
  store_u32(h + 8, static_cast<uint32_t>(width));
  store_u32(h + 12, static_cast<uint32_t>(height));
  store_u32(h + 16, 3);
  if (std::fwrite(h, 1, sizeof h, f_) != sizeof h) {
    *error = path + ": " + std::strerror(errno);
    close();
    return false;
  }
  return true;
}

void FrameLogWriter::write(uint64_t step, const FrameInput& in) {
  if (f_ == nullptr) return;
  uint8_t r[kFrameLogRecordBytes] = {};
  store_u64(r, step);
  store_u64(r + 8, static_cast<uint64_t>(in.age_ns));
  store_u32(r + 16, in.rgb != nullptr ? 1u : 0u);
  bool ok = std::fwrite(r, 1, sizeof r, f_) == sizeof r;
  if (in.rgb != nullptr) ok = ok && std::fwrite(in.rgb, 1, frame_bytes_, f_) == frame_bytes_;
  failed_ = failed_ || !ok;
}

bool FrameLogWriter::close(std::string* error) {
  if (f_ == nullptr) return true;
  const bool ok = std::fclose(f_) == 0 && !failed_;
  f_ = nullptr;
  if (!ok && error != nullptr) *error = path_ + ": writing the frame log failed";
  return ok;
}

bool read_frame_log(const std::string& path, FrameLog* log, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": " + std::strerror(errno);
    return false;
  }
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  auto fail = [&](const std::string& why) {
    *error = path + ": " + why;
    return false;
  };
  if (bytes.size() < kFrameLogHeaderBytes || std::memcmp(bytes.data(), kFrameLogMagic, 8) != 0)
    return fail("not a frame log (dodont-run --frames-log writes them)");
  const uint32_t w = load_u32(&bytes[8]), h = load_u32(&bytes[12]), c = load_u32(&bytes[16]);
  if (w < 1 || w > 4096 || h < 1 || h > 4096 || c != 3)
    return fail("frame log header: " + std::to_string(w) + "x" + std::to_string(h) + "x" +
                std::to_string(c) + " is not an RGB frame size");
  *log = {};
  log->width = static_cast<int>(w);
  log->height = static_cast<int>(h);
  const size_t fb = static_cast<size_t>(w) * h * 3;
  for (size_t at = kFrameLogHeaderBytes; at < bytes.size();) {
    if (bytes.size() - at < kFrameLogRecordBytes)
      return fail("truncated record at byte " + std::to_string(at));
    const uint8_t* r = &bytes[at];
    FrameLog::Step s;
    s.step = load_u64(r);
    s.age_ns = static_cast<int64_t>(load_u64(r + 8));
    const uint32_t flags = load_u32(r + 16);
    if (s.step != log->steps.size())
      return fail("record at byte " + std::to_string(at) + " is step " + std::to_string(s.step) +
                  ", expected " + std::to_string(log->steps.size()));
    if ((flags & ~1u) != 0 || load_u32(r + 20) != 0 || s.age_ns < 0)
      return fail("bad record at byte " + std::to_string(at));
    at += kFrameLogRecordBytes;
    if ((flags & 1u) != 0) {
      if (bytes.size() - at < fb) return fail("truncated frame at byte " + std::to_string(at));
      s.frame = log->pixels.size();
      log->pixels.insert(log->pixels.end(), bytes.begin() + static_cast<std::ptrdiff_t>(at),
                         bytes.begin() + static_cast<std::ptrdiff_t>(at + fb));
      at += fb;
    }
    log->steps.push_back(s);
  }
  return true;
}

}  // namespace dodont::runner
