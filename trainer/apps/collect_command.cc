// `dodont-train collect`: an offline dataset of task-agnostic transitions (uniform random
// actions, no task reward), as ExORL collects the data HILP learns its skills from.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "apps/commands.h"
#include "offline/dataset.h"

namespace dodont::apps {

namespace {

// Refuses an output the final atomic write could not create, before minutes of collection.
void check_writable(const std::string& out) {
  std::filesystem::path dir = std::filesystem::path(out).parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw std::runtime_error(out + ": no directory '" + dir.string() + "'");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw std::runtime_error(out + ": directory '" + dir.string() + "' is not writable");
  if (std::filesystem::is_directory(out, ec)) throw std::runtime_error(out + ": is a directory");
}

}  // namespace

void register_collect_command(CLI::App& app) {
  struct Args {
    std::string env, policy = "random", checkpoint, protocol = "metra", out;
    int episodes = 0, episode_length = 1000;
    int64_t seed = 0;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "collect",
      "Record an offline dataset: whole episodes from the robot's reset distribution, with no task "
      "reward\n(ExORL's protocol, HILP's data), of uniform random actions in [-1, 1] or of a "
      "trained skill policy\n(one skill a episode): s, a, s', episode boundaries and the MuJoCo "
      "state of every step\n(trainer/offline/DESIGN.md). Examples:\n"
      "  dodont-train collect --env cheetah --episodes 100 --seed 0 -o cheetah_random.dodont\n"
      "  dodont-train collect --env cheetah --episodes 100 --policy skills --checkpoint "
      "runs/metra/checkpoint.dodont -o cheetah_skills.dodont");
  cmd->add_option("--env", args->env, "cheetah | quadruped | point")->required();
  cmd->add_option("--episodes", args->episodes, "episodes to record")->required();
  cmd->add_option("--episode-length", args->episode_length, "env steps per episode")
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "seed of the resets and actions")
      ->capture_default_str()
      ->check(CLI::Range(int64_t{0}, std::numeric_limits<int64_t>::max()));
  cmd->add_option("--policy", args->policy, "collection policy: random | skills")
      ->capture_default_str();
  cmd->add_option("--checkpoint", args->checkpoint,
                  "--policy skills: a dodont-train skills checkpoint of this robot");
  cmd->add_option("--protocol", args->protocol,
                  "metra (the online runs' env) | dmc (stock dm_control as HILP reads ExORL: no "
                  "global position in s, action repeat 1)")
      ->capture_default_str();
  cmd->add_option("-o,--out", args->out, "dataset file to write (atomic)")->required();
  cmd->add_flag("--quiet", args->quiet, "no summary line");
  cmd->callback([args] {
    if (args->env == "point") args->env = "point_mass";
    const auto robot = envs::robot_from_name(args->env);
    if (!robot)
      throw std::runtime_error("--env: '" + args->env + "' is not cheetah, quadruped or point");
    const auto protocol = envs::protocol_from_name(args->protocol);
    if (!protocol)
      throw std::runtime_error("--protocol: '" + args->protocol + "' is not metra or dmc");
    offline::CollectConfig c;
    c.robot = *robot;
    c.protocol = *protocol;
    c.episodes = args->episodes;
    c.episode_length = args->episode_length;
    c.seed = static_cast<uint64_t>(args->seed);
    c.policy = args->policy;
    c.checkpoint = args->checkpoint;
    c.stop_flag = &g_stop;
    offline::validate(c);
    check_writable(args->out);
    const offline::Dataset d = offline::collect(c);
    offline::write_dataset(args->out, d, "dodont-train collect");
    if (!args->quiet)
      std::printf(
          "wrote %s: %lld transitions, %lld episodes of %d steps, %s, policy %s, seed %llu, "
          "protocol %s (s of %d)\n",
          args->out.c_str(), static_cast<long long>(d.transitions()),
          static_cast<long long>(d.episodes()), d.episode_length, d.env.c_str(), d.policy.c_str(),
          static_cast<unsigned long long>(d.seed), d.protocol.c_str(), d.obs_dim);
  });
}

}  // namespace dodont::apps
