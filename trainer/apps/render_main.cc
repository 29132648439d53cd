// dodont-render: records episodes of a robot as videos (at the instruction network's camera and
// resolution) with the state trajectory beside each as CSV, for making Do's and Don'ts in
// simulation and for watching what a policy learned.
#include <CLI/CLI.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include "envs/env.h"
#include "instruction/camera_record.h"
#include "instruction/instruction_net.h"
#include "instruction/trajectory_csv.h"
#include "nn/rng.h"
#include "render/renderer.h"
#include "video/video_io.h"

namespace {

using namespace dodont;

[[noreturn]] void fail(const std::string& what) {
  std::fprintf(stderr, "dodont-render: %s\n", what.c_str());
  std::exit(1);
}

// Where actions come from. A checkpoint policy is graph `policy`: input obs (a task expert) or
// [obs, z] (a skill policy, z of skill_dim), output the action (action_dim, used clamped) or SAC's
// [mean, log_std] (2 action_dim: tanh(mean), the deterministic action).
struct ActionSource {
  enum Kind { kRandom, kMoveRight, kMoveLeft, kRunForward, kRunBackward, kPolicy } kind = kRandom;
  double step_seconds = 0;  // env seconds per step (the scripted gait's clock)
  nn::Sequential policy;
  int skill_dim = 0;
  std::vector<float> skill;  // fixed skill, or empty: a random unit skill per episode
};

// The cheetah's scripted open-loop gaits: a_i = sin(2 pi f t + phase0 + phi_i), all six joints at
// full amplitude ({f in Hz, phi_0..phi_5} in actuator order bthigh, bshin, bfoot, fthigh, fshin,
// ffoot). Found by a random search then a hill climb on the final x of 4 s (200-step) episodes;
// from a random phase0 they end about 5-9 m forward and 5-8 m backward (random actions: within
// about 1 m).
constexpr std::array<double, 7> kRunForward = {2.144, 3.627, 2.341, 2.709, 3.222, 4.112, -0.203};
constexpr std::array<double, 7> kRunBackward = {4.601, 0.311, 6.874, 4.453, 1.612, 4.995, 5.811};

void act(ActionSource& src, std::span<const float> obs, const std::vector<float>& z, int step,
         double phase0, nn::Rng& rng, std::vector<float>* a) {
  const size_t n = a->size();
  switch (src.kind) {
    case ActionSource::kRandom:
      for (auto& v : *a) v = rng.uniform(-1.0f, 1.0f);
      return;
    case ActionSource::kMoveRight:
    case ActionSource::kMoveLeft:
      // Full push along x; a random sideways push so no two videos are alike.
      (*a)[0] = src.kind == ActionSource::kMoveRight ? 1.0f : -1.0f;
      (*a)[1] = rng.uniform(-0.5f, 0.5f);
      return;
    case ActionSource::kRunForward:
    case ActionSource::kRunBackward: {
      const std::array<double, 7>& g =
          src.kind == ActionSource::kRunForward ? kRunForward : kRunBackward;
      const double phase = 2 * M_PI * g[0] * step * src.step_seconds + phase0;
      for (size_t i = 0; i < n; ++i) (*a)[i] = static_cast<float>(std::sin(phase + g[1 + i]));
      return;
    }
    case ActionSource::kPolicy: {
      nn::Matrix x(static_cast<nn::Index>(obs.size() + z.size()), 1);
      for (size_t i = 0; i < obs.size(); ++i) x(static_cast<nn::Index>(i), 0) = obs[i];
      for (size_t i = 0; i < z.size(); ++i) x(static_cast<nn::Index>(obs.size() + i), 0) = z[i];
      const nn::ConstView y = src.policy.forward(x);
      const bool sac_head = static_cast<size_t>(y.rows()) == 2 * n;
      for (size_t i = 0; i < n; ++i) {
        const float v = y(static_cast<nn::Index>(i), 0);
        (*a)[i] = sac_head ? std::tanh(v) : std::fmax(-1.0f, std::fmin(1.0f, v));
      }
      return;
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app(
      "dodont-render: record episodes as videos (64x64 by default) plus state CSVs.\n"
      "Examples:\n"
      "  dodont-render --env point_mass --controller move-right --episodes 4 --out do/\n"
      "  dodont-render --env point_mass --controller move-left --episodes 4 --out dont/\n"
      "  dodont-render --env cheetah --controller run-forward --episodes 8 --out do/\n"
      "  dodont-render --env cheetah --random --episodes 8 --out dont/ --format mp4\n"
      "  dodont-render --env cheetah --policy skills.ddnt --skill 1,0,0,0 --out run/\n"
      "  dodont-render --env cheetah --task-expert run_expert.ddnt --episodes 8 --out do/");
  std::string env_name, policy_path, expert_path, controller, out_dir, format = "mkv", prefix;
  bool random = false;
  int episodes = 1, size = 64, max_steps = -1;
  uint64_t seed = 1;
  double fps = 25;
  std::vector<float> skill;
  app.add_option("--env", env_name, "cheetah, quadruped or point_mass")->required();
  auto* g = app.add_option_group("actions", "where actions come from (exactly one)");
  g->add_option("--policy", policy_path, "checkpoint with float graph 'policy' (skill policy)");
  g->add_option("--task-expert", expert_path, "checkpoint with float graph 'policy' (no skill)");
  g->add_flag("--random", random, "uniform random actions in [-1, 1]");
  g->add_option("--controller", controller,
                "scripted: move-right or move-left (point_mass), run-forward or run-backward "
                "(cheetah, open-loop gaits)");
  g->require_option(1);
  app.add_option("--skill", skill, "skill z for --policy (default: random unit z per episode)")
      ->delimiter(',');
  app.add_option("--episodes", episodes)->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--max-steps", max_steps,
                 "stop episodes after this many steps (default: the full episode; 0: one frame)")
      ->check(CLI::Range(0, 1000000));
  app.add_option("--out", out_dir, "output directory (created)")->required();
  app.add_option("--format", format, "mkv (FFV1, lossless), mp4 (H.264) or avi (MJPG)")
      ->capture_default_str()
      ->check(CLI::IsMember({"mkv", "mp4", "avi"}));
  app.add_option("--size", size, "frame width and height")
      ->capture_default_str()
      ->check(CLI::Range(16, 256));
  app.add_option("--seed", seed, "episode k resets with seed + k")->capture_default_str();
  app.add_option("--fps", fps)->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--prefix", prefix, "file name prefix (default: the action source)");
  std::string floor = "model";
  app.add_option("--floor", floor,
                 "model (the MJCF's checker) or gradient (coloured along x and y, the paper's "
                 "pixel setting: position and direction visible)")
      ->capture_default_str()
      ->check(CLI::IsMember({"model", "gradient"}));
  CLI11_PARSE(app, argc, argv);

  const auto robot = envs::robot_from_name(env_name);
  if (!robot) fail("--env: unknown robot '" + env_name + "' (cheetah, quadruped, point_mass)");
  ActionSource src;
  std::string label;
  std::string error;
  if (random) {
    src.kind = ActionSource::kRandom;
    label = "random";
  } else if (!controller.empty()) {
    const bool point_mass = *robot == envs::Robot::kPointMass;
    const bool cheetah = *robot == envs::Robot::kCheetah;
    if (point_mass && controller == "move-right") {
      src.kind = ActionSource::kMoveRight;
    } else if (point_mass && controller == "move-left") {
      src.kind = ActionSource::kMoveLeft;
    } else if (cheetah && controller == "run-forward") {
      src.kind = ActionSource::kRunForward;
    } else if (cheetah && controller == "run-backward") {
      src.kind = ActionSource::kRunBackward;
    } else {
      fail("--controller: unknown '" + controller + "' for " + env_name +
           " (point_mass: move-right, move-left; cheetah: run-forward, run-backward)");
    }
    label = controller;
  } else {
    src.kind = ActionSource::kPolicy;
    const std::string& path = policy_path.empty() ? expert_path : policy_path;
    if (!instruction::load_float_graph(path, "policy", &src.policy, &error)) fail(error);
    label = policy_path.empty() ? "expert" : "policy";
  }
  if (prefix.empty()) prefix = label;

  try {
    auto model = envs::load_robot(*robot);
    envs::Env env(model);
    const int obs_dim = env.obs_dim(), nu = env.action_dim();
    if (src.kind == ActionSource::kPolicy) {
      const int in = static_cast<int>(src.policy.in_features());
      const int out = static_cast<int>(src.policy.out_features());
      src.skill_dim = in - obs_dim;
      if (src.skill_dim < 0 || (!expert_path.empty() && src.skill_dim != 0)) {
        fail("graph 'policy' takes " + std::to_string(in) + " inputs; " + env_name + " has " +
             std::to_string(obs_dim) + " observations" +
             (expert_path.empty() ? "" : " (a task expert takes exactly those)"));
      }
      if (out != nu && out != 2 * nu) {
        fail("graph 'policy' gives " + std::to_string(out) + " outputs; " + env_name + " has " +
             std::to_string(nu) + " actions (or 2x for mean, log_std)");
      }
      if (!skill.empty() && static_cast<int>(skill.size()) != src.skill_dim) {
        fail("--skill has " + std::to_string(skill.size()) + " values, the policy takes " +
             std::to_string(src.skill_dim));
      }
    }
    src.step_seconds = env.spec().env_step_seconds();
    render::RenderConfig rc;
    rc.width = rc.height = size;
    rc.camera = render::default_camera(env_name);
    render::floor_from_name(floor, &rc.floor);
    render::Renderer renderer(env.mj_model(), rc);
    const instruction::CameraRecord camera =
        instruction::camera_record(env.mj_model(), env.spec().name, rc);
    std::filesystem::create_directories(out_dir);
    nn::Rng rng(seed ^ 0x5eed);
    std::vector<float> a(static_cast<size_t>(nu));
    for (int ep = 0; ep < episodes; ++ep) {
      std::vector<float> z;
      if (src.skill_dim > 0) {
        z = skill;
        if (z.empty()) {
          double norm = 0;
          for (int i = 0; i < src.skill_dim; ++i) {
            z.push_back(rng.normal());
            norm += double(z.back()) * z.back();
          }
          for (auto& v : z) v = static_cast<float>(v / std::sqrt(std::max(norm, 1e-12)));
        }
      }
      instruction::Trajectory t;
      t.obs_dim = obs_dim;
      t.nq = env.mj_model()->nq;
      t.nv = env.mj_model()->nv;
      t.action_dim = nu;
      std::vector<uint8_t> frames;
      auto record = [&](std::span<const float> obs) {
        const mjData* d = env.mj_data();
        t.obs.emplace_back(obs.begin(), obs.end());
        t.qpos.emplace_back(d->qpos, d->qpos + t.nq);
        t.qvel.emplace_back(d->qvel, d->qvel + t.nv);
        t.action.emplace_back(static_cast<size_t>(nu), std::nanf(""));
        const size_t at = frames.size();
        frames.resize(at + renderer.frame_bytes());
        renderer.render(d, std::span<uint8_t>(frames.data() + at, renderer.frame_bytes()));
      };
      // The scripted gait starts at a random phase so no two episodes are alike.
      const double phase0 = rng.uniform(0.0f, 6.2831853f);
      std::span<const float> obs = env.reset(seed + static_cast<uint64_t>(ep));
      record(obs);
      for (int step = 0; !env.done() && step != max_steps; ++step) {
        act(src, obs, z, step, phase0, rng, &a);
        t.action.back().assign(a.begin(), a.end());
        obs = env.step(a);
        record(obs);
      }
      char name[64];
      std::snprintf(name, sizeof(name), "%s_%04d", prefix.c_str(), ep);
      const std::filesystem::path base = std::filesystem::path(out_dir) / name;
      const std::string video_path = base.string() + "." + format;
      video::write_video(video_path, frames.data(), t.rows(), size, size, fps);
      instruction::write_camera_sidecar(video_path, camera);
      instruction::write_trajectory_csv(base.string() + ".csv", t);
      const envs::Position p = env.position();
      std::fprintf(stderr, "episode %d/%d: %s.%s, %zu frames, final x %.2f y %.2f\n", ep + 1,
                   episodes, base.c_str(), format.c_str(), t.rows(), p.x, p.y);
    }
  } catch (const std::exception& e) {
    fail(e.what());
  }
  return 0;
}
