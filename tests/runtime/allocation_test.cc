// Zero heap allocations after load: this binary replaces malloc and operator new with counting
// versions (glibc), then loads a model, binds an arena and runs every graph many times.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <new>

#include "dodont/runtime.h"
#include "support/model_builders.h"

#include "support/allocation_counter.h"

using dodont::testing::heap_allocations;

namespace dodont {
namespace {

TEST(Allocation, LoadBindAndRunAllocateNothing) {
  const std::vector<uint8_t> file = testing::golden_every_op();
  alignas(64) static uint8_t storage[1 << 16];
  alignas(64) static uint8_t arena[1 << 16];
  ASSERT_LE(file.size(), sizeof storage);
  std::memcpy(storage, file.data(), file.size());
  const long before = heap_allocations();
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
  const long after = heap_allocations();
  EXPECT_EQ(after - before, 0) << "the runtime allocated on the heap";
  // the counter works: an allocation here is seen
  void* volatile p = std::malloc(16);  // volatile: the call may not be optimised away
  EXPECT_EQ(heap_allocations(), after + 1);
  std::free(p);
}

}  // namespace
}  // namespace dodont
