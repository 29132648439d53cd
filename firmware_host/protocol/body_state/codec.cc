// Body-state node codec: framing, E2E P01 counter and CRC (layout in codec.h and
// models/BODY_STATE.md).
#include "protocol/body_state/codec.h"

#include <cmath>

namespace dodont::body_state {
namespace {

constexpr int kFdLengths[] = {12, 16, 20, 24, 32, 48, 64};

void put16(uint8_t* p, int16_t v) {
  const uint16_t u = static_cast<uint16_t>(v);
  p[0] = static_cast<uint8_t>(u >> 8);
  p[1] = static_cast<uint8_t>(u & 0xFF);
}

int16_t get16(const uint8_t* p) {
  return static_cast<int16_t>(static_cast<uint16_t>((p[0] << 8) | p[1]));
}

// Fields carried by frame k: [first, first + n).
void frame_fields(const Layout& l, int k, int* first, int* n) {
  if (l.transport == Transport::kFd) {
    *first = 0;
    *n = l.field_count;
    return;
  }
  *first = k * kFieldsPerClassicFrame;
  const int left = l.field_count - *first;
  *n = left < kFieldsPerClassicFrame ? left : kFieldsPerClassicFrame;
}

}  // namespace

int fd_length_at_least(int len) {
  if (len < 0) return -1;
  if (len <= 8) return len;
  for (int n : kFdLengths) {
    if (n >= len) return n;
  }
  return -1;
}

int frame_count(const Layout& l) {
  if (l.transport == Transport::kFd) return 1;
  return (l.field_count + kFieldsPerClassicFrame - 1) / kFieldsPerClassicFrame;
}

int frame_length(const Layout& l) {
  if (l.transport == Transport::kClassic) return can::kClassicMaxLen;
  return fd_length_at_least(2 + 2 * l.field_count);
}

bool valid_layout(const Layout& l) {
  const int limit = l.transport == Transport::kFd ? kMaxFdFields : kMaxFields;
  if (l.field_count < 1 || l.field_count > limit) return false;
  const uint32_t mask = l.extended ? can::kEffMask : can::kSffMask;
  const uint32_t last = l.base_id + static_cast<uint32_t>(frame_count(l) - 1);
  return l.base_id <= mask && last <= mask;
}

uint32_t frame_id(const Layout& l, int k) {
  return (l.base_id + static_cast<uint32_t>(k)) | (l.extended ? can::kEffFlag : 0u);
}

uint16_t frame_data_id(const Layout& l, int k) {
  return static_cast<uint16_t>(l.data_id + static_cast<uint32_t>(k));
}

int frame_index(const Layout& l, const can::CanFrame& f) {
  if (f.error() || f.extended() != l.extended) return -1;
  const uint32_t id = f.raw_id();
  if (id < l.base_id) return -1;
  const uint32_t k = id - l.base_id;
  return k < static_cast<uint32_t>(frame_count(l)) ? static_cast<int>(k) : -1;
}

uint8_t crc8_sae_j1850(const uint8_t* data, size_t len, uint8_t crc) {
  for (size_t i = 0; i < len; ++i) {
    crc = static_cast<uint8_t>(crc ^ data[i]);
    for (int b = 0; b < 8; ++b) {
      crc = static_cast<uint8_t>((crc & 0x80) ? (crc << 1) ^ 0x1D : crc << 1);
    }
  }
  return crc;
}

uint8_t crc8_p01(uint16_t data_id, const uint8_t* data, size_t len) {
  const uint8_t id[2] = {static_cast<uint8_t>(data_id & 0xFF), static_cast<uint8_t>(data_id >> 8)};
  return crc8_sae_j1850(data, len, crc8_sae_j1850(id, 2, 0x00));
}

int16_t to_raw(double value, double range) {
  if (std::isnan(value) || !(range > 0)) return kInvalidValue;
  const double r = std::round(value * kFullScale / range);
  if (r >= kFullScale) return kFullScale;
  if (r <= -kFullScale) return -kFullScale;
  return static_cast<int16_t>(r);
}

double to_real(int16_t raw, double range) {
  return static_cast<double>(raw) * range / kFullScale;
}

int pack(const Layout& l, const Sample& s, can::CanFrame* out) {
  if (!valid_layout(l)) return 0;
  const int frames = frame_count(l);
  const int len = frame_length(l);
  const uint8_t counter = static_cast<uint8_t>(s.counter % kCounterModulo);
  for (int k = 0; k < frames; ++k) {
    can::CanFrame& f = out[k];
    f = can::CanFrame{};
    f.id = frame_id(l, k);
    f.len = static_cast<uint8_t>(len);
    f.fd = l.transport == Transport::kFd;
    f.flags = f.fd ? can::kFdBrs : 0;
    const uint8_t index = f.fd ? 0 : static_cast<uint8_t>(k);
    f.data[1] = static_cast<uint8_t>((index << 4) | counter);
    int first = 0, n = 0;
    frame_fields(l, k, &first, &n);
    for (int i = 0; i < n; ++i) put16(&f.data[2 + 2 * i], s.value[static_cast<size_t>(first + i)]);
    f.data[0] = crc8_p01(frame_data_id(l, k), &f.data[1], static_cast<size_t>(len - 1));
  }
  return frames;
}

const char* frame_check_name(FrameCheck c) {
  switch (c) {
    case FrameCheck::kOk:
      return "ok";
    case FrameCheck::kNotOurs:
      return "not this node's id";
    case FrameCheck::kWrongLength:
      return "wrong length";
    case FrameCheck::kWrongCrc:
      return "wrong CRC";
    case FrameCheck::kWrongCounter:
      return "counter 15 (invalid)";
    case FrameCheck::kWrongIndex:
      return "frame index disagrees with the id";
    case FrameCheck::kWrongPadding:
      return "non-zero padding";
  }
  return "?";
}

FrameCheck unpack_frame(const Layout& l, const can::CanFrame& f, int* index, uint8_t* counter,
                        Sample* s) {
  const int k = valid_layout(l) ? frame_index(l, f) : -1;
  if (k < 0) return FrameCheck::kNotOurs;
  const bool fd = l.transport == Transport::kFd;
  if (f.rtr() || f.fd != fd || f.len != frame_length(l)) return FrameCheck::kWrongLength;
  if (crc8_p01(frame_data_id(l, k), &f.data[1], static_cast<size_t>(f.len - 1)) != f.data[0]) {
    return FrameCheck::kWrongCrc;
  }
  const uint8_t c = f.data[1] & 0x0F;
  if (c >= kCounterModulo) return FrameCheck::kWrongCounter;
  if ((f.data[1] >> 4) != (fd ? 0 : k)) return FrameCheck::kWrongIndex;
  int first = 0, n = 0;
  frame_fields(l, k, &first, &n);
  for (int b = 2 + 2 * n; b < f.len; ++b) {
    if (f.data[b] != 0) return FrameCheck::kWrongPadding;
  }
  for (int i = 0; i < n; ++i) s->value[static_cast<size_t>(first + i)] = get16(&f.data[2 + 2 * i]);
  *index = k;
  *counter = c;
  return FrameCheck::kOk;
}

}  // namespace dodont::body_state
