// Env steps/s of each robot against raw mj_step on the same model, trajectories and run.
//
// "raw mj_step (env/s)" is bare mj_step doing the physics of the same env steps (physics steps
// per env step in column 2), so env/raw is the cost of the env layer: resets (the cheetah's
// 200 settling steps, the quadruped's height search), the legacy step split, observations, rewards.
//
// usage: dodont_env_bench [--episodes N] [--robot NAME]
//   --episodes N   200-step episodes per robot (default 20), resets included in the env timing
//   --robot NAME   cheetah, quadruped or point_mass (default: all three)
// Examples:
//   dodont_env_bench
//   dodont_env_bench --robot quadruped --episodes 50
//   DODONT_MODELS_DIR=/opt/mjcf dodont_env_bench --episodes 5
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "envs/env.h"

namespace {

using Clock = std::chrono::steady_clock;
using dodont::envs::Env;
using dodont::envs::Rng;
using dodont::envs::Robot;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Figures {
  double env_steps_per_s;      // env steps (action repeat and sub-steps inside), resets included
  double reset_ms;             // mean reset() time
  double step_only_per_s;      // env steps/s with the reset time left out
  double raw_env_steps_per_s;  // the same physics steps by bare mj_step, resets excluded
};

// One timing run of `episodes` episodes with uniform random actions. Each episode runs twice from
// the same start (the whole mjData copied after reset): through the env, and replayed with bare
// mj_step and the same ctrl (no observation, no reward, no reset).
Figures measure_once(const std::shared_ptr<const dodont::envs::RobotModel>& model, int episodes) {
  const auto& spec = model->spec();
  const mjModel* m = model->mj();
  Env env(model);
  mjData* raw = mj_makeData(m);
  Rng rng(1);
  const size_t nu = static_cast<size_t>(spec.action_dim);
  const size_t steps = static_cast<size_t>(spec.episode_steps);
  const int physics_per_step = spec.control_substeps * spec.action_repeat;
  std::vector<float> actions(steps * nu);

  double env_s = 0.0, reset_s = 0.0, raw_s = 0.0;
  for (int e = 0; e < episodes; ++e) {
    for (float& a : actions) a = static_cast<float>(rng.uniform(-1.0, 1.0));
    auto t0 = Clock::now();
    env.reset(rng);
    reset_s += seconds_since(t0);
    mj_copyData(raw, m, env.mj_data());
    for (size_t t = 0; t < steps; ++t) {
      env.step(std::span<const float>(actions).subspan(t * nu, nu));
    }
    env_s += seconds_since(t0);

    t0 = Clock::now();
    for (size_t t = 0; t < steps; ++t) {
      const float* a = actions.data() + t * nu;
      for (int u = 0; u < m->nu; ++u) {
        double lo = m->actuator_ctrlrange[2 * u], hi = m->actuator_ctrlrange[2 * u + 1];
        raw->ctrl[u] = lo + 0.5 * (a[u] + 1.0) * (hi - lo);
      }
      for (int k = 0; k < physics_per_step; ++k) mj_step(m, raw);
    }
    raw_s += seconds_since(t0);
  }
  mj_deleteData(raw);
  double n = static_cast<double>(episodes) * static_cast<double>(steps);
  return Figures{n / env_s, 1e3 * reset_s / episodes, n / (env_s - reset_s), n / raw_s};
}

// Median of three runs per figure: the machine is shared, single runs are noisy.
Figures measure(Robot robot, int episodes) {
  auto model = dodont::envs::load_robot(robot);
  std::vector<Figures> runs;
  for (int i = 0; i < 3; ++i) runs.push_back(measure_once(model, episodes));
  auto median = [&](double Figures::*field) {
    std::vector<double> v;
    for (const Figures& f : runs) v.push_back(f.*field);
    std::sort(v.begin(), v.end());
    return v[1];
  };
  return Figures{median(&Figures::env_steps_per_s), median(&Figures::reset_ms),
                 median(&Figures::step_only_per_s), median(&Figures::raw_env_steps_per_s)};
}

[[noreturn]] void usage_error(const char* message) {
  std::fprintf(stderr, "dodont_env_bench: %s (see --help)\n", message);
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  int episodes = 20;
  std::vector<Robot> robots(dodont::envs::all_robots().begin(), dodont::envs::all_robots().end());
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::printf(
          "usage: dodont_env_bench [--episodes N] [--robot NAME]\n"
          "  --episodes N   200-step episodes per robot (default 20)\n"
          "  --robot NAME   cheetah, quadruped or point_mass (default: all)\n"
          "examples:\n  dodont_env_bench\n  dodont_env_bench --robot quadruped --episodes 50\n"
          "  DODONT_MODELS_DIR=/opt/mjcf dodont_env_bench --episodes 5\n");
      return 0;
    }
    if (i + 1 >= argc) usage_error(("missing value after " + arg).c_str());
    std::string value = argv[++i];
    if (arg == "--episodes") {
      char* end = nullptr;
      long n = std::strtol(value.c_str(), &end, 10);
      if (*end != '\0' || n < 1 || n > 100000) usage_error("--episodes must be 1..100000");
      episodes = static_cast<int>(n);
    } else if (arg == "--robot") {
      auto r = dodont::envs::robot_from_name(value);
      if (!r) usage_error(("unknown robot '" + value + "'").c_str());
      robots = {*r};
    } else {
      usage_error(("unknown option '" + arg + "'").c_str());
    }
  }
  try {
    std::printf("%d episodes x 200 steps per run, median of 3 runs\n", episodes);
    std::printf("%-11s %8s %13s %10s %13s %19s %8s %13s\n", "robot", "physics", "env steps/s",
                "reset ms", "steps only/s", "raw mj_step (env/s)", "env/raw", "steps only/raw");
    for (Robot r : robots) {
      const auto& spec = dodont::envs::robot_spec(r);
      Figures f = measure(r, episodes);
      std::printf("%-11s %8d %13.0f %10.3f %13.0f %19.0f %8.3f %13.3f\n", spec.name,
                  spec.control_substeps * spec.action_repeat, f.env_steps_per_s, f.reset_ms,
                  f.step_only_per_s, f.raw_env_steps_per_s,
                  f.env_steps_per_s / f.raw_env_steps_per_s,
                  f.step_only_per_s / f.raw_env_steps_per_s);
    }
  } catch (const dodont::envs::EnvError& e) {
    std::fprintf(stderr, "dodont_env_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
