// SAC + METRA gradient steps per second at cheetah sizes (obs 18, action 6, D 4), batch 256, for
// the given widths and thread counts. Peer figures (PyTorch, one thread, same machine class):
// about 68 steps/s at width 256 and 7.5 at 1024 (shared/notes/performance-facts.md).
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "metra/metra.h"
#include "nn/matmul.h"

int main(int argc, char** argv) {
  using namespace dodont;
  const int steps_256 = argc > 1 ? std::atoi(argv[1]) : 60;
  std::printf("SAC+METRA gradient step, obs 18, action 6, skill 4, batch 256\n");
  std::printf("%6s %8s %8s %12s\n", "width", "threads", "steps", "steps/s");
  for (int width : {256, 1024}) {
    for (int threads : {1, 2}) {
      nn::set_num_threads(threads);
      metra::MetraConfig config;
      config.phi_width = width;
      config.sac.hidden_width = width;
      metra::Metra m(18, 6, config, 1);
      metra::ReplayBuffer buffer(18, 6, 4, 4096);
      nn::Rng rng(2);
      float o[18], n[18], a[6], z[4];
      for (int i = 0; i < 4096; ++i) {
        for (float& v : o) v = rng.normal();
        for (float& v : n) v = rng.normal();
        for (float& v : a) v = rng.uniform(-1, 1);
        metra::sample_skill(rng, z, 4);
        buffer.add(o, a, n, z, i % 200 == 199, 1.0f);
      }
      metra::Minibatch batch;
      batch.resize(18, 6, 4, 256);
      const int steps = width == 256 ? steps_256 : steps_256 / 6 + 1;
      for (int i = 0; i < 3; ++i) {
        buffer.sample(rng, &batch);
        m.update(batch, rng);
      }
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < steps; ++i) {
        buffer.sample(rng, &batch);
        m.update(batch, rng);
      }
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::printf("%6d %8d %8d %12.1f\n", width, threads, steps, steps / s);
    }
  }
  return 0;
}
