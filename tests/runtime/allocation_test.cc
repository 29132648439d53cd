// Zero heap allocations after load: this binary replaces malloc and operator new with counting
// versions (glibc), then loads a model, binds an arena and runs every graph many times.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <atomic>
#include <new>

#include "dodont/runtime.h"
#include "support/model_builders.h"

extern "C" void* __libc_malloc(size_t);
extern "C" void* __libc_calloc(size_t, size_t);
extern "C" void* __libc_realloc(void*, size_t);
extern "C" void __libc_free(void*);

namespace {
std::atomic<long> g_allocations{0};
}

extern "C" void* malloc(size_t n) {
  ++g_allocations;
  return __libc_malloc(n);
}
extern "C" void* calloc(size_t a, size_t b) {
  ++g_allocations;
  return __libc_calloc(a, b);
}
extern "C" void* realloc(void* p, size_t n) {
  ++g_allocations;
  return __libc_realloc(p, n);
}
extern "C" void free(void* p) { __libc_free(p); }

namespace dodont {
namespace {

TEST(Allocation, LoadBindAndRunAllocateNothing) {
  const std::vector<uint8_t> file = testing::golden_every_op();
  alignas(64) static uint8_t storage[1 << 16];
  alignas(64) static uint8_t arena[1 << 16];
  ASSERT_LE(file.size(), sizeof storage);
  std::memcpy(storage, file.data(), file.size());
  const long before = g_allocations;
  Model m;
  Error err;
  ASSERT_EQ(model_load(storage, file.size(), &m, &err), Status::kOk);
  ASSERT_LE(m.arena_bytes, sizeof arena);
  State s;
  ASSERT_EQ(state_init(m, arena, sizeof arena, KernelChoice::kAuto, &s, &err), Status::kOk);
  for (int i = 0; i < 100; ++i) {
    for (uint32_t g = 0; g < m.graph_count; ++g) graph_run(m, s, g);
  }
  ASSERT_EQ(model_selftest(m, s, &err), Status::kOk);
  const long after = g_allocations;
  EXPECT_EQ(after - before, 0) << "the runtime allocated on the heap";
  // the counter works: an allocation here is seen
  void* p = std::malloc(16);
  EXPECT_EQ(g_allocations, after + 1);
  std::free(p);
}

}  // namespace
}  // namespace dodont
