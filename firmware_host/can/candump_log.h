// candump -l log lines: one formatter and one parser, "(sec.usec) iface ID#DATA", readable by
// can-utils (canplayer, log2asc) and written by candump -l / -L.
//
// Frame grammar (can-utils lib.c):
//   123#DEADBEEF          standard id (3 hex digits), data as hex pairs ('.' separators accepted)
//   1F334455#11           extended id (8 hex digits)
//   5AA#                  empty payload
//   123#R  123#R3         remote frame, optional length digit
//   123##1112233          CAN FD: '##', one flags nibble (BRS 1, ESI 2, FDF 4), then data
//   20000040#0000...      error frame: 8 hex digits including the 0x20000000 flag
// An optional " T" or " R" (direction, candump -x) may follow the frame.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "can/can_frame.h"

namespace dodont::can {

// Longest line the formatter writes: "(" 10+1+9 digits ") " + 15-char name + " " + 8-char id
// + "##" + flag + 128 hex digits + " T" + NUL.
inline constexpr size_t kCandumpLineMax = 1 + 20 + 2 + 15 + 1 + 8 + 3 + 2 * kFdMaxLen + 2 + 1;
inline constexpr size_t kCandumpIfaceMax = 16;  // IFNAMSIZ

struct CandumpRecord {
  int64_t wall_ns = 0;  // absolute time, nanoseconds since the epoch
  char iface[kCandumpIfaceMax] = {};
  CanFrame frame;  // frame.wall_ns == wall_ns; mono_ns stays 0
};

// Writes one line (no newline) for frame at wall_ns on iface into buf. Returns the length, or 0
// if buf is too small (kCandumpLineMax always suffices). Microsecond resolution, as candump -l.
size_t format_candump_line(const CanFrame& frame, int64_t wall_ns, const char* iface, char* buf,
                           size_t buf_size);

// Writes just the frame part ("123#DEADBEEF"). Returns the length or 0.
size_t format_can_frame(const CanFrame& frame, char* buf, size_t buf_size);

enum class ParseResult { kRecord, kSkip, kError };

// Parses one line. Blank lines, '#' comments and candump's DROPCOUNT notes give kSkip. On kError
// *error says what was expected where ("timestamp needs 6 or 9 fractional digits").
ParseResult parse_candump_line(std::string_view line, CandumpRecord* out, std::string* error);

// Parses the frame part ("123#DEADBEEF") alone.
bool parse_can_frame(std::string_view text, CanFrame* out, std::string* error);

// Appends candump -l lines to a file; buffered, no allocation per frame.
class CandumpWriter {
 public:
  CandumpWriter() = default;
  ~CandumpWriter();
  CandumpWriter(const CandumpWriter&) = delete;
  CandumpWriter& operator=(const CandumpWriter&) = delete;

  // Opens (truncates) path; on failure sets *error to "PATH: strerror".
  bool open(const std::string& path, std::string* error);
  bool is_open() const { return file_ != nullptr; }
  void write(const CanFrame& frame, int64_t wall_ns, const char* iface);
  // Flushes and closes; returns false (and sets *error) if any write failed.
  bool close(std::string* error);
  uint64_t lines() const { return lines_; }

 private:
  std::FILE* file_ = nullptr;
  std::string path_;
  uint64_t lines_ = 0;
  bool failed_ = false;
};

}  // namespace dodont::can
