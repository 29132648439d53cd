// Reading a model file (or any file) from disk into storage that model_load() accepts: host code
// (it allocates and does file IO, so it is not in the runtime core). The one reader of the
// exporter, the trainer, the tools and the robot host's runner (dodont::file_io).
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <string>
#include <vector>

namespace dodont {

// Allocates on 64-byte boundaries. model_load() needs 8; the s8_blocked kernels read 64-byte weight
// groups (FORMAT.md §5.2), and on a file that starts off a cache line every one of those loads
// straddles two lines: 17.0 against 13.3 us for the 85-1024-1024-12 policy on AVX-512
// (dodont-bench-runtime).
template <typename T>
struct CacheLineAllocator {
  using value_type = T;
  CacheLineAllocator() = default;
  template <typename U>
  CacheLineAllocator(const CacheLineAllocator<U>&) {}
  T* allocate(size_t n) {
    return static_cast<T*>(::operator new (n * sizeof(T), std::align_val_t{64}));
  }
  void deallocate(T* p, size_t) { ::operator delete (p, std::align_val_t{64}); }
  template <typename U>
  bool operator==(const CacheLineAllocator<U>&) const {
    return true;
  }
};
using FileStorage = std::vector<uint64_t, CacheLineAllocator<uint64_t>>;

// Reads a whole file into a 64-byte-aligned, zero-padded buffer and sets *size to its length in
// bytes (0 for an empty file). False with "PATH: reason" when it cannot.
bool read_file_aligned(const std::string& path, FileStorage* storage, size_t* size,
                       std::string* error);

}  // namespace dodont
