// Env reset() and step() allocate nothing: this binary replaces malloc with a counting version
// (glibc), which also sees MuJoCo's and the standard library's allocations.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <vector>

#include "envs/env.h"

#include "support/allocation_counter.h"

using dodont::testing::heap_allocations;

namespace dodont::envs {
namespace {

TEST(Allocation, ResetAndStepAllocateNothing) {
  for (Robot robot : all_robots()) {
    SCOPED_TRACE(robot_spec(robot).name);
    Env env(load_robot(robot));
    std::vector<float> a(static_cast<size_t>(env.action_dim()), 0.3f);
    env.reset(1);
    long before = heap_allocations();
    Rng rng(2);
    for (int episode = 0; episode < 2; ++episode) {
      env.reset(rng);
      while (!env.done()) {
        env.step(a);
        (void)env.position();
        (void)env.reward(env.spec().tasks[0]);
      }
    }
    EXPECT_EQ(heap_allocations(), before);
  }
}

}  // namespace
}  // namespace dodont::envs
