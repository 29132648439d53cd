// Instruction-network throughput: training frame pairs/s (random shift + forward + backward + Adam,
// batch 256, channels 32-64-128-256) and scoring pairs/s, at 1 and 2 threads (or the thread counts
// given as arguments). The PyTorch peer of the same step is tools/bench/instruction_torch_peer.py;
// tools/bench/instruction_vs_torch.py runs both in one run and prints them side by side.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "instruction/instruction_train.h"
#include "nn/matmul.h"

int main(int argc, char** argv) {
  using namespace dodont;
  using Clock = std::chrono::steady_clock;
  // Synthetic videos: the cost does not depend on the pixels.
  video::PairDataset data;
  nn::Rng pix(7);
  for (int v = 0; v < 4; ++v) {
    video::Video vid;
    vid.path = "synthetic" + std::to_string(v);
    vid.height = vid.width = 64;
    vid.rgb.resize(64 * 64 * 3 * 300);
    for (auto& b : vid.rgb) b = static_cast<uint8_t>(pix.below(256));
    data.add(std::move(vid), static_cast<float>(v % 2));
  }
  std::vector<int> thread_counts;
  for (int i = 1; i < argc; ++i) thread_counts.push_back(std::atoi(argv[i]));
  if (thread_counts.empty()) thread_counts = {1, 2};
  for (const int threads : thread_counts) {
    if (threads < 1 || threads > 2) {
      std::fprintf(stderr, "dodont_instruction_bench: thread counts are 1 or 2\n");
      return 1;
    }
    instruction::InstructionConfig c;
    c.batch = 256;
    c.epochs = 1;
    c.threads = threads;
    c.val_fraction = 0;
    c.epoch_pairs = 2560;  // 10 steps of 256 per epoch
    video::VideoSplit split{{0, 1, 2, 3}, {}};
    // One warm-up epoch, then the measured one.
    instruction::TrainSummary s;
    nn::Sequential net = instruction::train_instruction(data, split, c, &s);
    c.epochs = 2;
    instruction::train_instruction(data, split, c, &s);
    const double train_rate = s.epochs.back().pairs_per_second;
    const std::vector<video::FramePair> pairs = data.pairs({0, 1, 2, 3});
    instruction::predict_pairs(net, true, data, pairs);
    const auto t0 = Clock::now();
    instruction::predict_pairs(net, true, data, pairs);
    const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
    std::printf(
        "threads %d: training %.0f pairs/s (batch 256, incl. shift), scoring %.0f pairs/s "
        "(chunks of 256)\n",
        threads, train_rate, static_cast<double>(pairs.size()) / secs);
  }
  return 0;
}
