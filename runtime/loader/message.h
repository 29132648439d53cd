// A tiny message builder for Error (no snprintf, no allocation): the loader's one-line messages
// follow gguf.cpp: what, which field, the value read, what was allowed.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dodont/runtime.h"

namespace dodont::detail {

class Fail {
 public:
  Fail(Error* err, Status code) : err_(err), code_(code) {
    if (err_) err_->message[0] = '\0';
  }
  Fail& s(const char* text) {
    while (text && *text) put(*text++);
    return *this;
  }
  // At most `max` bytes of a possibly unterminated name; non-printable bytes as '?'.
  Fail& name(const void* text, size_t max) {
    const uint8_t* p = static_cast<const uint8_t*>(text);
    for (size_t i = 0; i < max && p[i]; ++i) put(p[i] >= 32 && p[i] < 127 ? char(p[i]) : '?');
    return *this;
  }
  Fail& u(uint64_t v) {
    char digits[24];
    int n = 0;
    do {
      digits[n++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v);
    while (n) put(digits[--n]);
    return *this;
  }
  Fail& i(int64_t v) {
    if (v < 0) {
      put('-');
      return u(static_cast<uint64_t>(-(v + 1)) + 1);
    }
    return u(static_cast<uint64_t>(v));
  }
  operator Status() const { return code_; }  // NOLINT: lets `return Fail(...).s(...)` read well

 private:
  void put(char c) {
    if (!err_ || len_ + 1 >= sizeof(err_->message)) return;
    err_->message[len_++] = c;
    err_->message[len_] = '\0';
  }
  Error* err_;
  Status code_;
  size_t len_ = 0;
};

// Overflow-safe arithmetic on sizes read from the file.
inline bool add_overflows(uint64_t a, uint64_t b, uint64_t* out) {
  return __builtin_add_overflow(a, b, out);
}
inline bool mul_overflows(uint64_t a, uint64_t b, uint64_t* out) {
  return __builtin_mul_overflow(a, b, out);
}
// [offset, offset + bytes) lies inside [0, size).
inline bool range_inside(uint64_t offset, uint64_t bytes, uint64_t size) {
  uint64_t end;
  return !add_overflows(offset, bytes, &end) && end <= size;
}

}  // namespace dodont::detail
