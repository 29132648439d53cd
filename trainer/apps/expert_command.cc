// `dodont-train expert`: plain SAC on a task reward, a policy to record Do videos with.
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "tasks/expert.h"

namespace dodont::apps {

void register_expert_command(CLI::App& app) {
  struct Args {
    std::string env, task, out;
    int64_t steps = 0;
    uint64_t seed = 0;
    int width = 0, threads = 0;
    std::vector<std::string> sets;
    bool quiet = false, resume = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "expert",
      "Train a task expert with plain SAC on a task reward (graph 'policy': observation -> "
      "action),\nfor Do videos with dodont-render --task-expert. Examples:\n"
      "  dodont-train expert --env cheetah --task run --out runs/expert-run\n"
      "  dodont-train expert --env quadruped --task walk --steps 300000 --out runs/expert-walk\n"
      "  dodont-train expert --env cheetah --task run --steps 400000 --out runs/expert-run "
      "--resume\n"
      "  dodont-render --env cheetah --task-expert runs/expert-run/checkpoint.dodont --out do/");
  cmd->add_option("--env", args->env, "cheetah | quadruped | point")->required();
  cmd->add_option("--task", args->task,
                  "cheetah: run, run_backward, flip; quadruped: walk, run, upright, run_backward; "
                  "point: reach, "
                  "move_right")
      ->required();
  cmd->add_option("--steps", args->steps, "env steps (200000), rounded up to a whole episode");
  cmd->add_option("--seed", args->seed, "random seed (0)");
  cmd->add_option("--width", args->width, "hidden width of the networks (256)");
  cmd->add_option("--threads", args->threads, "1 or 2 threads for the products (1)");
  cmd->add_option("--set", args->sets,
                  "one 'key=value' setting (repeatable): warmup, updates_per_step, batch_size, "
                  "buffer_capacity, eval_every, eval_episodes, checkpoint_every, lr, gamma, tau, "
                  "alpha0, target_entropy_per_action_dim");
  cmd->add_option("--out", args->out, "output directory")->required();
  cmd->add_flag("--resume", args->resume,
                "continue from DIR/checkpoint.dodont (same settings; --steps may be larger)");
  cmd->add_flag("--quiet", args->quiet, "no progress lines");
  cmd->callback([args] {
    tasks::ExpertConfig c;
    if (args->env == "point") args->env = "point_mass";
    const auto robot = envs::robot_from_name(args->env);
    if (!robot)
      throw std::runtime_error("--env: '" + args->env + "' is not cheetah, quadruped or point");
    const auto task = envs::task_from_name(*robot, args->task);
    if (!task)
      throw std::runtime_error("--task: the " + args->env + " has no task '" + args->task + "'");
    c.robot = *robot;
    c.task = *task;
    tasks::apply_sac_task_args(args->sets, args->steps, args->width, args->threads, args->seed,
                               &c.sac);
    tasks::run_expert(
        c,
        {.out_dir = args->out, .quiet = args->quiet, .resume = args->resume, .stop_flag = &g_stop});
  });
}

}  // namespace dodont::apps
