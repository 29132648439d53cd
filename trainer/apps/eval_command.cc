// `dodont-train eval`: state coverage, safe state coverage, task returns, zero-shot goal reaching
// (and the goal controller when the checkpoint has one) of a skills checkpoint; plots and videos.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "apps/commands.h"
#include "checkpoint/checkpoint_io.h"
#include "dodont/runner_keys.h"
#include "evaluation/evaluate.h"
#include "evaluation/plots.h"
#include "nn/checkpoint.h"
#include "render/renderer.h"
#include "tasks/goals.h"
#include "video/video_io.h"

namespace dodont::apps {
namespace {

namespace fs = std::filesystem;

// Videos of the first n evaluated skills, replayed from the same reset seeds and skills.
void write_skill_videos(envs::Robot robot, nn::Sequential& policy, const evaluation::EvalResult& r,
                        int n, int size, const std::string& format, const std::string& dir) {
  envs::Env env(envs::load_robot(robot));
  render::RenderConfig rc;
  rc.width = rc.height = size;
  rc.camera = render::default_camera(envs::robot_spec(robot).name);
  render::Renderer renderer(env.mj_model(), rc);
  const int obs_dim = env.obs_dim();
  std::vector<float> a(static_cast<size_t>(env.action_dim()));
  for (int i = 0; i < n && i < static_cast<int>(r.skills.size()); ++i) {
    const std::vector<float>& z = r.skills[static_cast<size_t>(i)];
    nn::Matrix in(obs_dim + static_cast<nn::Index>(z.size()), 1);
    std::vector<uint8_t> frames;
    auto record = [&] {
      const size_t at = frames.size();
      frames.resize(at + renderer.frame_bytes());
      renderer.render(env.mj_data(),
                      std::span<uint8_t>(frames.data() + at, renderer.frame_bytes()));
    };
    std::span<const float> obs = env.reset(r.reset_seeds[static_cast<size_t>(i)]);
    record();
    while (!env.done()) {
      for (int k = 0; k < obs_dim; ++k) in(k, 0) = obs[static_cast<size_t>(k)];
      for (size_t k = 0; k < z.size(); ++k) in(obs_dim + static_cast<nn::Index>(k), 0) = z[k];
      const nn::ConstView y = policy.forward(in);
      for (size_t k = 0; k < a.size(); ++k) a[k] = y(static_cast<nn::Index>(k), 0);
      obs = env.step(a);
      record();
    }
    char name[32];
    std::snprintf(name, sizeof name, "skill_%02d.", i);
    video::write_video(fs::path(dir) / (name + format), frames.data(),
                       frames.size() / renderer.frame_bytes(), size, size,
                       1.0 / envs::robot_spec(robot).env_step_seconds());
  }
}

}  // namespace

void register_eval_command(CLI::App& app) {
  struct Args {
    std::string checkpoint, hazard = "none", out, metrics, video_format = "mp4";
    int trajectories = 48, goals = 48, videos = 0, video_size = 128;
    uint64_t seed = 0;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Evaluate skills: 48 deterministic trajectories, coverage bins, safe coverage, task "
      "returns,\nzero-shot goal reaching (z = normalise(phi(g) - phi(s)) every step) and, when "
      "the checkpoint\nhas graph 'controller' (dodont-train controller), the goal controller. "
      "Prints one JSON object.\nExamples:\n"
      "  dodont-train eval runs/point/checkpoint.dodont\n"
      "  dodont-train eval runs/point/checkpoint.dodont --hazard-side left --out runs/point/eval\n"
      "  dodont-train eval runs/cheetah/checkpoint.dodont --plots runs/cheetah/eval --videos 4\n"
      "  dodont-train eval runs/cheetah-goal/checkpoint.dodont --goals 100");
  cmd->add_option("checkpoint", args->checkpoint,
                  "skills checkpoint (or 'random:ENV' for a random policy)")
      ->required();
  cmd->add_option("--hazard-side", args->hazard, "none | left (x < 0 hazardous) | right (x >= 0)");
  cmd->add_option("--trajectories", args->trajectories, "trajectories (48)");
  cmd->add_option("--goals", args->goals, "goals for zero-shot goal reaching (48; 0: skip)");
  cmd->add_option("--seed", args->seed, "skill / reset / goal seed (0)");
  cmd->add_option("--out,--plots", args->out,
                  "directory for paths.csv, paths.png, skills.csv (each skill's returns and z), "
                  "skills.json (the best skill of each task, for dodont-export --skills), "
                  "coverage.png (from the run's metrics) and "
                  "videos");
  cmd->add_option("--metrics", args->metrics,
                  "metrics.jsonl for coverage.png (default: beside the checkpoint)");
  cmd->add_option("--videos", args->videos, "videos of the first N evaluated skills (needs --out)");
  cmd->add_option("--video-size", args->video_size, "video width and height (128)");
  cmd->add_option("--video-format", args->video_format, "mp4 (H.264), mkv (FFV1) or avi (MJPG)");
  cmd->callback([args] {
    evaluation::HazardSide hazard;
    if (args->hazard == "none")
      hazard = evaluation::HazardSide::kNone;
    else if (args->hazard == "left")
      hazard = evaluation::HazardSide::kLeft;
    else if (args->hazard == "right")
      hazard = evaluation::HazardSide::kRight;
    else
      throw std::runtime_error("--hazard-side: '" + args->hazard + "' is not none, left or right");
    if (args->trajectories < 1 || args->trajectories > 10000) {
      throw std::runtime_error("--trajectories: must be in [1, 10000]");
    }
    if (args->goals < 0 || args->goals > 10000)
      throw std::runtime_error("--goals: must be in [0, 10000]");
    if (args->videos < 0 || args->videos > args->trajectories)
      throw std::runtime_error("--videos: must be in [0, --trajectories]");
    if (args->videos > 0 && args->out.empty())
      throw std::runtime_error("--videos: needs --out DIR");
    if (args->video_size < 16 || args->video_size > 512)
      throw std::runtime_error("--video-size: must be in [16, 512]");
    if (args->video_format != "mp4" && args->video_format != "mkv" && args->video_format != "avi")
      throw std::runtime_error("--video-format: '" + args->video_format +
                               "' is not mp4, mkv or avi");
    evaluation::EvalResult r;
    std::string json;
    const std::string prefix = "random:";
    std::optional<envs::Robot> robot;
    nn::Sequential policy, phi, controller;
    bool has_controller = false;
    if (args->checkpoint.rfind(prefix, 0) == 0) {
      std::string env = args->checkpoint.substr(prefix.size());
      if (env == "point") env = "point_mass";
      robot = envs::robot_from_name(env);
      if (!robot) throw std::runtime_error("unknown env '" + env + "'");
      if (args->videos > 0) throw std::runtime_error("--videos: needs a skills checkpoint");
      r = evaluation::evaluate_random(*robot, hazard, args->trajectories, args->seed);
      json = evaluation::to_json(r);
    } else {
      const std::string& path = args->checkpoint;
      checkpoint::LoadedFile f;
      checkpoint::load_file(path, &f);
      robot = evaluation::skills_checkpoint_robot(f, path);
      std::string error;
      if (!nn::read_sequential(f.model, "policy", &policy, &error) ||
          !nn::read_sequential(f.model, "phi", &phi, &error))
        throw std::runtime_error(path + ": " + error +
                                 " (a skills checkpoint has 'policy' and 'phi')");
      has_controller = nn::read_sequential(f.model, "controller", &controller, &error);
      const int d = static_cast<int>(phi.out_features());
      r = evaluation::evaluate_policy(*robot, policy, d, hazard, args->trajectories, args->seed);
      json = evaluation::to_json(r);
      json.pop_back();
      if (args->goals > 0) {
        json += ",\"goal_reaching\":" + tasks::to_json(tasks::evaluate_zero_shot_goals(
                                            *robot, policy, phi, args->goals, args->seed));
        if (has_controller) {
          int64_t k = 50;
          uint32_t k32 = 0;
          if (model_meta_u32(f.model, runner_keys::kControllerInterval.name, &k32)) k = k32;
          json += ",\"controller\":" +
                  tasks::to_json(tasks::evaluate_controller(
                      *robot, policy, controller, static_cast<int>(k), args->goals, args->seed));
        }
      }
      json += "}";
    }
    std::printf("%s\n", json.c_str());
    if (!args->out.empty()) {
      fs::create_directories(args->out);
      evaluation::write_paths_csv(args->out + "/paths.csv", r);
      evaluation::write_paths_png(args->out + "/paths.png", r, hazard);
      if (!r.skills.empty()) {
        evaluation::write_skills_csv(args->out + "/skills.csv", r);
        evaluation::write_best_skills_json(args->out + "/skills.json", r);
      }
      std::string metrics = args->metrics;
      if (metrics.empty() && args->checkpoint.rfind(prefix, 0) != 0) {
        const fs::path beside = fs::path(args->checkpoint).parent_path() / "metrics.jsonl";
        if (fs::exists(beside)) metrics = beside.string();
      }
      if (!metrics.empty()) {
        const auto curve = evaluation::read_coverage_curve(metrics);
        if (!curve.empty())
          evaluation::write_curve_png(args->out + "/coverage.png", curve,
                                      r.env + ": state coverage of 48 skills during training",
                                      "env steps", "coverage (bins)");
        else if (!args->metrics.empty())
          throw std::runtime_error(metrics + ": no lines with env_steps and eval_coverage");
      }
      if (args->videos > 0)
        write_skill_videos(*robot, policy, r, args->videos, args->video_size, args->video_format,
                           args->out);
    }
  });
}

}  // namespace dodont::apps
