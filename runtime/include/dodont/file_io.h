// Reading a model file (or any file) from disk into storage that model_load() accepts: host code
// (it allocates and does file IO, so it is not in the runtime core). The one reader of the
// exporter, the trainer, the tools and the robot host's runner (dodont::file_io).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace dodont {

// Reads a whole file into an 8-byte-aligned, zero-padded buffer and sets *size to its length in
// bytes (0 for an empty file). False with "PATH: reason" when it cannot.
bool read_file_aligned(const std::string& path, std::vector<uint64_t>* storage, size_t* size,
                       std::string* error);

}  // namespace dodont
