// libFuzzer target: any bytes through the loader (checksum off, so mutations reach every check),
// and any file that loads runs every graph and its self-tests: nothing may crash, overflow or
// read out of bounds.
#include <cstdint>
#include <cstring>
#include <vector>

#include "dodont/runtime.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace dodont;
  std::vector<uint64_t> words(size / 8 + 1);
  if (size) std::memcpy(words.data(), data, size);
  const uint8_t* bytes = reinterpret_cast<const uint8_t*>(words.data());
  Model m;
  Error err;
  LoadOptions options;
  options.verify_checksum = false;
  if (model_load(bytes, size, &m, &err, options) != Status::kOk) return 0;
  if (m.arena_bytes > (64u << 20)) return 0;
  std::vector<uint64_t> arena_words(m.arena_bytes / 8 + 16);
  uint8_t* arena =
      reinterpret_cast<uint8_t*>((reinterpret_cast<uintptr_t>(arena_words.data()) + 63) / 64 * 64);
  State s;
  if (state_init(m, arena, m.arena_bytes, KernelChoice::kAuto, &s, &err) != Status::kOk) return 0;
  for (uint32_t g = 0; g < m.graph_count; ++g) graph_run(m, s, g);
  model_selftest(m, s, &err);
  for (uint32_t i = 0; i < m.metadata_count; ++i) model_meta(m, i);
  return 0;
}
