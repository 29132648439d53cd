// `dodont-train skills`: METRA / DoDont skill discovery on a simulated robot.
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "dodont/skill_trainer.h"
#include "instruction/pixel_scorer.h"

namespace dodont::apps {

void register_skills_command(CLI::App& app) {
  struct Args {
    std::string env, instruction, config, out, variant;
    int64_t epochs = -1;
    uint64_t seed = 0;
    int width = 0, threads = 0;
    std::vector<std::string> sets;
    bool resume = false, quiet = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "skills",
      "Discover skills with METRA, or DoDont when --instruction gives a scorer.\n"
      "Examples:\n"
      "  dodont-train skills --env point --epochs 200 --width 256 --out runs/point\n"
      "  dodont-train skills --env cheetah --instruction safety.dodont --out runs/cheetah\n"
      "  dodont-train skills --env cheetah --out runs/cheetah --resume");
  cmd->add_option("--env", args->env, "cheetah | quadruped | point")->required();
  cmd->add_option("--instruction", args->instruction,
                  "scorer checkpoint: pixel instruction network (graph 'instruction', "
                  "rendered at its recorded camera) or state scorer over (s, s')");
  cmd->add_option(
      "--variant", args->variant,
      "metra | dodont | only-dos | additive | constraint | phi-weighted (default: dodont "
      "with "
      "--instruction, else metra)");
  cmd->add_option("--epochs", args->epochs, "epochs of 8 episodes and 50 gradient steps (1000)");
  cmd->add_option("--seed", args->seed, "random seed (0)");
  cmd->add_option("--width", args->width, "hidden width of every network (paper: 1024)");
  cmd->add_option("--threads", args->threads, "1 or 2 threads for the products (1)");
  cmd->add_option("--config", args->config, "file of 'key = value' settings");
  cmd->add_option("--set", args->sets, "one 'key=value' setting (repeatable, after --config)");
  cmd->add_option("--out", args->out, "output directory")->required();
  cmd->add_flag("--resume", args->resume, "continue from DIR/checkpoint.dodont");
  cmd->add_flag("--quiet", args->quiet, "no progress lines");
  cmd->callback([args] {
    dodont::SkillsConfig c;
    if (args->env == "point") args->env = "point_mass";
    const auto robot = envs::robot_from_name(args->env);
    if (!robot)
      throw std::runtime_error("--env: '" + args->env + "' is not cheetah, quadruped or point");
    c.robot = *robot;
    c.dodont.variant =
        args->instruction.empty() ? dodont::Variant::kMetra : dodont::Variant::kDodont;
    if (!args->config.empty()) dodont::apply_config_file(args->config, &c);
    for (const std::string& s : args->sets) {
      const size_t eq = s.find('=');
      if (eq == std::string::npos) throw std::runtime_error("--set: '" + s + "' is not key=value");
      dodont::apply_config_value(s.substr(0, eq), s.substr(eq + 1), &c);
    }
    if (!args->variant.empty()) dodont::apply_config_value("variant", args->variant, &c);
    if (args->width) dodont::apply_config_value("width", std::to_string(args->width), &c);
    if (args->threads) dodont::apply_config_value("threads", std::to_string(args->threads), &c);
    if (args->epochs == 0 || args->epochs < -1) throw std::runtime_error("--epochs: must be >= 1");
    if (args->epochs > 0) c.epochs = args->epochs;
    c.seed = args->seed;
    c.instruction = args->instruction;
    dodont::run_skills(c, {.out_dir = args->out,
                           .resume = args->resume,
                           .quiet = args->quiet,
                           .stop_flag = &g_stop,
                           .scorer_factory = instruction::make_pixel_transition_scorer});
  });
}

}  // namespace dodont::apps
