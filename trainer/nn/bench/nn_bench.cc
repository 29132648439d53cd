// Training-speed benchmark of trainer/nn: forward + backward + Adam of a 3-layer MLP, and a step
// with the network passes of one METRA + SAC gradient step, at widths 256 and 1024, batch 256,
// on 1 and 2 threads. Compare with the PyTorch figures in docs/facts/performance.md §2
// (METRA + SAC, cheetah sizes, batch 256: 68 / 7.5 steps/s at width 256 / 1024 on one thread with
// AVX-512 OpenBLAS; 81 / 13 on two).
//
// Usage: nn_bench [--quick]   (--quick: fewer repetitions, for a smoke run)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <functional>
#include <vector>

#include "nn/adam.h"
#include "nn/matmul.h"
#include "nn/sequential.h"

namespace nn = dodont::nn;
using nn::Index;
using nn::Matrix;

namespace {

// Cheetah sizes (docs/facts/metra-dmc.md §1.6, §1.2): 18-D state obs, 6-D action, 4-D skill.
constexpr Index kObs = 18, kAct = 6, kSkill = 4, kBatch = 256;

Matrix random_matrix(Index rows, Index cols, nn::Rng& rng) {
  Matrix m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = rng.uniform(-1.0f, 1.0f);
  return m;
}

struct Rate {
  double steps_per_s;      // wall clock, median run
  double cpu_ms_per_step;  // process CPU time (all threads), same run
};

// Median rate of `step` over `runs` runs of `steps` steps, after 3 warm-up steps. CPU time is
// printed too: on a shared 2-vCPU machine it shows what a step costs when the neighbours are busy.
Rate measure(const std::function<void()>& step, int runs, int steps) {
  for (int i = 0; i < 3; ++i) step();
  std::vector<Rate> rates;
  for (int r = 0; r < runs; ++r) {
    const std::clock_t c0 = std::clock();
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < steps; ++i) step();
    const std::chrono::duration<double> dt = std::chrono::steady_clock::now() - t0;
    const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    rates.push_back({steps / dt.count(), 1e3 * cpu / steps});
  }
  std::sort(rates.begin(), rates.end(),
            [](const Rate& a, const Rate& b) { return a.steps_per_s < b.steps_per_s; });
  return rates[rates.size() / 2];
}

nn::Sequential mlp(Index in, Index width, Index out, nn::Act act, nn::Rng& rng) {
  nn::MlpSpec spec;
  spec.in = in;
  spec.hidden = {width, width};
  spec.out = out;
  spec.hidden_act = act;
  return nn::make_mlp(spec, rng);
}

// One MLP (in -> w -> w -> 1, ReLU) trained on a fixed batch: forward, backward, Adam.
struct MlpStep {
  nn::Rng rng{1};
  nn::Sequential net;
  nn::Adam adam;
  Matrix x, dy;
  explicit MlpStep(Index width)
      : net(mlp(kObs + kSkill + kAct, width, 1, nn::Act::kRelu, rng)),
        adam(net.params(), nn::AdamConfig{1e-4}),
        x(random_matrix(kObs + kSkill + kAct, kBatch, rng)),
        dy(random_matrix(1, kBatch, rng)) {}
  void operator()() {
    adam.zero_grad();
    net.forward(x);
    net.backward(dy, false);
    adam.step();
  }
};

// The network passes of one METRA + SAC gradient step in order (docs/facts/metra-dmc.md §1.3):
// phi update on (s, s') as one 2B batch, reward recompute, critic update (target action from pi,
// two target critics, two critics), policy update (pi, both critics back to the action), Polyak.
// Losses are replaced by fixed upstream gradients and the Gaussian head by a copy: the elementwise
// work they add is small next to the products.
struct MetraSacStep {
  nn::Rng rng{2};
  nn::Sequential phi, pi, q1, q2, q1_target, q2_target;
  std::vector<nn::ParamRef> q_params, q_target_params;
  nn::Adam phi_opt, pi_opt, q_opt;
  Matrix s_pair, phi_dy, pi_in, q_in, q_dy, pi_dy, q_dy_action;
  explicit MetraSacStep(Index width)
      : phi(mlp(kObs, width, kSkill, nn::Act::kRelu, rng)),
        pi(mlp(kObs + kSkill, width, 2 * kAct, nn::Act::kTanh, rng)),
        q1(mlp(kObs + kSkill + kAct, width, 1, nn::Act::kRelu, rng)),
        q2(mlp(kObs + kSkill + kAct, width, 1, nn::Act::kRelu, rng)),
        q1_target(mlp(kObs + kSkill + kAct, width, 1, nn::Act::kRelu, rng)),
        q2_target(mlp(kObs + kSkill + kAct, width, 1, nn::Act::kRelu, rng)),
        q_params(concat(q1.params(), q2.params())),
        q_target_params(concat(q1_target.params(), q2_target.params())),
        phi_opt(phi.params(), nn::AdamConfig{1e-4}),
        pi_opt(pi.params(), nn::AdamConfig{1e-4}),
        q_opt(q_params, nn::AdamConfig{1e-4}),
        s_pair(random_matrix(kObs, 2 * kBatch, rng)),
        phi_dy(random_matrix(kSkill, 2 * kBatch, rng)),
        pi_in(random_matrix(kObs + kSkill, kBatch, rng)),
        q_in(random_matrix(kObs + kSkill + kAct, kBatch, rng)),
        q_dy(random_matrix(1, kBatch, rng)),
        pi_dy(random_matrix(2 * kAct, kBatch, rng)),
        q_dy_action(kObs + kSkill + kAct, kBatch) {}
  static std::vector<nn::ParamRef> concat(std::vector<nn::ParamRef> a,
                                          const std::vector<nn::ParamRef>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  }
  void operator()() {
    // phi (s, s') and the dual step; then rewards from the updated phi.
    phi_opt.zero_grad();
    phi.forward(s_pair);
    phi.backward(phi_dy, false);
    phi_opt.step();
    phi.forward(s_pair);
    // Critics: a' ~ pi(s', z), min of the target critics, then both critics.
    q_in.bottomRows(kAct) = pi.forward(pi_in).topRows(kAct);
    q1_target.forward(q_in);
    q2_target.forward(q_in);
    q_opt.zero_grad();
    q1.forward(q_in);
    q1.backward(q_dy, false);
    q2.forward(q_in);
    q2.backward(q_dy, false);
    q_opt.step();
    // Policy: a~ ~ pi(s, z), min(Q1, Q2)(s, a~) back to the action, then into pi.
    pi_opt.zero_grad();
    q_in.bottomRows(kAct) = pi.forward(pi_in).topRows(kAct);
    q1.forward(q_in);
    q_dy_action = q1.backward(q_dy, true);
    q2.forward(q_in);
    q_dy_action += q2.backward(q_dy, true);
    pi_dy.topRows(kAct) = q_dy_action.bottomRows(kAct);
    pi.backward(pi_dy, false);
    pi_opt.step();
    nn::polyak_update(q_params, q_target_params, 0.005f);
  }
};

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      quick = true;
    } else {
      std::fprintf(stderr, "nn_bench: unknown argument '%s' (usage: nn_bench [--quick])\n",
                   argv[i]);
      return 2;
    }
  }
  const int runs = quick ? 1 : 5;
  std::printf(
      "trainer/nn benchmark: batch %td, cheetah sizes (obs %td, act %td, skill %td), "
      "median of %d runs\n",
      kBatch, kObs, kAct, kSkill, runs);
  std::printf("%-44s %6s %8s %10s %10s %12s\n", "work", "width", "threads", "steps/s", "ms/step",
              "cpu-ms/step");
  for (Index width : {Index{256}, Index{1024}}) {
    for (int threads : {1, 2}) {
      nn::set_num_threads(threads);
      const int steps = quick ? 3 : (width == 256 ? 200 : 20);
      MlpStep mlp_step(width);
      const Rate a = measure(std::ref(mlp_step), runs, steps * 4);
      std::printf("%-44s %6td %8d %10.1f %10.3f %12.3f\n", "MLP 28-w-w-1 fwd+bwd+Adam", width,
                  threads, a.steps_per_s, 1e3 / a.steps_per_s, a.cpu_ms_per_step);
      MetraSacStep metra(width);
      const Rate b = measure(std::ref(metra), runs, steps);
      std::printf("%-44s %6td %8d %10.1f %10.3f %12.3f\n",
                  "METRA+SAC network passes (PyTorch: see top)", width, threads, b.steps_per_s,
                  1e3 / b.steps_per_s, b.cpu_ms_per_step);
    }
  }
  nn::set_num_threads(1);
  return 0;
}
