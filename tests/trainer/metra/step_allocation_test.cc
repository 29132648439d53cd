// The SAC + METRA (and DoDont) gradient step at METRA's sizes allocates nothing once warm, on one
// thread and on two, and two threads give the same bytes as one. This binary replaces malloc
// (glibc) with a counting version.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <vector>

#include "metra/metra.h"
#include "nn/matmul.h"

#include "support/allocation_counter.h"

using dodont::testing::heap_allocations;

namespace dodont::metra {
namespace {

// Cheetah sizes (obs 18, action 6, skill 4), batch 256, METRA's replay filled with noise.
struct Trainer {
  explicit Trainer(int width) : m(18, 6, config(width), 1), buffer(18, 6, 4, 2048), rng(2) {
    float o[18], n[18], a[6], z[4];
    for (int i = 0; i < 2048; ++i) {
      for (float& v : o) v = rng.normal();
      for (float& v : n) v = rng.normal();
      for (float& v : a) v = rng.uniform(-1, 1);
      sample_skill(rng, z, 4);
      buffer.add(o, a, n, z, i % 200 == 199, rng.uniform(0, 1));
    }
    batch.resize(18, 6, 4, 256);
  }
  static MetraConfig config(int width) {
    MetraConfig c;
    c.phi_width = c.sac.hidden_width = width;
    return c;
  }
  void step() {
    buffer.sample(rng, &batch);
    // The DoDont path: shaped reward and p_hat in phi's constraint.
    m.update_shaped(
        batch, &batch.score, [&](nn::View r) { r.array() *= 2.0f * batch.score.array(); }, rng);
  }
  Metra m;
  ReplayBuffer buffer;
  Minibatch batch;
  nn::Rng rng;
};

TEST(StepAllocation, SacMetraStepAllocatesNothing) {
  for (int width : {256, 1024}) {
    for (int threads : {1, 2}) {
      nn::set_num_threads(threads);
      Trainer s(width);
      s.step();
      s.step();
      const long before = heap_allocations();
      for (int i = 0; i < 3; ++i) s.step();
      EXPECT_EQ(heap_allocations() - before, 0)
          << "width " << width << ", " << threads << " threads";
    }
  }
  nn::set_num_threads(1);
}

std::vector<float> all_params(Metra& m) {
  std::vector<float> out;
  for (nn::Sequential* net :
       {&m.phi, &m.sac.policy, &m.sac.q1, &m.sac.q2, &m.sac.q1_target, &m.sac.q2_target}) {
    for (const nn::ParamRef& p : net->params()) out.insert(out.end(), p.value, p.value + p.size);
  }
  out.push_back(m.log_lambda);
  out.push_back(m.sac.log_alpha);
  return out;
}

// Width 64 keeps every product below the split threshold, so the only parallelism is the step's
// two-task split (phi next to SAC's targets, q1 next to q2): it must not change a bit.
TEST(StepAllocation, TwoThreadsGiveTheSameBytesAsOne) {
  std::vector<float> result[2];
  for (int threads : {1, 2}) {
    nn::set_num_threads(threads);
    Trainer s(64);
    for (int i = 0; i < 20; ++i) s.step();
    result[threads - 1] = all_params(s.m);
  }
  nn::set_num_threads(1);
  ASSERT_EQ(result[0].size(), result[1].size());
  EXPECT_TRUE(result[0] == result[1]);
}

}  // namespace
}  // namespace dodont::metra
