// read_file_aligned (see dodont/file_io.h).
#include "dodont/file_io.h"

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace dodont {

bool read_file_aligned(const std::string& path, FileStorage* storage, size_t* size,
                       std::string* error) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    *error = path + ": " + std::strerror(errno);
    return false;
  }
  std::vector<uint8_t> bytes;
  uint8_t buf[65536];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) bytes.insert(bytes.end(), buf, buf + n);
  const bool failed = std::ferror(f);
  std::fclose(f);
  if (failed) {
    *error = path + ": read error";
    return false;
  }
  storage->assign((bytes.size() + 7) / 8 + 1, 0);
  if (!bytes.empty()) std::memcpy(storage->data(), bytes.data(), bytes.size());
  *size = bytes.size();
  return true;
}

}  // namespace dodont
