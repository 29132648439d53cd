// `dodont-train eval`: state coverage, safe state coverage and task returns of a skills checkpoint.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "apps/commands.h"
#include "dodont/evaluate.h"

namespace dodont::apps {

void register_eval_command(CLI::App& app) {
  struct Args {
    std::string checkpoint, hazard = "none", out;
    int trajectories = 48;
    uint64_t seed = 0;
    bool random = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Evaluate skills: 48 deterministic trajectories, coverage bins, safe coverage, task "
      "returns.\n"
      "Prints one JSON object. Examples:\n"
      "  dodont-train eval runs/point/checkpoint.dodont\n"
      "  dodont-train eval runs/point/checkpoint.dodont --hazard-side left --out runs/point/eval\n"
      "  dodont-train eval runs/cheetah/checkpoint.dodont --trajectories 96");
  cmd->add_option("checkpoint", args->checkpoint,
                  "skills checkpoint (or 'random:ENV' for a random policy)")
      ->required();
  cmd->add_option("--hazard-side", args->hazard, "none | left (x < 0 hazardous) | right (x >= 0)");
  cmd->add_option("--trajectories", args->trajectories, "trajectories (48)");
  cmd->add_option("--seed", args->seed, "skill / reset seed (0)");
  cmd->add_option("--out", args->out, "directory for paths.csv and paths.png");
  cmd->callback([args] {
    dodont::HazardSide hazard;
    if (args->hazard == "none")
      hazard = dodont::HazardSide::kNone;
    else if (args->hazard == "left")
      hazard = dodont::HazardSide::kLeft;
    else if (args->hazard == "right")
      hazard = dodont::HazardSide::kRight;
    else
      throw std::runtime_error("--hazard-side: '" + args->hazard + "' is not none, left or right");
    if (args->trajectories < 1 || args->trajectories > 10000) {
      throw std::runtime_error("--trajectories: must be in [1, 10000]");
    }
    dodont::EvalResult r;
    const std::string prefix = "random:";
    if (args->checkpoint.rfind(prefix, 0) == 0) {
      std::string env = args->checkpoint.substr(prefix.size());
      if (env == "point") env = "point_mass";
      const auto robot = envs::robot_from_name(env);
      if (!robot) throw std::runtime_error("unknown env '" + env + "'");
      r = dodont::evaluate_random(*robot, hazard, args->trajectories, args->seed);
    } else {
      r = dodont::evaluate_checkpoint(args->checkpoint, hazard, args->trajectories, args->seed);
    }
    std::printf("%s\n", dodont::to_json(r).c_str());
    if (!args->out.empty()) {
      std::filesystem::create_directories(args->out);
      dodont::write_paths_csv(args->out + "/paths.csv", r);
      dodont::write_paths_png(args->out + "/paths.png", r, hazard);
    }
  });
}

}  // namespace dodont::apps
