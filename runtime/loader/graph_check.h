// The loader's checks of values, ops, graphs, the arena plan and the self-test records.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dodont/runtime.h"

namespace dodont {

// Runs after the header, sections, metadata and tensors passed their checks.
Status check_graphs(const Model& m, Error* err);

// A NUL-padded name field: 1..bytes-1 printable ASCII characters (33..126), then only NULs.
inline bool name_field_ok(const uint8_t* field, size_t bytes) {
  size_t len = 0;
  while (len < bytes && field[len]) {
    if (field[len] < 33 || field[len] > 126) return false;
    ++len;
  }
  if (len == 0 || len >= bytes) return false;
  for (size_t i = len; i < bytes; ++i) {
    if (field[i]) return false;
  }
  return true;
}

}  // namespace dodont
