// Env reset() and step() allocate nothing: this binary replaces malloc with a counting version
// (glibc), which also sees MuJoCo's and the standard library's allocations.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <vector>

#include "envs/env.h"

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
extern "C" void free(void* p) {
  __libc_free(p);
}

namespace dodont::envs {
namespace {

TEST(Allocation, ResetAndStepAllocateNothing) {
  for (Robot robot : all_robots()) {
    SCOPED_TRACE(robot_spec(robot).name);
    Env env(load_robot(robot));
    std::vector<float> a(static_cast<size_t>(env.action_dim()), 0.3f);
    env.reset(1);
    long before = g_allocations.load();
    Rng rng(2);
    for (int episode = 0; episode < 2; ++episode) {
      env.reset(rng);
      while (!env.done()) {
        env.step(a);
        (void)env.position();
        (void)env.reward(env.spec().tasks[0]);
      }
    }
    EXPECT_EQ(g_allocations.load(), before);
  }
}

}  // namespace
}  // namespace dodont::envs
