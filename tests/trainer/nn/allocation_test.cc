// Steady-state training steps allocate nothing: this binary replaces malloc (glibc) with a counting
// version, warms an MLP and a CNN up, then counts heap allocations over further steps, on one
// thread and on two.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>

#include "nn/adam.h"
#include "nn/conv2d.h"
#include "nn/init.h"
#include "nn/linear.h"
#include "nn/losses.h"
#include "nn/matmul.h"
#include "nn/sequential.h"

#include "support/allocation_counter.h"

using dodont::testing::heap_allocations;

namespace dodont::nn {
namespace {

// Allocations during `steps` calls of step() after two warm-up calls.
template <typename F>
long allocations_in_steady_state(F&& step, int steps) {
  step();
  step();
  const long before = heap_allocations();
  for (int i = 0; i < steps; ++i) step();
  return heap_allocations() - before;
}

// A critic-sized MLP at METRA's width 1024: the largest GEMM blocks the library packs.
TEST(Allocation, MlpTrainingStepAllocatesNothing) {
  for (int threads : {1, 2}) {
    set_num_threads(threads);
    Rng rng(1);
    MlpSpec spec;
    spec.in = 28;
    spec.hidden = {1024, 1024};
    spec.out = 1;
    Sequential net = make_mlp(spec, rng);
    Adam adam(net.params());
    Matrix x(28, 256), y(1, 256), g(1, 256);
    x.setRandom();
    y.setRandom();
    auto step = [&] {
      adam.zero_grad();
      mse_loss(net.forward(x), y, g);
      net.backward(g, true);
      adam.step();
    };
    EXPECT_EQ(allocations_in_steady_state(step, 3), 0) << threads << " threads";
  }
  set_num_threads(1);
}

TEST(Allocation, CnnTrainingStepAllocatesNothing) {
  for (int threads : {1, 2}) {
    set_num_threads(threads);
    Rng rng(2);
    Sequential net;
    pytorch_default_init(net.emplace<Conv2d>(Conv2dSpec{64, 64, 6, 32, 4, 2, 0}), rng);
    net.emplace<Elu>();
    pytorch_default_init(net.emplace<Conv2d>(Conv2dSpec{31, 31, 32, 64, 4, 2, 0}), rng);
    net.emplace<Elu>();
    xavier_uniform_init(net.emplace<Linear>(14 * 14 * 64, 1), rng);
    Adam adam(net.params());
    Matrix x(64 * 64 * 6, 16), y(1, 16), g(1, 16);
    x.setRandom();
    y.setZero();
    auto step = [&] {
      adam.zero_grad();
      bce_with_logits_loss(net.forward(x), y, g);
      net.backward(g, false);
      adam.step();
    };
    EXPECT_EQ(allocations_in_steady_state(step, 2), 0) << threads << " threads";
  }
  set_num_threads(1);
}

// A smaller batch after a larger one reuses the buffers (they only grow).
TEST(Allocation, SmallerBatchReusesBuffers) {
  Rng rng(3);
  Linear l(64, 64);
  xavier_uniform_init(l, rng);
  Matrix big(64, 512), small(64, 100);
  big.setRandom();
  small.setRandom();
  l.forward(big);
  l.backward(big);
  const long before = heap_allocations();
  l.forward(small);
  l.backward(small);
  EXPECT_EQ(heap_allocations() - before, 0);
}

TEST(Allocation, CounterSeesAllocations) {
  const long before = heap_allocations();
  Matrix m(100, 100);
  EXPECT_GT(heap_allocations() - before, 0);
}

}  // namespace
}  // namespace dodont::nn
