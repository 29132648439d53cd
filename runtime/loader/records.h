// Internal record helpers shared by the loader's checks and the accessors.
#pragma once

#include <cstdint>

#include "dodont/runtime.h"

namespace dodont {

// Decodes one metadata entry from `remaining` bytes at `p`. Returns false when the entry does not
// fit or has an unknown type; otherwise fills `out` and the entry's size.
bool meta_decode(const uint8_t* p, uint64_t remaining, MetaView* out, uint64_t* entry_bytes);

}  // namespace dodont
