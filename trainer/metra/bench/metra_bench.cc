// SAC + METRA gradient steps per second at cheetah sizes (obs 18, action 6, D 4), batch 256, for
// widths 256 and 1024 on 1 and 2 threads. The same-run PyTorch peer is
// tools/bench/metra_torch_peer.py; tools/bench/metra_vs_torch.py runs both and prints ratios.
//   dodont_metra_bench [STEPS_AT_256 [WIDTH [THREADS]]]   (STEPS at 1024: STEPS / 6 + 1)
#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "metra/metra.h"
#include "nn/matmul.h"

namespace {
// CPU seconds of the whole process (both threads): on the loaded shared machine the wall clock
// also counts time other developers' jobs held the cores.
double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}
}  // namespace

int main(int argc, char** argv) {
  using namespace dodont;
  const int steps_256 = argc > 1 ? std::atoi(argv[1]) : 60;
  const int only_width = argc > 2 ? std::atoi(argv[2]) : 0;
  const int only_threads = argc > 3 ? std::atoi(argv[3]) : 0;
  if (steps_256 < 1 || only_width < 0 || only_threads < 0 || only_threads > 2) {
    std::fprintf(stderr, "usage: dodont_metra_bench [STEPS_AT_256 [WIDTH [THREADS (1|2)]]]\n");
    return 2;
  }
  std::printf("SAC+METRA gradient step, obs 18, action 6, skill 4, batch 256\n");
  std::printf("%6s %8s %8s %12s %16s %18s\n", "width", "threads", "steps", "steps/s", "CPU ms/step",
              "steps/CPU-second");
  const std::vector<int> widths =
      only_width ? std::vector<int>{only_width} : std::vector<int>{256, 1024};
  for (int width : widths) {
    for (int threads : {1, 2}) {
      if (only_threads && threads != only_threads) continue;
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
      const double cpu0 = process_cpu_seconds();
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < steps; ++i) {
        buffer.sample(rng, &batch);
        m.update(batch, rng);
      }
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double cpu = process_cpu_seconds() - cpu0;
      std::printf("%6d %8d %8d %12.1f %16.2f %18.1f\n", width, threads, steps, steps / s,
                  1e3 * cpu / steps, steps / cpu);
    }
  }
  return 0;
}
