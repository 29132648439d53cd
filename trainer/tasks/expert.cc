// Plain SAC on a task reward; checkpoint with graph `policy`.
#include "tasks/expert.h"

#include <stdexcept>

#include "checkpoint/checkpoint_io.h"
#include "nn/checkpoint.h"

namespace dodont::tasks {

TaskProblem::TaskProblem(envs::Robot robot, envs::Task task)
    : env_(envs::load_robot(robot)), task_(task) {
  env_.reward(task);  // throws EnvError for a task of another robot
}

std::span<const float> TaskProblem::step(std::span<const float> action, double* reward,
                                         bool* terminal, bool* last) {
  std::span<const float> obs = env_.step(action);
  *reward = env_.reward(task_);
  *terminal = false;
  *last = env_.done();
  return obs;
}

std::vector<std::pair<std::string, double>> TaskProblem::episode_figures() const {
  return {{"final_x", env_.position().x}};
}

SacTaskConfig ExpertConfig::default_expert_sac() {
  SacTaskConfig c;
  // CPU-sized defaults for a task expert (METRA's SAC otherwise): width 256, lr 3e-4 and a
  // larger starting temperature than METRA's 0.01, as task rewards are O(1) per step.
  c.steps = 200000;
  c.sac.hidden_width = 256;
  c.sac.lr = c.sac.alpha_lr = 3e-4;
  c.sac.alpha0 = 0.1f;
  return c;
}

double run_expert(const ExpertConfig& c, const ExpertRun& run) {
  TaskProblem train(c.robot, c.task), eval(c.robot, c.task);
  const envs::RobotSpec& spec = envs::robot_spec(c.robot);
  SacTaskRun r;
  r.out_dir = run.out_dir;
  r.quiet = run.quiet;
  r.stop_flag = run.stop_flag;
  r.label = std::string("expert ") + spec.name + " " + envs::task_name(c.task);
  r.resume = run.resume;
  r.producer = "dodont-train expert";
  r.check_resume = [&](const Model& m) {
    const std::string env = checkpoint::meta_string(m, "dodont.train.env");
    const std::string task = checkpoint::meta_string(m, "dodont.train.task");
    if (env != spec.name || task != envs::task_name(c.task))
      throw std::runtime_error("an expert for " + env + " " + task + ", not " + spec.name + " " +
                               envs::task_name(c.task));
  };
  r.fill_checkpoint = [&](ModelWriter& w, const sac::Sac& sac, const metra::ReplayBuffer&,
                          int64_t) {
    w.set_string("dodont.model_name",
                 std::string("expert-") + spec.name + "-" + envs::task_name(c.task));
    w.set_string("dodont.train.env", spec.name);
    w.set_string("dodont.train.task", envs::task_name(c.task));
    w.set_string("dodont.train.config", describe(c.sac));
    w.set_u32("dodont.train.obs_dim", static_cast<uint32_t>(spec.obs_dim));
    w.set_u32("dodont.train.action_dim", static_cast<uint32_t>(spec.action_dim));
    w.set_i64("dodont.train.seed", static_cast<int64_t>(c.sac.seed));
    std::string error;
    if (!nn::write_sequential(w, "policy", sac.deterministic_policy(), &error))
      throw std::runtime_error(error);
  };
  return run_sac_task(train, eval, c.sac, r);
}

}  // namespace dodont::tasks
