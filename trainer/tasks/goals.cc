// Goal tasks, zero-shot goal reaching with phi, and the hierarchical controller.
#include "tasks/goals.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "checkpoint/checkpoint_io.h"
#include "dodont/runner_keys.h"
#include "envs/host_layout.h"
#include "nn/checkpoint.h"

namespace dodont::tasks {
namespace {

using envs::Robot;

// Deterministic skill action for (obs, z) into a.
void skill_action(nn::Sequential& policy, std::span<const float> obs, const float* z, int d,
                  nn::Matrix& in, std::vector<float>& a) {
  const auto n = static_cast<nn::Index>(obs.size());
  for (nn::Index k = 0; k < n; ++k) in(k, 0) = obs[static_cast<size_t>(k)];
  for (int k = 0; k < d; ++k) in(n + k, 0) = z[k];
  const nn::ConstView y = policy.forward(in);
  for (size_t k = 0; k < a.size(); ++k) a[k] = y(static_cast<nn::Index>(k), 0);
}

void check_policy(Robot robot, const nn::Sequential& policy, int skill_dim) {
  const envs::RobotSpec& s = envs::robot_spec(robot);
  if (policy.in_features() != s.obs_dim + skill_dim || policy.out_features() != s.action_dim) {
    throw std::runtime_error("policy maps " + std::to_string(policy.in_features()) + " -> " +
                             std::to_string(policy.out_features()) + "; the " + s.name +
                             " with skill dimension " + std::to_string(skill_dim) + " needs " +
                             std::to_string(s.obs_dim + skill_dim) + " -> " +
                             std::to_string(s.action_dim));
  }
}

// Per-episode bookkeeping shared by both evaluations.
struct Tracker {
  const GoalTask& task;
  std::array<double, 2> goal;
  bool reached = false;
  double min_distance = 1e300;
  void see(const envs::Position& p) {
    const double dist = goal_distance(task, p, goal);
    min_distance = std::min(min_distance, dist);
    if (dist <= task.radius) reached = true;
  }
};

void add(GoalResult* r, const Tracker& t, const envs::Position& final_position, int goals) {
  r->success_rate += t.reached ? 1.0 / goals : 0.0;
  r->mean_final_distance += goal_distance(t.task, final_position, t.goal) / goals;
  r->mean_min_distance += t.min_distance / goals;
}

}  // namespace

GoalTask goal_task(Robot robot) {
  switch (robot) {
    case Robot::kCheetah:
      return {.dims = 1, .obs_index = {0, 0}, .range = 10.0, .radius = 3.0};
    case Robot::kQuadruped:
      return {.dims = 2, .obs_index = {0, 1}, .range = 7.5, .radius = 3.0};
    case Robot::kPointMass:
      return {.dims = 2, .obs_index = {0, 1}, .range = 4.0, .radius = 0.5};
  }
  throw std::runtime_error("goal_task: unknown robot");
}

std::array<double, 2> sample_goal(const GoalTask& t, nn::Rng& rng) {
  std::array<double, 2> g{};
  for (int k = 0; k < t.dims; ++k) g[static_cast<size_t>(k)] = rng.uniform(-1.0f, 1.0f) * t.range;
  return g;
}

double goal_distance(const GoalTask& t, const envs::Position& p, const std::array<double, 2>& g) {
  const double dx = p.x - g[0], dy = t.dims == 2 ? p.y - g[1] : 0.0;
  return std::sqrt(dx * dx + dy * dy);
}

GoalResult evaluate_zero_shot_goals(Robot robot, nn::Sequential& policy, nn::Sequential& phi,
                                    int goals, uint64_t seed) {
  const int d = static_cast<int>(phi.out_features());
  check_policy(robot, policy, d);
  envs::Env env(envs::load_robot(robot));
  const int obs_dim = env.obs_dim();
  if (phi.in_features() != obs_dim)
    throw std::runtime_error("phi takes " + std::to_string(phi.in_features()) + " inputs, not " +
                             std::to_string(obs_dim));
  const GoalTask task = goal_task(robot);
  nn::Rng rng(seed ^ 0x60A15ull);
  // Column 0: s, column 1: g (s with the goal written over its position).
  nn::Matrix pair(obs_dim, 2), in(obs_dim + d, 1);
  std::vector<float> a(static_cast<size_t>(env.action_dim())), z(static_cast<size_t>(d));
  GoalResult r;
  r.goals = goals;
  for (int i = 0; i < goals; ++i) {
    Tracker t{task, sample_goal(task, rng)};
    std::span<const float> obs = env.reset(seed * 7919 + 1 + static_cast<uint64_t>(i));
    t.see(env.position());
    while (!env.done()) {
      for (int k = 0; k < obs_dim; ++k) pair(k, 0) = pair(k, 1) = obs[static_cast<size_t>(k)];
      for (int k = 0; k < task.dims; ++k)
        pair(task.obs_index[static_cast<size_t>(k)], 1) =
            static_cast<float>(t.goal[static_cast<size_t>(k)]);
      const nn::ConstView f = phi.forward(pair);
      double norm = 0;
      for (int k = 0; k < d; ++k) {
        z[static_cast<size_t>(k)] = f(k, 1) - f(k, 0);
        norm += double(z[static_cast<size_t>(k)]) * z[static_cast<size_t>(k)];
      }
      norm = std::sqrt(norm);
      // At phi(g) = phi(s) any skill is as good as another: keep the last one.
      if (norm > 1e-12)
        for (float& v : z) v = static_cast<float>(v / norm);
      skill_action(policy, obs, z.data(), d, in, a);
      obs = env.step(a);
      t.see(env.position());
    }
    add(&r, t, env.position(), goals);
  }
  return r;
}

GoalResult evaluate_controller(Robot robot, nn::Sequential& policy, nn::Sequential& controller,
                               int interval, int goals, uint64_t seed) {
  const int d = static_cast<int>(controller.out_features());
  GoalControllerProblem problem(robot, policy, d, interval);
  if (controller.in_features() != problem.obs_dim())
    throw std::runtime_error("controller takes " + std::to_string(controller.in_features()) +
                             " inputs, not " + std::to_string(problem.obs_dim()));
  GoalResult r;
  r.goals = goals;
  nn::Matrix in(problem.obs_dim(), 1);
  for (int i = 0; i < goals; ++i) {
    std::span<const float> obs = problem.reset(seed * 7919 + 1 + static_cast<uint64_t>(i));
    for (bool last = false; !last;) {
      for (int k = 0; k < problem.obs_dim(); ++k) in(k, 0) = obs[static_cast<size_t>(k)];
      const nn::ConstView z = controller.forward(in);
      double reward = 0;
      bool terminal = false;
      obs = problem.step(std::span<const float>(z.data(), static_cast<size_t>(d)), &reward,
                         &terminal, &last);
    }
    const auto f = problem.episode_figures();
    r.success_rate += f[0].second / goals;
    r.mean_final_distance += f[1].second / goals;
    r.mean_min_distance += f[2].second / goals;
  }
  return r;
}

GoalControllerProblem::GoalControllerProblem(Robot robot, nn::Sequential& policy, int skill_dim,
                                             int interval)
    : env_(envs::load_robot(robot)),
      task_(goal_task(robot)),
      policy_(policy),
      skill_dim_(skill_dim),
      interval_(interval),
      obs_(static_cast<size_t>(env_.obs_dim() + task_.dims)),
      in_(env_.obs_dim() + skill_dim, 1),
      action_(static_cast<size_t>(env_.action_dim())) {
  check_policy(robot, policy_, skill_dim);
  if (interval < 1) throw std::runtime_error("controller interval must be >= 1");
}

void GoalControllerProblem::write_obs() {
  const std::span<const float> o = env_.observation();
  std::copy(o.begin(), o.end(), obs_.begin());
  for (int k = 0; k < task_.dims; ++k)
    obs_[o.size() + static_cast<size_t>(k)] = static_cast<float>(goal_[static_cast<size_t>(k)]);
}

std::span<const float> GoalControllerProblem::reset(uint64_t seed) {
  // The goal from its own stream of the episode seed, so evaluation and training goals differ.
  nn::Rng rng(seed ^ 0x60A15ull);
  goal_ = sample_goal(task_, rng);
  env_.reset(seed);
  reached_ = false;
  min_distance_ = goal_distance(task_, env_.position(), goal_);
  reached_ = min_distance_ <= task_.radius;
  write_obs();
  return obs_;
}

std::span<const float> GoalControllerProblem::step(std::span<const float> z, double* reward,
                                                   bool* terminal, bool* last) {
  if (static_cast<int>(z.size()) != skill_dim_)
    throw std::runtime_error("controller action has the wrong size");
  std::vector<float>& a = action_;
  for (int t = 0; t < interval_ && !env_.done() && !reached_; ++t) {
    skill_action(policy_, env_.observation(), z.data(), skill_dim_, in_, a);
    env_.step(a);
    const double dist = goal_distance(task_, env_.position(), goal_);
    min_distance_ = std::min(min_distance_, dist);
    if (dist <= task_.radius) reached_ = true;
  }
  *reward = reached_ ? 10.0 : 0.0;
  *terminal = reached_;
  *last = reached_ || env_.done();
  write_obs();
  return obs_;
}

std::vector<std::pair<std::string, double>> GoalControllerProblem::episode_figures() const {
  return {{"success", reached_ ? 1.0 : 0.0},
          {"final_distance", goal_distance(task_, env_.position(), goal_)},
          {"min_distance", min_distance_}};
}

SacTaskConfig ControllerConfig::default_controller_sac() {
  SacTaskConfig c;
  // One agent step is K env steps: budgets are in skill choices.
  c.steps = 20000;
  c.warmup = 1000;
  c.eval_every = 1000;
  c.eval_episodes = 16;
  c.checkpoint_every = 5000;
  c.sac.hidden_width = 256;
  c.sac.lr = c.sac.alpha_lr = 3e-4;
  c.sac.alpha0 = 0.1f;
  return c;
}

namespace {

bool same_parameters(nn::Sequential& a, nn::Sequential& b) {
  const std::vector<nn::ParamRef> pa = a.params(), pb = b.params();
  if (pa.size() != pb.size()) return false;
  for (size_t i = 0; i < pa.size(); ++i) {
    if (pa[i].size != pb[i].size ||
        std::memcmp(pa[i].value, pb[i].value, static_cast<size_t>(pa[i].size) * sizeof(float)) != 0)
      return false;
  }
  return true;
}

}  // namespace

double run_controller(const ControllerConfig& c, const SacTaskRun& run) {
  checkpoint::LoadedFile f;
  checkpoint::load_file(c.skills, &f);
  std::string env_name;
  try {
    env_name = checkpoint::meta_string(f.model, "dodont.train.env");
  } catch (const std::runtime_error&) {
    throw std::runtime_error(c.skills + ": not a skills checkpoint (no dodont.train.env)");
  }
  const auto robot = envs::robot_from_name(env_name);
  if (!robot) throw std::runtime_error(c.skills + ": unknown env '" + env_name + "'");
  nn::Sequential policy, phi;
  std::string error;
  if (!nn::read_sequential(f.model, "policy", &policy, &error) ||
      !nn::read_sequential(f.model, "phi", &phi, &error))
    throw std::runtime_error(c.skills + ": " + error);
  const int d = static_cast<int>(phi.out_features());
  GoalControllerProblem train(*robot, policy, d, c.interval), eval(*robot, policy, d, c.interval);
  const GoalTask task = goal_task(*robot);
  SacTaskRun r = run;
  r.label = "controller " + env_name;
  r.producer = "dodont-train controller";
  r.check_resume = [&](const Model& m) {
    // The skills it steers must be the same networks, bit for bit.
    nn::Sequential had_policy, had_phi;
    std::string err;
    if (!nn::read_sequential(m, "policy", &had_policy, &err) ||
        !nn::read_sequential(m, "phi", &had_phi, &err))
      throw std::runtime_error(err);
    if (!same_parameters(had_policy, policy) || !same_parameters(had_phi, phi))
      throw std::runtime_error("trained on other skills than " + c.skills);
    uint32_t interval = 0;
    if (!model_meta_u32(m, runner_keys::kControllerInterval.name, &interval) ||
        static_cast<int>(interval) != c.interval)
      throw std::runtime_error("trained with --interval " + std::to_string(interval) + ", not " +
                               std::to_string(c.interval));
  };
  r.fill_checkpoint = [&](ModelWriter& w, const sac::Sac& sac, const metra::ReplayBuffer& buffer,
                          int64_t) {
    w.set_string("dodont.model_name", "controller-" + env_name);
    w.set_string("dodont.train.env", env_name);
    w.set_string("dodont.train.skills", c.skills);
    w.set_string("dodont.train.config", describe(c.sac));
    w.set_u32("dodont.train.skill_dim", static_cast<uint32_t>(d));
    w.set_u32("dodont.train.obs_dim", static_cast<uint32_t>(envs::robot_spec(*robot).obs_dim));
    w.set_u32("dodont.train.action_dim",
              static_cast<uint32_t>(envs::robot_spec(*robot).action_dim));
    std::vector<int32_t> idx;
    for (int k = 0; k < task.dims; ++k) idx.push_back(task.obs_index[static_cast<size_t>(k)]);
    w.set_array_i32("dodont.train.goal_indices", idx);
    w.set_i64("dodont.train.seed", static_cast<int64_t>(c.sac.seed));
    checkpoint::add_runner_metadata(w, envs::host_layout(*envs::load_robot(*robot)), d);
    w.set_u32(runner_keys::kControllerInterval.name, static_cast<uint32_t>(c.interval));
    std::string err;
    if (!nn::write_sequential(w, "policy", policy, &err) ||
        !nn::write_sequential(w, "phi", phi, &err) ||
        !nn::write_sequential(w, "controller", sac.deterministic_policy(), &err))
      throw std::runtime_error(err);
    // Calibration rows concat(obs, goal) for the exporter (the skills' own rows are in the skills
    // run's calibration.dodont: pass both with --calib).
    const int64_t n = std::min<int64_t>(2000, buffer.size());
    if (n == 0) return;
    const auto cols = static_cast<uint32_t>(buffer.obs_dim());
    std::vector<float> rows;
    rows.reserve(static_cast<size_t>(n) * cols);
    for (int64_t i = 0; i < n; ++i) {
      const auto col = static_cast<nn::Index>(i * buffer.size() / n);
      for (uint32_t k = 0; k < cols; ++k) rows.push_back(buffer.obs(k, col));
    }
    ModelWriter cal;
    cal.set_string("dodont.kind", "calibration");
    cal.set_string("dodont.producer", "dodont-train controller");
    cal.add_tensor("calib/controller/in0", format::DType::kF32, {static_cast<uint32_t>(n), cols},
                   rows.data());
    checkpoint::write_file(run.out_dir + "/calibration.dodont", cal);
  };
  return run_sac_task(train, eval, c.sac, r);
}

}  // namespace dodont::tasks

namespace dodont::tasks {
std::string to_json(const GoalResult& r) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "{\"goals\":%d,\"success_rate\":%.4g,\"mean_final_distance\":%.4g,"
                "\"mean_min_distance\":%.4g}",
                r.goals, r.success_rate, r.mean_final_distance, r.mean_min_distance);
  return buf;
}
}  // namespace dodont::tasks
