// candump -l formatter and parser (one of each, shared by every tool and test).
#include "can/candump_log.h"

#include <cerrno>
#include <cstring>

namespace dodont::can {
namespace {
constexpr int64_t kMaxSeconds = 9000000000;  // 9e18 ns < INT64_MAX

constexpr char kHex[] = "0123456789ABCDEF";

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool parse_hex_u32(std::string_view s, uint32_t* out) {
  if (s.empty() || s.size() > 8) return false;
  uint32_t v = 0;
  for (char c : s) {
    const int h = hex_value(c);
    if (h < 0) return false;
    v = (v << 4) | static_cast<uint32_t>(h);
  }
  *out = v;
  return true;
}

// Parses hex pairs with optional '.' separators into data; returns the byte count or -1.
int parse_data(std::string_view s, uint8_t* data, int max_len) {
  int n = 0;
  size_t i = 0;
  while (i < s.size()) {
    if (s[i] == '.') {
      ++i;
      continue;
    }
    if (i + 1 >= s.size() || n == max_len) return -1;
    const int hi = hex_value(s[i]), lo = hex_value(s[i + 1]);
    if (hi < 0 || lo < 0) return -1;
    data[n++] = static_cast<uint8_t>(hi << 4 | lo);
    i += 2;
  }
  return n;
}

}  // namespace

size_t format_can_frame(const CanFrame& f, char* buf, size_t buf_size) {
  // 8 (id) + 3 + 128 + NUL is the most this writes.
  if (buf_size < 8 + 3 + 2 * kFdMaxLen + 1) return 0;
  size_t n = 0;
  const auto hex = [&](uint32_t v, int digits) {
    for (int d = digits - 1; d >= 0; --d) buf[n++] = kHex[(v >> (4 * d)) & 0xF];
  };
  if (f.error()) {
    hex(f.id & (kErrFlag | kEffMask), 8);
  } else if (f.extended()) {
    hex(f.raw_id(), 8);
  } else {
    hex(f.raw_id(), 3);
  }
  buf[n++] = '#';
  const int max_len = f.fd ? kFdMaxLen : kClassicMaxLen;
  const int len = f.len > max_len ? max_len : f.len;
  if (f.fd) {
    buf[n++] = '#';
    buf[n++] = kHex[f.flags & 0xF];
  } else if (f.rtr() && !f.error()) {
    buf[n++] = 'R';
    if (len > 0) buf[n++] = kHex[len];
    buf[n] = '\0';
    return n;
  }
  for (int i = 0; i < len; ++i) hex(f.data[i], 2);
  buf[n] = '\0';
  return n;
}

size_t format_candump_line(const CanFrame& frame, int64_t wall_ns, const char* iface, char* buf,
                           size_t buf_size) {
  static_assert(kCandumpLineMax >= 1 + 20 + 2 + 15 + 1 + 8 + 3 + 128 + 1);
  if (buf_size < kCandumpLineMax) return 0;
  const int64_t t = wall_ns < 0 ? 0 : wall_ns;
  const int head = std::snprintf(buf, buf_size, "(%010lld.%06lld) %.15s ",
                                 static_cast<long long>(t / 1000000000),
                                 static_cast<long long>((t % 1000000000) / 1000), iface);
  if (head <= 0) return 0;
  const size_t body = format_can_frame(frame, buf + head, buf_size - static_cast<size_t>(head));
  return body == 0 ? 0 : static_cast<size_t>(head) + body;
}

bool parse_can_frame(std::string_view text, CanFrame* out, std::string* error) {
  *out = CanFrame{};
  const size_t hash = text.find('#');
  if (hash == std::string_view::npos) {
    *error = "frame '" + std::string(text) + "': expected ID#DATA";
    return false;
  }
  const std::string_view id_text = text.substr(0, hash);
  uint32_t id = 0;
  if ((id_text.size() != 3 && id_text.size() != 8) || !parse_hex_u32(id_text, &id)) {
    *error =
        "frame '" + std::string(text) + "': id must be 3 (standard) or 8 (extended) hex digits";
    return false;
  }
  if (id_text.size() == 3) {
    if (id > kSffMask) {
      *error = "frame '" + std::string(text) + "': standard id above 7FF";
      return false;
    }
    out->id = id;
  } else if (id & kErrFlag) {
    out->id = id & (kErrFlag | kEffMask);
  } else {
    out->id = (id & kEffMask) | kEffFlag;
  }
  std::string_view rest = text.substr(hash + 1);
  if (!rest.empty() && rest[0] == '#') {
    // CAN FD: flags nibble, then up to 64 bytes.
    if (rest.size() < 2 || hex_value(rest[1]) < 0) {
      *error = "frame '" + std::string(text) + "': CAN FD needs a flags digit after '##'";
      return false;
    }
    out->fd = true;
    out->flags = static_cast<uint8_t>(hex_value(rest[1]));
    rest = rest.substr(2);
  } else if (!rest.empty() && (rest[0] == 'R' || rest[0] == 'r')) {
    out->id |= kRtrFlag;
    if (rest.size() == 2 && rest[1] >= '0' && rest[1] <= '8') {
      out->len = static_cast<uint8_t>(rest[1] - '0');
    } else if (rest.size() != 1) {
      *error = "frame '" + std::string(text) + "': remote frame length must be one digit 0..8";
      return false;
    }
    return true;
  }
  // Classical frames may end in "_<raw dlc>" (len 8, DLC 9..F); the raw DLC is not kept.
  if (!out->fd && rest.size() >= 2 && rest[rest.size() - 2] == '_') rest.remove_suffix(2);
  const int n = parse_data(rest, out->data, out->fd ? kFdMaxLen : kClassicMaxLen);
  if (n < 0) {
    *error = "frame '" + std::string(text) + "': data must be hex byte pairs, at most " +
             std::to_string(out->fd ? kFdMaxLen : kClassicMaxLen) + " bytes";
    return false;
  }
  out->len = static_cast<uint8_t>(n);
  return true;
}

ParseResult parse_candump_line(std::string_view line, CandumpRecord* out, std::string* error) {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || line.back() == ' ')) {
    line.remove_suffix(1);
  }
  size_t start = line.find_first_not_of(" \t");
  if (start == std::string_view::npos) return ParseResult::kSkip;
  line = line.substr(start);
  if (line[0] == '#' || line.substr(0, 9) == "DROPCOUNT") return ParseResult::kSkip;
  if (line[0] != '(') {
    *error = "expected '(' opening the timestamp";
    return ParseResult::kError;
  }
  const size_t close = line.find(')');
  const size_t dot = line.find('.');
  if (close == std::string_view::npos || dot == std::string_view::npos || dot > close) {
    *error = "expected a timestamp '(seconds.fraction)'";
    return ParseResult::kError;
  }
  const std::string_view sec = line.substr(1, dot - 1);
  const std::string_view frac = line.substr(dot + 1, close - dot - 1);
  if (sec.empty() || sec.size() > 12 || (frac.size() != 6 && frac.size() != 9)) {
    *error = "timestamp needs 1..12 second digits and 6 or 9 fractional digits";
    return ParseResult::kError;
  }
  int64_t s = 0, f = 0;
  for (char c : sec) {
    if (c < '0' || c > '9') {
      *error = "timestamp seconds must be decimal digits";
      return ParseResult::kError;
    }
    s = s * 10 + (c - '0');
  }
  for (char c : frac) {
    if (c < '0' || c > '9') {
      *error = "timestamp fraction must be decimal digits";
      return ParseResult::kError;
    }
    f = f * 10 + (c - '0');
  }
  if (frac.size() == 6) f *= 1000;
  if (s > kMaxSeconds) {  // the time in nanoseconds must fit an int64
    *error = "timestamp seconds above 9000000000 (the year 2255)";
    return ParseResult::kError;
  }
  *out = CandumpRecord{};
  out->wall_ns = s * 1000000000 + f;
  // Fields after the timestamp are separated by spaces (candump right-aligns interface names).
  std::string_view rest = line.substr(close + 1);
  const auto next_field = [&]() {
    const size_t b = rest.find_first_not_of(' ');
    if (b == std::string_view::npos) return std::string_view{};
    rest = rest.substr(b);
    const size_t e = rest.find(' ');
    const std::string_view field = rest.substr(0, e);
    rest = e == std::string_view::npos ? std::string_view{} : rest.substr(e);
    return field;
  };
  const std::string_view iface = next_field();
  if (iface.empty() || iface.size() >= kCandumpIfaceMax) {
    *error = "expected an interface name (1..15 characters) after the timestamp";
    return ParseResult::kError;
  }
  std::memcpy(out->iface, iface.data(), iface.size());
  const std::string_view frame = next_field();
  if (frame.empty()) {
    *error = "expected a frame ID#DATA after the interface name";
    return ParseResult::kError;
  }
  if (!parse_can_frame(frame, &out->frame, error)) return ParseResult::kError;
  const std::string_view dir = next_field();
  if (!(dir.empty() || dir == "T" || dir == "R") || !next_field().empty()) {
    *error = "unexpected text after the frame (only ' T' or ' R' may follow)";
    return ParseResult::kError;
  }
  out->frame.wall_ns = out->wall_ns;
  return ParseResult::kRecord;
}

CandumpWriter::~CandumpWriter() {
  std::string ignored;
  close(&ignored);
}

bool CandumpWriter::open(const std::string& path, std::string* error) {
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    *error = path + ": " + std::strerror(errno);
    return false;
  }
  path_ = path;
  lines_ = 0;
  failed_ = false;
  return true;
}

void CandumpWriter::write(const CanFrame& frame, int64_t wall_ns, const char* iface) {
  if (file_ == nullptr) return;
  char line[kCandumpLineMax + 1];
  const size_t n = format_candump_line(frame, wall_ns, iface, line, sizeof line);
  line[n] = '\n';
  if (std::fwrite(line, 1, n + 1, file_) != n + 1) failed_ = true;
  ++lines_;
}

bool CandumpWriter::close(std::string* error) {
  if (file_ == nullptr) return true;
  const bool ok = std::fclose(file_) == 0 && !failed_;
  file_ = nullptr;
  if (!ok) *error = path_ + ": write failed: " + std::strerror(errno);
  return ok;
}

}  // namespace dodont::can
