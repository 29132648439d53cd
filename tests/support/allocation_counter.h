// Heap-allocation counting for tests that prove code allocates nothing: a binary that links
// dodont_allocation_counter has malloc, calloc and realloc replaced (glibc) by counting versions.
// Not for sanitizer builds, whose runtimes replace the allocator themselves.
#pragma once

namespace dodont::testing {

// malloc, calloc and realloc calls made by this process so far (operator new included).
long heap_allocations();

}  // namespace dodont::testing
