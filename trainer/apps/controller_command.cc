// `dodont-train controller`: the hierarchical goal controller (SAC over skills every K steps).
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "tasks/goals.h"

namespace dodont::apps {

void register_controller_command(CLI::App& app) {
  struct Args {
    std::string skills, out;
    int64_t steps = 0;
    uint64_t seed = 0;
    int interval = 50, width = 0, threads = 0;
    std::vector<std::string> sets;
    bool quiet = false, resume = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "controller",
      "Train the hierarchical goal controller on a skills checkpoint: SAC whose action is the\n"
      "skill z for the next K env steps (input: observation and goal; goals as in CheetahGoal /\n"
      "QuadrupedGoal, reward 10 on reaching). Writes DIR/checkpoint.dodont with graphs 'policy',\n"
      "'phi' and 'controller' (evaluate it with dodont-train eval). Examples:\n"
      "  dodont-train controller --skills runs/cheetah/checkpoint.dodont --out runs/cheetah-goal\n"
      "  dodont-train controller --skills runs/point/checkpoint.dodont --steps 4000 --out pg");
  cmd->add_option("--skills", args->skills, "skills checkpoint (graphs 'policy' and 'phi')")
      ->required();
  cmd->add_option("--steps", args->steps,
                  "skill choices to train on (20000), rounded up to a whole episode");
  cmd->add_option("--interval", args->interval, "K: env steps per skill choice (50)");
  cmd->add_option("--seed", args->seed, "random seed (0)");
  cmd->add_option("--width", args->width, "hidden width of the controller's networks (256)");
  cmd->add_option("--threads", args->threads, "1 or 2 threads for the products (1)");
  cmd->add_option("--set", args->sets,
                  "one 'key=value' setting (repeatable; keys as for dodont-train expert)");
  cmd->add_option("--out", args->out, "output directory")->required();
  cmd->add_flag("--resume", args->resume,
                "continue from DIR/checkpoint.dodont (same skills and settings; --steps may be "
                "larger)");
  cmd->add_flag("--quiet", args->quiet, "no progress lines");
  cmd->callback([args] {
    tasks::ControllerConfig c;
    c.skills = args->skills;
    tasks::apply_sac_task_args(args->sets, args->steps, args->width, args->threads, args->seed,
                               &c.sac);
    if (args->interval < 1 || args->interval > 100000)
      throw std::runtime_error("--interval: must be in [1, 100000]");
    c.interval = args->interval;
    tasks::SacTaskRun run;
    run.out_dir = args->out;
    run.quiet = args->quiet;
    run.resume = args->resume;
    run.stop_flag = &g_stop;
    tasks::run_controller(c, run);
  });
}

}  // namespace dodont::apps
